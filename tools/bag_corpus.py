"""A corpus of damaged bags, generated from a small bag written here with ``BagWriter`` and the
mcap library (never from files outside the repository), and a bounded runner that puts each
through the damaged-file path ``report`` and ``replay`` share.

Used by ``src/ship_gnc_bag/test/test_damaged_bags.py`` and ``bench/corrupted_files.py``.  Every message a
tool returns is compared with the messages written: a flipped bit that reached a report or
a replay would be "accepted wrongly"; a report that read less than all must say so.
"""

from __future__ import annotations

import json
import os
import selectors
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

CASE_TIMEOUT_S = 30.0
MESSAGES = 240  # small chunks (4 KiB) so that the bag has many of them


@dataclass
class BagCase:
    name: str
    path: str  # relative to the corpus root: a directory or a file
    damaged: bool = True  # False: an intact bag (a control)
    derived: bool = True  # made from the pristine bag (its messages are the reference)


def write_small_bag(directory: Path) -> list[tuple[str, int, bytes]]:
    """A rosbag2-style bag of ground truth, thrust commands and diagnostics; what was written."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from ship_gnc_bag.bag_format import BagWriter, QosProfile

    writer = BagWriter(directory, chunk_size=4096)
    for topic, type_name in (("/ship/ground_truth", "nav_msgs/msg/Odometry"),
                             ("/ship/thrust_cmd", "geometry_msgs/msg/WrenchStamped"),
                             ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")):
        writer.add_topic(topic, type_name, [QosProfile()])
    written = []
    for k in range(MESSAGES):
        t_ns = 10 * k * 1_000_000_000
        if k % 3 == 0:
            msg, topic = Odometry(), "/ship/ground_truth"
            msg.header.stamp.sec, msg.header.frame_id = 10 * k, "map"
            msg.pose.pose.position.x, msg.pose.pose.position.y = float(k), float(-k)
            msg.pose.pose.orientation.w = 1.0
        elif k % 3 == 1:
            msg, topic = WrenchStamped(), "/ship/thrust_cmd"
            msg.header.stamp.sec, msg.header.frame_id = 10 * k, "base_link"
            msg.wrench.force.x = 1000.0 * k
        else:
            msg, topic = DiagnosticArray(), "/diagnostics"
            msg.status = [DiagnosticStatus(name="mpc: controller", values=[KeyValue(key="slack", value="0.0")])]
        data = bytes(serialize_message(msg))
        writer.write(topic, data, t_ns)
        written.append((topic, t_ns, data))
    writer.close()
    return written


def _foreign_mcap(path: Path, encoding: str, schema_name: str, topic: str, data: bytes) -> None:
    """A valid MCAP that is not a ship-gnc bag (another encoding, type or topic)."""
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="corpus")
        schema = writer.register_schema(name=schema_name, encoding=encoding, data=b"int32 x\n")
        channel = writer.register_channel(topic=topic, message_encoding="cdr" if encoding == "ros2msg" else "json",
                                          schema_id=schema)
        for k in range(5):
            writer.add_message(channel, log_time=k, data=data, publish_time=k)
        writer.finish()


def _late_stamp_bag(directory: Path) -> None:
    """An intact, CRC-correct bag whose last message has a log time 30 years later."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Bool

    from ship_gnc_bag.bag_format import BagWriter, QosProfile

    writer = BagWriter(directory)
    writer.add_topic("/guidance/docked", "std_msgs/msg/Bool", [QosProfile()])
    for t_ns in (0, 1_000_000_000, 10**18):
        writer.write("/guidance/docked", bytes(serialize_message(Bool(data=True))), t_ns)
    writer.close()


def build_bag_corpus(root: Path) -> tuple[list[BagCase], list[tuple[str, int, bytes]]]:
    """Write the pristine bag and every damaged variant under ``root``; the cases and what was written."""
    pristine = root / "pristine"
    written = write_small_bag(pristine)
    data = (pristine / "pristine_0.mcap").read_bytes()
    size = len(data)
    cases = [BagCase("intact bag directory (control)", "pristine", damaged=False),
             BagCase("intact bare .mcap (control)", "pristine/pristine_0.mcap", damaged=False)]

    def file_case(name: str, content: bytes) -> None:
        index = len(cases)
        path = root / f"case{index:03d}.mcap"
        path.write_bytes(content)
        cases.append(BagCase(name, path.name))

    for fraction in (0.001, 0.01, 0.05, 0.1, 0.25, 0.4, 0.5, 0.6, 0.75, 0.9, 0.97, 0.995):
        file_case(f"truncated at {fraction:.1%}", data[: int(size * fraction)])
    file_case("truncated by one byte", data[:-1])
    file_case("only the magic", data[:8])
    file_case("empty", b"")
    file_case("garbage", bytes((i * 131 + 7) % 256 for i in range(20_000)))
    file_case("garbage after the magic", data[:8] + bytes((i * 17 + 3) % 256 for i in range(20_000)))
    file_case("text", b"this is not an mcap file at all\n" * 100)
    file_case("a PNG header", b"\x89PNG\r\n\x1a\n" + b"\x00" * 100)
    file_case("the magic twice", data[:8] * 2)
    # single bit flips spread over the file (header, chunks, chunk lengths, indexes, summary, footer)
    for k in range(24):
        position = 9 + (k * (size - 18)) // 23
        flipped = bytearray(data)
        flipped[position] ^= 1 << (k % 8)
        file_case(f"bit {k % 8} flipped at byte {position}", bytes(flipped))
    for position in (9, 17, size // 3, size // 2):  # a length field's bytes all set
        flipped = bytearray(data)
        flipped[position: position + 8] = b"\xff" * 8
        file_case(f"eight bytes set to 0xff at byte {position}", bytes(flipped))
    shuffled = bytearray(data)
    half = size // 2
    shuffled[half: half + 4096], shuffled[half - 4096: half] = shuffled[half - 4096: half], shuffled[half: half + 4096]
    file_case("two 4 KiB blocks swapped", bytes(shuffled))
    zeroed = bytearray(data)
    zeroed[size // 4: size // 4 + 2048] = b"\x00" * 2048
    file_case("2 KiB zeroed", bytes(zeroed))

    foreign = root / f"case{len(cases):03d}.mcap"
    _foreign_mcap(foreign, "jsonschema", "Weather", "/weather", b'{"x": 1}')
    cases.append(BagCase("foreign: JSON messages", foreign.name, derived=False))
    foreign = root / f"case{len(cases):03d}.mcap"
    _foreign_mcap(foreign, "ros2msg", "foo_msgs/msg/Bar", "/foo", b"\x00\x01\x00\x00\x05\x00\x00\x00")
    cases.append(BagCase("foreign: an unknown ROS type", foreign.name, derived=False))
    foreign = root / f"case{len(cases):03d}.mcap"
    _foreign_mcap(foreign, "ros2msg", "std_msgs/msg/Int32", "not a topic!", b"\x00\x01\x00\x00\x05\x00\x00\x00")
    cases.append(BagCase("foreign: an invalid topic name", foreign.name, derived=False))
    late = root / f"case{len(cases):03d}"
    _late_stamp_bag(late)
    cases.append(BagCase("a log time 30 years after the others", late.name, derived=False))
    empty_dir = root / f"case{len(cases):03d}"
    empty_dir.mkdir()
    cases.append(BagCase("a directory without an .mcap", empty_dir.name))
    empty_mcap = root / f"case{len(cases):03d}"
    shutil.copytree(pristine, empty_mcap)
    (empty_mcap / "pristine_0.mcap").write_bytes(b"")
    cases.append(BagCase("a bag directory with an empty .mcap", empty_mcap.name))
    cases.append(BagCase("a path that does not exist", "no_such_bag"))
    for name, text in (("garbage", b"\xff\xfe" * 100), ("wrong types", b"length_m: true\nbeam_m: [1]\nthrust_max: x\n"),
                       ("an alias bomb", b"a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + b"".join(
                           f"a{i}: &a{i} [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n".encode() for i in range(40)))):
        directory = root / f"case{len(cases):03d}"
        shutil.copytree(pristine, directory)
        (directory / "ship_gnc_run.yaml").write_bytes(text)
        cases.append(BagCase(f"intact bag, run info beside it: {name} (control)", directory.name, damaged=False))
    return cases, written


# ---- checking -----------------------------------------------------------------------------------

def check_case(path: Path, written: list[tuple[str, int, bytes]]) -> dict:
    """Both tools' damaged-file path on one bag, in process; what each did."""
    from ship_gnc_bag.bag_read import BagError, BagScan, records
    from ship_gnc_bag.replay import prepare_replay
    from ship_gnc_bag.report import build_report, format_report

    out: dict = {}
    try:
        rep, _ = build_report(path)
        format_report(rep)
        scan = BagScan(path)
        topics: dict[int, str] = {}
        seen = []
        for record in records(path, scan):
            if type(record).__name__ == "Channel":
                topics[record.id] = record.topic
            elif type(record).__name__ == "Message":
                seen.append((topics.get(record.channel_id, "?"), record.log_time, bytes(record.data)))
        original = set(written)
        out["report"] = {"outcome": "reported" if rep.messages_read else "nothing read",
                         "message": f"{rep.problem}", "flagged": bool(rep.truncated),
                         "read": len(seen), "foreign_or_changed": sum(1 for m in seen if m not in original)}
    except BagError as exc:
        out["report"] = {"outcome": "refused", "message": str(exc)}
    try:
        bag, _ = prepare_replay(path)
        replayed = [(bag.channels[c].topic, t, bytes(d)) for c, t, d in bag.messages]
        out["replay"] = {"outcome": "accepted", "identical": replayed == written, "read": len(replayed)}
    except BagError as exc:
        out["replay"] = {"outcome": "refused", "message": str(exc)}
    return out


def judge(case: BagCase, answer: dict, total: int) -> list[str]:
    """What is wrong with the tools' answers on ``case`` (empty: all right)."""
    problems = []
    for tool in ("report", "replay"):
        a = answer.get(tool, {})
        if a.get("outcome") in ("traceback", "hang"):
            problems.append(f"{tool}: {a['outcome']}")
            continue
        if "\n" in a.get("message", ""):
            problems.append(f"{tool}: multi-line error")
    if problems or answer.get("outcome") in ("traceback", "hang"):
        return problems or [answer["outcome"]]
    report, replay = answer["report"], answer["replay"]
    if not case.damaged:
        if report["outcome"] != "reported" or report.get("flagged") or report.get("read") != total:
            problems.append("report: an intact bag not reported whole")
        if replay["outcome"] != "accepted" or not replay.get("identical"):
            problems.append("replay: an intact bag refused or changed")
        return problems
    if report["outcome"] == "reported" and case.derived:
        if report["foreign_or_changed"]:
            problems.append(f"report: accepted wrongly ({report['foreign_or_changed']} damaged messages read)")
        if report["read"] < total and not report["flagged"]:
            problems.append("report: read less than the bag without saying so")
    if replay["outcome"] == "accepted" and not (replay.get("identical") and replay.get("read") == total):
        problems.append("replay: accepted wrongly (a damaged bag republished)")
    return problems


def _child(written_file: str) -> None:
    import traceback

    written = [(t, n, bytes.fromhex(d)) for t, n, d in json.loads(Path(written_file).read_text())]
    for line in sys.stdin:
        path = Path(line.rstrip("\n"))
        started = time.perf_counter()
        try:
            answer = check_case(path, written)
        except BaseException as exc:  # noqa: BLE001 - anything else is the traceback we count
            answer = {"outcome": "traceback", "message": "".join(traceback.format_exception(exc))[-1500:]}
        answer["seconds"] = time.perf_counter() - started
        print(json.dumps(answer), flush=True)


def run_bag_corpus(root: Path, timeout_s: float = CASE_TIMEOUT_S) -> list[tuple[BagCase, dict, list[str]]]:
    """Build the corpus under ``root`` and check every case with a per-case bound."""
    cases, written = build_bag_corpus(root)
    written_file = root / "written.json"
    written_file.write_text(json.dumps([(t, n, d.hex()) for t, n, d in written]))
    results: list[tuple[BagCase, dict, list[str]]] = []
    index = 0
    while index < len(cases):
        proc = subprocess.Popen([sys.executable, __file__, "--child", str(written_file)], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                env={**os.environ, "PYTHONWARNINGS": "ignore"})
        selector = selectors.DefaultSelector()
        selector.register(proc.stdout, selectors.EVENT_READ)
        try:
            while index < len(cases):
                case = cases[index]
                proc.stdin.write(f"{root / case.path}\n")
                proc.stdin.flush()
                index += 1
                if not selector.select(timeout_s):
                    results.append((case, {"outcome": "hang"}, ["hang"]))
                    break
                line = proc.stdout.readline()
                if not line:
                    results.append((case, {"outcome": "traceback"}, ["the checking process died"]))
                    break
                answer = json.loads(line)
                results.append((case, answer, judge(case, answer, len(written))))
        finally:
            selector.close()
            proc.kill()
            proc.wait()
    return results


def bag_counts(results: list[tuple[BagCase, dict, list[str]]]) -> dict[str, float]:
    problems = [p for _, _, ps in results for p in ps]
    return {"cases": len(results), "damaged": sum(c.damaged for c, _, _ in results),
            "tracebacks": sum("traceback" in p or "died" in p for p in problems),
            "hangs": sum("hang" in p for p in problems),
            "accepted wrongly": sum("accepted wrongly" in p or "without saying" in p for p in problems),
            "multi-line errors": sum("multi-line" in p for p in problems),
            "controls wrong": sum("intact" in p for p in problems),
            "slowest_s": max((a.get("seconds", 0.0) for _, a, _ in results), default=0.0)}


def format_bag_counts(counts: dict[str, float]) -> str:
    return (f"damaged bags: {counts['cases']} cases ({counts['damaged']} damaged): {counts['tracebacks']} tracebacks, "
            f"{counts['hangs']} hangs, {counts['accepted wrongly']} accepted wrongly, {counts['multi-line errors']} "
            f"multi-line errors, {counts['controls wrong']} controls wrong; slowest {counts['slowest_s']:.2f} s")


if __name__ == "__main__" and len(sys.argv) == 3 and sys.argv[1] == "--child":
    _child(sys.argv[2])
