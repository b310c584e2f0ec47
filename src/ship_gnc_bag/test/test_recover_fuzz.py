"""``ship-gnc recover`` on randomly damaged bags (issue 18, item 6): bit flips, truncations,
runs of 0xff (lengths no file holds: an OverflowError traceback before), zeroed and spliced
blocks, from a small real bag (tests/bag_corpus.py).  Asserted for each: no traceback, an
answer within a deadline, exit 0 or 2 with at most one line on stderr, and what it recovered
is a bag the project's reader reads whole, holding only messages that were written (the
chunk CRCs are checked: a damaged message is never copied).  Also the fixed corpus of
tests/test_damaged_bags.py, and a few through the installed command.  SEED=N reruns."""

from __future__ import annotations

import json
import os
import random
import selectors
import subprocess
import sys
from pathlib import Path

from bag_corpus import build_bag_corpus, write_small_bag

BAGS = 150
CASE_DEADLINE_S = 60.0

CHILD = r"""
import contextlib, io, json, sys, traceback
from ship_gnc_bringup import cli
from ship_gnc_bag.bag_read import BagScan, records

pytestmark = pytest.mark.graph  # starts processes
for line in sys.stdin:
    job = json.loads(line)
    out, err = io.StringIO(), io.StringIO()
    crash, messages, unreadable = "", [], ""
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(["recover", job["path"], "--out", job["out"]])
        except SystemExit as exc:
            code = exc.code
        except BaseException:
            code, crash = None, traceback.format_exc()
    if code == 0:
        try:
            scan, topics = BagScan(job["out"]), {}
            for record in records(job["out"], scan):
                if type(record).__name__ == "Channel":
                    topics[record.id] = record.topic
                elif type(record).__name__ == "Message":
                    messages.append([topics.get(record.channel_id, "?"), record.log_time, bytes(record.data).hex()])
            unreadable = scan.problem if scan.truncated else ""
        except BaseException as exc:
            unreadable = f"{type(exc).__name__}: {exc}"
    print(json.dumps({"code": code, "stdout": out.getvalue(), "stderr": err.getvalue(), "crash": crash,
                      "messages": messages, "unreadable": unreadable}), flush=True)
"""


def damaged(rng: random.Random, data: bytes) -> tuple[str, bytes]:
    size = len(data)
    kind = rng.choice(["flips", "flips", "truncate", "ff run", "zeroed", "splice", "flips and truncate"])
    out = bytearray(data)
    if kind in ("flips", "flips and truncate"):
        for _ in range(rng.randint(1, 16)):
            position = rng.randrange(size)
            out[position] ^= 1 << rng.randrange(8)
    if kind in ("truncate", "flips and truncate"):
        out = out[: rng.randrange(size)]
    if kind == "ff run":
        position = rng.randrange(size - 8)
        out[position: position + 8] = b"\xff" * 8
    if kind == "zeroed":
        position = rng.randrange(size)
        out[position: position + rng.randint(1, 4096)] = b"\x00" * len(out[position: position + 4096])
    if kind == "splice":
        a, b = sorted(rng.sample(range(size), 2))
        out = out[:a] + out[b:]
    return kind, bytes(out)


def run_jobs(jobs: list[dict]) -> list[dict]:
    answers, todo = [], list(jobs)
    while todo:
        child = subprocess.Popen([sys.executable, "-c", CHILD], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 text=True, cwd=Path(__file__).parent)
        child.stdin.write("".join(json.dumps(j) + "\n" for j in todo))
        child.stdin.close()
        selector = selectors.DefaultSelector()
        selector.register(child.stdout, selectors.EVENT_READ)
        try:
            while todo:
                if not selector.select(CASE_DEADLINE_S):
                    answers.append({"hang": True})
                    todo.pop(0)
                    break
                line = child.stdout.readline()
                answers.append(json.loads(line) if line else {"died": child.wait()})
                todo.pop(0)
                if not line:
                    break
        finally:
            child.kill()
            child.wait()
    return answers


def judge(answer: dict, written: set[tuple[str, int, str]] | None) -> str | None:
    """What is wrong with one answer; ``written``: the messages it may hold (None: a bag not
    made from the pristine one, its messages are not checked)."""
    if answer.get("hang"):
        return "a hang"
    if "died" in answer:
        return f"died ({answer['died']})"
    text = answer["stdout"] + answer["stderr"]
    if answer["crash"] or "Traceback" in text:
        return f"traceback: {(answer['crash'] or text).strip().splitlines()[-1]}"
    if answer["code"] not in (0, 2) or len(answer["stderr"].strip().splitlines()) > 1:
        return f"exit {answer['code']}: {answer['stderr']!r:.300}"
    if answer["code"] == 2 and not answer["stderr"].strip() and "recovered 0 messages" not in answer["stdout"]:
        return "exit 2 without a word"
    if answer["code"] == 0:
        if answer["unreadable"]:
            return f"the recovered bag does not read: {answer['unreadable']}"
        foreign = [m for m in answer["messages"] if written is not None and tuple(m) not in written]
        if foreign:
            return f"{len(foreign)} recovered messages were never written (e.g. {foreign[0][:2]})"
        if not answer["messages"]:
            return "exit 0 with no message"
    return None


def test_recover_on_randomly_damaged_bags_never_tracebacks(tmp_path):
    seed = int(os.environ.get("SEED", random.SystemRandom().randrange(2**32)))
    print(f"\nSEED={seed}")
    rng = random.Random(seed)
    written = write_small_bag(tmp_path / "pristine")
    reference = {(topic, t, data.hex()) for topic, t, data in written}
    data = (tmp_path / "pristine" / "pristine_0.mcap").read_bytes()
    jobs, kinds = [], []
    for index in range(BAGS):
        kind, content = damaged(rng, data)
        path = tmp_path / f"bag_{index:03d}.mcap"
        path.write_bytes(content)
        kinds.append(kind)
        jobs.append({"path": str(path), "out": str(tmp_path / "recovered" / str(index))})
    corpus, corpus_written = build_bag_corpus(tmp_path / "corpus")  # the fixed corpus too, its own pristine bag
    corpus_reference = {(topic, t, data.hex()) for topic, t, data in corpus_written}
    for case in corpus:
        kinds.append(case.name)
        jobs.append({"path": str(tmp_path / "corpus" / case.path), "out": str(tmp_path / "recovered_corpus" /
                                                                               str(len(jobs)))})
    answers = run_jobs(jobs)
    assert len(answers) == len(jobs)
    # (each write of the small bag is its own reference: CDR padding bytes may differ between writes)
    allowed = [reference] * BAGS + [corpus_reference if case.derived else None for case in corpus]
    wrong = [f"{kinds[i]} ({jobs[i]['path']}): {p}" for i, a in enumerate(answers)
             if (p := judge(a, allowed[i])) is not None]
    counts = {"recovered": sum(a.get("code") == 0 for a in answers),
              "refused": sum(a.get("code") == 2 for a in answers)}
    print(f"{len(jobs)} damaged bags: {counts}; wrong {len(wrong)}")
    assert not wrong, f"seed {seed}:\n" + "\n".join(wrong[:20])
    assert counts["recovered"] >= 0.3 * BAGS  # most damage leaves a readable beginning


def test_the_installed_recover_on_a_bit_flipped_and_an_overflowing_bag(tmp_path):
    from ship_gnc_bringup.harness import executable_path

    written = write_small_bag(tmp_path / "pristine")
    data = bytearray((tmp_path / "pristine" / "pristine_0.mcap").read_bytes())
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0x10
    overflow = bytearray(data)
    overflow[9:17] = b"\xff" * 8  # the first record's length: 2^64 - 1
    for name, content in (("flipped", flipped), ("overflow", overflow)):
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(bytes(content))
        done = subprocess.run([str(executable_path("ship_gnc_bringup", "ship-gnc")), "recover", str(path), "--out",
                               str(tmp_path / f"out_{name}")], capture_output=True, text=True, timeout=120)
        assert "Traceback" not in done.stdout + done.stderr, done.stderr
        assert done.returncode in (0, 2) and len(done.stderr.strip().splitlines()) <= 1, done.stderr
        if done.returncode == 0:
            assert 0 < int(done.stdout.split("recovered ")[1].split()[0]) < len(written)
            assert "damaged" in done.stdout  # what was skipped or where it stopped is said
