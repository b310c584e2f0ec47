"""ship-gnc against the real ROS 2 tools: ``ros2 bag info/play`` on a fresh bag, ``ros2
launch`` of the launch file through a terminal's Ctrl-C, ``ros2 param set/describe`` on live
nodes, ``ros2 run`` of every executable (the launch's own ends: interop/test_ros2_launch.py).
Run with ``make interop``."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from interop_kit import REPO, TF_NOT_INSTALLED, VENV, run_tool

CONFIG = VENV / "share" / "ship_gnc_common" / "config" / "ship_gnc.yaml"
NODES = {"ship_plant": "plant_node", "ship_navigation": "navigation_node", "ship_mpc": "mpc_node",
         "ship_guidance": "guidance_node", "ship_gnc_bag": "recorder_node"}
TOOLS = {"ship_plant": ["step_experiment"], "ship_gnc_sim": ["docking_study", "mpc_experiments"],
         "ship_gnc_bringup": ["ship-gnc", "launch_parameters"]}
ERRORS = re.compile(r"\[ERROR\]|\[WARN\]|Failed|Traceback|Exception")


def _counts(info_text: str) -> dict[str, int]:
    """{topic: count} from ``ros2 bag info`` output."""
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"Topic: (\S+) \| Type: \S+ \| Count: (\d+)", info_text)}


@pytest.fixture(scope="module")
def demo_bag(tmp_path_factory, ros_env) -> Path:
    """The bag of ``make demo``'s run.  These tests are about the bag, so any outcome that
    ends a run normally will do (docked 0, time limit 1, collision 4, aborted 5); the
    outcome is printed (``make test`` judges docking)."""
    out = tmp_path_factory.mktemp("demo") / "run"  # ship-gnc run leases a domain of its own
    done = subprocess.run([str(VENV / "bin" / "ship-gnc"), "run", "south_harbour", "--out", str(out)],
                          env=ros_env, capture_output=True, text=True, timeout=900)
    assert done.returncode in (0, 1, 4, 5), done.stdout[-2000:] + done.stderr[-2000:]
    print("\n" + next((line for line in done.stdout.splitlines() if line.startswith("outcome:")), "no outcome line"))
    return out / "bag"


def test_ros2_bag_info_reads_the_directory_and_the_bare_mcap(ros2, ros_env, demo_bag):
    from mcap.reader import make_reader

    recorded = yaml.safe_load((demo_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    by_recorder = {t["topic_metadata"]["name"]: t["message_count"] for t in recorded["topics_with_message_count"]}
    with open(demo_bag / "bag_0.mcap", "rb") as stream:
        summary = make_reader(stream).get_summary()
    in_file = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    for target in (["ros2", "bag", "info", str(demo_bag)],
                   ["ros2", "bag", "info", str(demo_bag / "bag_0.mcap"), "-s", "mcap"]):
        done = run_tool(ros_env, *target)
        assert done.returncode == 0 and not ERRORS.search(done.stdout), done.stdout
        assert _counts(done.stdout) == by_recorder == in_file
        assert f"Messages:          {recorded['message_count']}" in done.stdout
    print(f"\nros2 bag info: {len(by_recorder)} topics, {recorded['message_count']} messages, as recorded")


def test_ros2_bag_play_publishes_every_message_without_an_error(ros2, ros_env, demo_bag, domain):
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    recorded = yaml.safe_load((demo_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    expected = next(t["message_count"] for t in recorded["topics_with_message_count"]
                    if t["topic_metadata"]["name"] == "/ship/ground_truth")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("interop_play_listener", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received = []
    node.create_subscription(Odometry, "/ship/ground_truth", received.append,
                             QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE))
    try:
        play = subprocess.Popen(["ros2", "bag", "play", str(demo_bag), "--rate", "200", "--delay", "3"],
                                env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        while play.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        deadline = time.monotonic() + 10.0
        while len(received) < expected and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        output = play.stdout.read()
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    # play exits 0 even when it logs "Failed to play": its output is the verdict; /tf and
    # /tf_static are ignored with a warning where tf2_msgs is not installed (test_bags_and_frames.py)
    output = "\n".join(line for line in output.splitlines() if not TF_NOT_INSTALLED.search(line))
    assert play.returncode == 0 and not ERRORS.search(output), output
    assert len(received) == expected, (len(received), expected)
    stamps = [m.header.stamp.sec for m in received]
    assert stamps == sorted(stamps)
    print(f"\nros2 bag play: {len(received)} of {expected} ground-truth messages received, no error or warning")


def _ros2_param(env, *args: str) -> str:
    done = run_tool(env, "ros2", "param", *args, "--no-daemon", "--spin-time", "5", timeout=60)
    return done.stdout


def _mission_state(env) -> str:
    """Guidance's latched mission state, or "" when none came within 30 s (guidance plans its
    route for seconds first, longer on a loaded machine: the caller asks again)."""
    try:
        done = run_tool(env, "ros2", "topic", "echo", "--once", "--no-daemon", "--qos-durability", "transient_local",
                        "--qos-reliability", "reliable", "/guidance/mission_state",
                        "diagnostic_msgs/msg/DiagnosticArray", timeout=30)
    except subprocess.TimeoutExpired:
        return ""
    found = re.search(r"message: (\w+)", done.stdout)
    return found.group(1) if found else ""


def test_ros2_launch_answers_param_set_and_stops_cleanly_on_a_terminal_ctrl_c(ros2, ros_env, tmp_path):
    """In real time (x20, so the run outlasts the parameter calls) the nodes answer ros2 param as
    declared; a terminal's Ctrl-C stops every node cleanly, the bag is complete, and ros2 launch
    exits 1 (an interrupted run, as ship-gnc run)."""
    bag = tmp_path / "bag"
    log = tmp_path / "launch.log"
    with open(log, "w") as handle:  # its own process group: Ctrl-C in a terminal signals the whole group
        launch = subprocess.Popen(["ros2", "launch", "ship_gnc_bringup", "docking.launch.py",
                                   "scenario:=dogleg_channel", "clock_mode:=realtime", "real_time_factor:=20.0",
                                   f"bag_directory:={bag}"],
                                  env=ros_env, stdout=handle, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 180.0
        state = ""
        while not state and time.monotonic() < deadline and launch.poll() is None:
            state = _mission_state(ros_env)
        assert state, log.read_text()[-3000:]
        described = _ros2_param(ros_env, "describe", "/guidance", "lookahead_m")
        assert "Type: double" in described and "[m]" in described and "Min value: 0.0" in described, described
        assert "Set parameter successful" in _ros2_param(ros_env, "set", "/guidance", "lookahead_m", "30.0")
        assert "30.0" in _ros2_param(ros_env, "get", "/guidance", "lookahead_m")
        refused = _ros2_param(ros_env, "set", "/guidance", "safety_margin_m", "1.0")
        assert "Setting parameter failed" in refused and "read-only" in refused, refused
        refused = _ros2_param(ros_env, "set", "/guidance", "lookahead_m", "-3.0")
        assert "Setting parameter failed" in refused, refused
        assert "Set parameter successful" in _ros2_param(ros_env, "set", "/mpc", "scaled.position_per_m", "2.0")
        refused = _ros2_param(ros_env, "set", "/mpc", "thesis.stage_factor", "0.1")
        assert "Setting parameter failed" in refused and "no effect" in refused, refused
        # the staleness limit is a wall-time budget: scaled by the real-time factor
        assert "20.0" in _ros2_param(ros_env, "get", "/plant", "command_max_age_s")
        assert launch.poll() is None, log.read_text()[-3000:]  # still running: the parameter calls saw a live run
    finally:
        os.killpg(launch.pid, signal.SIGINT)  # the terminal's SIGINT to every process; launch sends its own too
        code = launch.wait(timeout=60)
    text = log.read_text()
    assert code == 1 and "Traceback" not in text and "KeyboardInterrupt" not in text, (code, text[-3000:])
    assert "run outcome: time limit (exit code 1): interrupted" in text, text[-3000:]
    for name in NODES.values():
        assert re.search(rf"\[{name}-\d+\]: process has finished cleanly", text), f"{name}\n{text[-3000:]}"
    # stopped before it judged an end, the supervisor exits 1 (an interrupted run), never 0
    assert re.search(r"\[mission_supervisor-\d+\]: process has died \[pid \d+, exit code 1,", text), text[-3000:]
    info = run_tool(ros_env, "ros2", "bag", "info", str(bag / "bag_0.mcap"), "-s", "mcap")
    assert info.returncode == 0 and _counts(info.stdout), info.stdout  # footer and rosbag2 record present
    assert (bag / "metadata.yaml").is_file()
    print(f"\nros2 launch: params refused/applied as declared; {text.count('finished cleanly')} processes "
          f"finished cleanly after the double SIGINT, exit 1, 0 tracebacks, bag complete")


@pytest.mark.parametrize(("package", "executable"), sorted(NODES.items()))
def test_ros2_run_starts_every_node_and_ctrl_c_stops_it(ros2, ros_env, tmp_path, package, executable):
    args = ["--ros-args", "--params-file", str(CONFIG)]
    if executable == "recorder_node":
        args += ["-p", f"bag_directory:={tmp_path / 'bag'}"]
    log = tmp_path / "run.log"
    with open(log, "w") as handle:
        proc = subprocess.Popen(["ros2", "run", package, executable, *args], env=ros_env, stdout=handle,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        node = executable.removesuffix("_node")
        deadline = time.monotonic() + 60.0
        listed = ""
        while f"/{node}" not in listed.split() and time.monotonic() < deadline and proc.poll() is None:
            listed = run_tool(ros_env, "ros2", "node", "list", "--no-daemon", "--spin-time", "2", timeout=30).stdout
        assert f"/{node}" in listed.split(), log.read_text()
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=30)
    text = log.read_text()
    assert code == 0 and "Traceback" not in text, text


@pytest.mark.parametrize(("package", "executable"), [(p, e) for p, es in sorted(TOOLS.items()) for e in es])
def test_ros2_run_of_every_other_executable(ros2, ros_env, package, executable):
    done = run_tool(ros_env, "ros2", "run", package, executable, "--help", timeout=120)
    assert done.returncode == 0 and "usage" in done.stdout.lower(), done.stdout


def test_the_interop_suite_is_not_part_of_make_test():
    assert not list(REPO.glob("src/*/test/test_ros2_tools.py"))
    assert "interop" not in (REPO / "Makefile").read_text().split("test: setup")[1].split("\n\n")[0]
