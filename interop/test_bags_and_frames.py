"""Bags, frames and the live view against the real ROS 2 tools (``make interop``).

One South Harbour run recorded twice at once, by the ship-gnc recorder and by rosbag2's own
``ros2 bag record`` (``ship-gnc run --wait-for-recorder rosbag2_recorder``): ``ros2 bag
info/play`` accept the ship-gnc bag with ``/tf``, ``/tf_static``, ``/guidance/run_files`` and
the MCAP attachments; ``ros2 topic echo /tf`` on the played bag once a tf2_msgs with upstream's
definition is built (colcon, in a temporary workspace: the wheels have none); ``ship-gnc
report`` of rosbag2's bag gives every figure, hull clearance included, equal to the ship-gnc
bag's; the start-up statuses are only the recorder's handshake in either bag; ``ros2 run`` of
the live view node and Ctrl-C.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from interop_kit import TF_NOT_INSTALLED, VENV, run_tool, ship_gnc_report

TOPICS = ["/clock", "/diagnostics", "/ship/pose", "/ship/twist", "/ship/thrust", "/ship/ground_truth",
          "/ship/thrust_cmd", "/guidance/reference", "/guidance/speed_limit", "/guidance/route", "/guidance/markers",
          "/guidance/mission_state", "/guidance/run_files", "/guidance/corridor", "/navigation/state",
          "/navigation/odom", "/mpc/predicted_path", "/mpc/thrust_need"]
FIGURES = ("docked", "min_hull_clearance_m", "final_position_error_m", "final_heading_error_deg", "energy_j",
           "saturated_share", "max_thrust", "waypoint_switches", "time_to_dock_s")
TF2_MSGS_PACKAGE_XML = """<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs/msg/TFMessage only, for the interop suite</description>
  <maintainer email="nobody@example.invalid">interop</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
"""
TF2_MSGS_CMAKE = """cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)
find_package(ament_cmake REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg" DEPENDENCIES geometry_msgs)
ament_package()
"""


def _counts(info_text: str) -> dict[str, tuple[str, int]]:
    """{topic: (type, count)} from ``ros2 bag info`` output."""
    return {m.group(1): (m.group(2), int(m.group(3)))
            for m in re.finditer(r"Topic: (\S+) \| Type: (\S+) \| Count: (\d+)", info_text)}


@pytest.fixture(scope="module")
def two_bags(tmp_path_factory, ros_env, domain) -> tuple[Path, Path]:
    """(ship-gnc's bag, rosbag2's bag) of one South Harbour run on this suite's domain."""
    root = tmp_path_factory.mktemp("recorded")
    rosbag2_dir = root / "rosbag2"
    log = open(root / "record.log", "w")  # noqa: SIM115 - closed below
    # without --use-sim-time: with it rosbag2 subscribes only once /clock has passed 0 (rclcpp's
    # wait_until_started), after the lockstep plant's first step, so --wait-for-recorder below
    # would wait for it in vain, and without that wait its bag began 50-110 s into the run on a
    # loaded machine.  Its log times are then wall times; the report reads the stamps (sim time)
    record = subprocess.Popen(["ros2", "bag", "record", "-s", "mcap", "-o", str(rosbag2_dir),
                               *TOPICS], env=ros_env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while "Listening for topics" not in (root / "record.log").read_text() and time.monotonic() < deadline:
            assert record.poll() is None, (root / "record.log").read_text()
            time.sleep(0.1)
        env = {**ros_env, "SHIP_GNC_FORCE_DOMAIN_ID": str(domain)}  # join the domain rosbag2 records
        # the lockstep plant steps once rosbag2's recorder takes every per-step topic too (without
        # it, on a loaded machine rosbag2 subscribed late: its bag began at t = 50-110 s, energy -6 %)
        done = subprocess.run([str(VENV / "bin" / "ship-gnc"), "run", "south_harbour", "--out", str(root / "run"),
                               "--wait-for-recorder", "rosbag2_recorder"],
                              env=env, capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
        (root / "run.log").write_text(done.stdout)
    finally:
        os.killpg(record.pid, signal.SIGINT)
        record.wait(timeout=60)
        log.close()
    text = (root / "record.log").read_text()
    assert "Traceback" not in text and (rosbag2_dir / "metadata.yaml").is_file(), text[-3000:]
    print(f"\nros2 bag record: {len(_counts(run_tool(ros_env, 'ros2', 'bag', 'info', str(rosbag2_dir)).stdout))} "
          "topics recorded")
    return root / "run" / "bag", rosbag2_dir


def test_ros2_bag_info_lists_the_frames_and_the_run_files(ros2, ros_env, two_bags):
    ours, _ = two_bags
    for target in ([str(ours)], [str(ours / "bag_0.mcap"), "-s", "mcap"]):
        done = run_tool(ros_env, "ros2", "bag", "info", *target)
        assert done.returncode == 0 and "[ERROR]" not in done.stdout, done.stdout
        counts = _counts(done.stdout)
        assert counts["/tf"][0] == counts["/tf_static"][0] == "tf2_msgs/msg/TFMessage"
        assert counts["/tf"][1] == counts["/navigation/odom"][1] > 400 and counts["/tf_static"][1] == 1
        assert counts["/guidance/run_files"] == ("std_msgs/msg/String", 1)
    print(f"\nros2 bag info: /tf {counts['/tf'][1]}, /tf_static 1, /guidance/run_files 1 (attachments ignored)")


def _tf2_msgs_prefix(tmp_path: Path, env: dict[str, str]) -> Path | None:
    """An install prefix with tf2_msgs (upstream's TFMessage.msg), built by colcon with the ROS
    tools' CMake packages; None when they cannot build one (the reason is printed)."""
    prefix = os.environ.get("ROS_TOOLS_PREFIX")
    colcon = shutil.which("colcon", path=env.get("PATH"))
    if not prefix or not colcon:
        print("no ROS_TOOLS_PREFIX/colcon: tf2_msgs not built")
        return None
    from ship_gnc_bag.tf_frames import TF_MSG_TEXT

    package = tmp_path / "ws" / "src" / "tf2_msgs"
    (package / "msg").mkdir(parents=True)
    (package / "msg" / "TFMessage.msg").write_text(TF_MSG_TEXT)
    (package / "package.xml").write_text(TF2_MSGS_PACKAGE_XML)
    (package / "CMakeLists.txt").write_text(TF2_MSGS_CMAKE)
    build_env = {**env, "CMAKE_PREFIX_PATH": prefix, "AMENT_PREFIX_PATH": f"{prefix}:{env['AMENT_PREFIX_PATH']}"}
    ws = tmp_path / "ws"
    done = subprocess.run([colcon, "build", "--merge-install", "--base-paths", str(ws / "src"),
                           "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
                           "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={prefix}/bin/python"],
                          cwd=ws, env=build_env, capture_output=True, text=True, timeout=900)
    if done.returncode != 0:
        print("tf2_msgs did not build:\n" + (done.stdout + done.stderr)[-2000:])
        return None
    return ws / "install"


def test_ros2_bag_play_plays_every_topic_and_tf_where_the_type_exists(ros2, ros_env, two_bags, tmp_path):
    ours, _ = two_bags
    # without tf2_msgs (the tools built from source): every other topic, /tf named as ignored
    play = run_tool(ros_env, "ros2", "bag", "play", str(ours), "--rate", "500", timeout=300)
    warnings = [line for line in play.stdout.splitlines() if re.search(r"\[WARN\]|\[ERROR\]|Failed", line)]
    assert play.returncode == 0 and "Failed to play" not in play.stdout, play.stdout[-3000:]
    assert all(TF_NOT_INSTALLED.search(w) for w in warnings), warnings
    assert {t for w in warnings for t in re.findall(r"Ignoring a topic '(/tf\w*)'", w)} == {"/tf", "/tf_static"}
    print(f"\nros2 bag play without tf2_msgs: exit 0, {len(warnings)} warnings, all on /tf and /tf_static: "
          + "; ".join(w.split("]: ", 1)[-1][:60] for w in warnings))
    tf_prefix = _tf2_msgs_prefix(tmp_path, ros_env)
    assert tf_prefix is not None, "could not build tf2_msgs to check /tf with the real tools"
    site = next((tf_prefix / "lib").glob("python3*/site-packages"))
    env = {**ros_env, "AMENT_PREFIX_PATH": f"{tf_prefix}:{ros_env['AMENT_PREFIX_PATH']}",
           "LD_LIBRARY_PATH": f"{tf_prefix / 'lib'}:{ros_env.get('LD_LIBRARY_PATH', '')}",
           "PYTHONPATH": f"{site}:{ros_env.get('PYTHONPATH', '')}"}
    echo = subprocess.Popen(["ros2", "topic", "echo", "--no-daemon", "/tf", "tf2_msgs/msg/TFMessage",
                             "--qos-reliability", "reliable"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    static = subprocess.Popen(["ros2", "topic", "echo", "--once", "--no-daemon", "/tf_static",
                               "tf2_msgs/msg/TFMessage", "--qos-durability", "transient_local",
                               "--qos-reliability", "reliable"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        play = run_tool(env, "ros2", "bag", "play", str(ours), "--rate", "100", "--delay", "5", timeout=300)
    finally:
        os.killpg(echo.pid, signal.SIGINT)
        echoed = echo.communicate(timeout=30)[0]
        static_text = static.communicate(timeout=60)[0]
    assert play.returncode == 0 and not re.search(r"\[WARN\]|\[ERROR\]|Failed", play.stdout), play.stdout[-3000:]
    frames = re.findall(r"frame_id: (\S+)\s+child_frame_id: (\S+)", echoed)
    assert frames and set(frames) == {("odom", "base_link")}, echoed[-2000:]
    assert re.search(r"frame_id: map\s+child_frame_id: odom", static_text), static_text[-2000:]
    print(f"ros2 bag play with tf2_msgs built: no warning; ros2 topic echo /tf: {len(frames)} odom -> base_link; "
          "/tf_static: map -> odom")


def _report(bag: Path, env: dict[str, str], tmp: Path) -> dict:
    return ship_gnc_report(bag, env, tmp / f"{bag.name}.json")


def test_report_of_rosbag2s_own_bag_gives_every_figure_of_ours(ros2, ros_env, two_bags, tmp_path):
    ours, theirs = two_bags
    info = yaml.safe_load((theirs / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    alone = tmp_path / "alone"
    shutil.copytree(ours, alone)  # without ship_gnc_run.yaml beside it
    mine, rosbag2s, ours_alone = (_report(b, ros_env, tmp_path) for b in (ours, theirs, alone))
    for name in FIGURES:
        assert rosbag2s[name] is not None and ours_alone[name] is not None, name
        assert rosbag2s[name] == pytest.approx(mine[name]), name
        assert ours_alone[name] == pytest.approx(mine[name]), name
    print(f"\nship-gnc report of rosbag2's bag (version {info['version']}, {info['message_count']} messages): "
          f"hull clearance {rosbag2s['min_hull_clearance_m']:.3f} m, every figure equal to the ship-gnc bag's")


def test_start_up_statuses_are_only_the_recorders_handshake(ros2, ros_env, two_bags):
    """Before the first step only the ship-gnc recorder speaks on /diagnostics (its matches are
    the handshake ``ship-gnc run`` waits on: a change, or one a wall second), in our bag and in
    rosbag2's: no other status is stamped 0 or beyond the run's sim time, and the statuses
    logged at t = 0 (what ``ros2 bag play`` sends in one burst) are about one a second of start-up."""
    from ship_gnc_bag.bag_read import read_bag

    ours, _ = two_bags
    start_up_s = float(re.search(r"graph connected in ([\d.]+) s", (ours.parent.parent / "run.log").read_text())[1])
    for bag in two_bags:
        at_zero: dict[str, int] = {}
        stamps = []
        for _, log_time, array in read_bag(bag, topics={"/diagnostics"}):
            stamp = array.header.stamp.sec + 1e-9 * array.header.stamp.nanosec
            for status in array.status:
                stamps.append((status.name.split(":")[0], stamp))
                if log_time == 0:
                    at_zero[status.name] = at_zero.get(status.name, 0) + 1
        assert sum(at_zero.values()) <= start_up_s + 20, (bag, at_zero, start_up_s)  # one a second, and changes
        assert {node for node, s in stamps if s == 0} <= {"recorder"}, (bag, stamps[:20])
        assert max(s for _, s in stamps) < 10_000.0, bag  # sim time (South Harbour docks at ~4900 s), not wall
        print(f"\n{bag.name}: {sum(at_zero.values())} of {len(stamps)} statuses logged at t = 0 {at_zero}, "
              f"stamped 0 only the recorder's (start-up {start_up_s:.1f} s)")


def test_ros2_run_of_the_live_view_serves_and_ctrl_c_stops_it(ros2, ros_env, tmp_path):
    log = tmp_path / "live.log"
    with open(log, "w") as handle:
        proc = subprocess.Popen(["ros2", "run", "ship_gnc_bringup", "live_view_node", "--ros-args", "-p", "port:=0"],
                                env=ros_env, stdout=handle, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while "live view on ws://127.0.0.1:" not in log.read_text() and time.monotonic() < deadline:
            assert proc.poll() is None, log.read_text()
            time.sleep(0.1)
        assert "live view on ws://127.0.0.1:" in log.read_text(), log.read_text()
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=30)
    assert code == 0 and "Traceback" not in log.read_text(), log.read_text()
