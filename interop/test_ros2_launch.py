"""``ros2 launch ship_gnc_bringup docking.launch.py`` with the real launch: it ends with the
mission, its exit code is the run's, every node stops cleanly, and parameters reach nodes in a
namespace or the launch refuses before any node starts.  Run with ``make interop``."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import yaml

from interop_kit import VENV, run_tool, ship_gnc_report

PROCESSES = ("recorder_node", "plant_node", "guidance_node", "navigation_node", "mpc_node", "mission_supervisor")


def _launch(env: dict[str, str], log: Path, *arguments: str) -> subprocess.Popen:
    with open(log, "w") as handle:  # its own process group, as a terminal would start it
        return subprocess.Popen(["ros2", "launch", "ship_gnc_bringup", "docking.launch.py", *arguments], env=env,
                                stdout=handle, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(launch: subprocess.Popen) -> None:
    if launch.poll() is None:
        os.killpg(launch.pid, signal.SIGINT)
        launch.wait(timeout=60)


def _param(env: dict[str, str], node: str, name: str) -> str:
    return run_tool(env, "ros2", "param", "get", node, name, "--no-daemon", "--spin-time", "5", timeout=60).stdout


def _direct_docking_s(env: dict[str, str], out: Path, scenario: str) -> int:
    """The simulated time the direct simulator (``ship-gnc run --direct``) docks at."""
    done = subprocess.run([str(VENV / "bin" / "ship-gnc"), "run", scenario, "--direct", "--no-report", "--out",
                           str(out)], env=env, capture_output=True, text=True, timeout=600)
    found = re.search(r"outcome: docked; (\d+) s simulated", done.stdout)
    assert done.returncode == 0 and found, done.stdout[-2000:] + done.stderr[-2000:]
    return int(found[1])


def test_a_lockstep_launch_docks_ends_by_itself_and_exits_0(ros2, ros_env, tmp_path):
    run = tmp_path / "run"
    launch = _launch(ros_env, tmp_path / "launch.log", "scenario:=dogleg_channel", f"run_directory:={run}")
    try:
        code = launch.wait(timeout=900)
    finally:
        _stop(launch)
    text = (tmp_path / "launch.log").read_text()
    assert code == 0, (code, text[-4000:])
    # lockstep is the direct run's twin: the same docking time (the kit once wrote 3110 s here; the
    # controller has changed since, and both now dock at 3120 s), unless the plant had to hold a
    # command (no answer within lockstep_wait_timeout_s of wall time on a loaded machine) and says so
    missed = "warning: the plant missed the step at t = " in text
    docked_s = re.search(r"outcome: docked; (\d+) s simulated", text)
    assert docked_s, text[-4000:]
    if not missed:
        assert int(docked_s[1]) == _direct_docking_s(ros_env, tmp_path / "direct", "dogleg_channel"), text[-4000:]
    assert "run outcome: docked (exit code 0)" in text and "Traceback" not in text, text[-4000:]
    for name in PROCESSES:
        assert re.search(rf"\[{name}-\d+\]: process has finished cleanly", text), f"{name}\n{text[-4000:]}"
    assert yaml.safe_load((run / "ship_gnc_run.yaml").read_text())["outcome"] == "docked"
    info = run_tool(ros_env, "ros2", "bag", "info", str(run / "bag"))
    counts = dict(re.findall(r"Topic: (\S+) \| Type: \S+ \| Count: (\d+)", info.stdout))
    assert info.returncode == 0 and int(counts["/ship/ground_truth"]) >= 311, info.stdout
    how = " (missed steps, said)" if missed else ", as the direct run"
    print(f"\nros2 launch, lockstep: docked at {docked_s[1]} s{how}, exit 0, "
          f"{text.count('finished cleanly')} processes finished cleanly, "
          f"{counts['/ship/ground_truth']} ground truths in the bag")


def test_a_namespaced_launch_applies_the_users_parameters_and_a_killed_node_exits_3(ros2, ros_env, tmp_path):
    user = tmp_path / "user.yaml"
    user.write_text(yaml.safe_dump({"/**/guidance": {"ros__parameters": {"lookahead_m": 61.0}},
                                    "/ship1/mpc": {"ros__parameters": {"scaled": {"position_per_m": 2.5}}}}))
    log = tmp_path / "launch.log"
    launch = _launch(ros_env, log, "scenario:=dogleg_channel", "namespace:=ship1", f"params_file:={user}",
                     "clock_mode:=realtime", "real_time_factor:=10.0", f"run_directory:={tmp_path / 'run'}")
    try:
        deadline = time.monotonic() + 180.0
        got = ""
        while "61.0" not in got and time.monotonic() < deadline and launch.poll() is None:
            got = _param(ros_env, "/ship1/guidance", "lookahead_m")
        assert "61.0" in got, got + log.read_text()[-3000:]
        assert "2.5" in _param(ros_env, "/ship1/mpc", "scaled.position_per_m")
        assert "10.0" in _param(ros_env, "/ship1/plant", "command_max_age_s")  # 1 s x the real-time factor
        pid = int(re.search(r"\[mpc_node-\d+\]: process started with pid \[(\d+)\]", log.read_text()).group(1))
        os.kill(pid, signal.SIGKILL)
        code = launch.wait(timeout=120)
    finally:
        _stop(launch)
    text = log.read_text()
    assert code == 3, (code, text[-3000:])
    assert "run outcome: node failed (exit code 3): 'mpc' was killed by signal 9" in text, text[-3000:]
    for name in [p for p in PROCESSES if p not in ("mpc_node", "mission_supervisor")]:
        assert re.search(rf"\[{name}-\d+\]: process has finished cleanly", text), f"{name}\n{text[-3000:]}"
    # stopped before it judged an end, the supervisor exits 1 (an interrupted run), never 0
    assert re.search(r"\[mission_supervisor-\d+\]: process has died \[pid \d+, exit code 1,", text), text[-3000:]
    # its bag holds /ship1/ship/...: ship-gnc report finds the run there (by itself and told)
    bag = tmp_path / "run" / "bag"
    info = run_tool(ros_env, "ros2", "bag", "info", str(bag))
    assert info.returncode == 0 and "Topic: /ship1/ship/ground_truth |" in info.stdout, info.stdout
    found = ship_gnc_report(bag, ros_env, tmp_path / "found.json")
    told = ship_gnc_report(bag, ros_env, tmp_path / "told.json", "--namespace", "ship1")
    assert found["namespace"] == told["namespace"] == "/ship1", found
    assert found["duration_s"] > 0 and found["min_hull_clearance_m"] > 0 and found["max_thrust"], found
    assert {k: v for k, v in found.items() if k != "bag"} == {k: v for k, v in told.items() if k != "bag"}
    print("\nros2 launch in /ship1: the file's values on /ship1/guidance and /ship1/mpc, the age scaled x10; "
          "SIGKILL of the MPC: exit 3, every other process finished cleanly; ship-gnc report of its bag: the run "
          f"in /ship1, {found['duration_s']:.0f} s, hull clearance {found['min_hull_clearance_m']:.1f} m")


def test_a_key_that_matches_no_node_stops_the_launch_before_any_node_starts(ros2, ros_env, tmp_path):
    user = tmp_path / "user.yaml"
    user.write_text(yaml.safe_dump({"plant": {"ros__parameters": {"seed": 3}}}))
    log = tmp_path / "launch.log"
    launch = _launch(ros_env, log, "scenario:=dogleg_channel", "namespace:=ship1", f"params_file:={user}",
                     f"run_directory:={tmp_path / 'run'}")
    try:
        code = launch.wait(timeout=180)
    finally:
        _stop(launch)
    text = log.read_text()
    assert code == 2, (code, text)
    assert "key 'plant': matches no node of this launch" in text and "/ship1/plant" in text, text
    assert "process started" not in text, text
    done = subprocess.run(["ros2", "launch", "ship_gnc_bringup", "docking.launch.py", "scenario:=atlantis"],
                          env=ros_env, capture_output=True, text=True, timeout=180)
    assert done.returncode == 2 and "atlantis" in done.stdout + done.stderr, done.stdout + done.stderr
    print("\nros2 launch: a key matching no node and an unknown scenario: exit 2, no node started")


def test_a_map_changed_between_the_launchs_check_and_its_nodes_is_refused(ros2, ros_env, tmp_path):
    """The launch path's one-map rule with the real ``ros2 launch``: the launch checks the
    scenario's map and hands its digest (``map_sha256``) to guidance and the supervisor; the
    map file is switched (a symlink replaced, as an editor's save or a second user would) once
    the launch prints its run directory, before its nodes have read it.  Guidance and the
    supervisor then read other land than the check judged: the launch must refuse, naming the
    map, and never sail or end docked on land the judge never saw."""
    maps = tmp_path / "maps"
    maps.mkdir()
    text = (Path(__file__).resolve().parents[1] / "config" / "maps" / "open_water.geojson").read_text()
    (maps / "checked.geojson").write_text(text)
    (maps / "edited.geojson").write_text(text + "\n")  # one byte more: other text, other digest
    current = maps / "current.geojson"
    current.symlink_to(maps / "checked.geojson")
    scenario_text = (Path(__file__).resolve().parents[1] / "config" / "scenarios" / "open_water_step.yaml").read_text()
    scenario = tmp_path / "open_water_step.yaml"
    scenario.write_text(scenario_text.replace("../maps/open_water.geojson", str(current)))
    log = tmp_path / "launch.log"
    launch = _launch(ros_env, log, f"scenario:={scenario}", f"run_directory:={tmp_path / 'run'}")
    try:
        deadline = time.monotonic() + 300.0
        while "ship-gnc: run directory" not in log.read_text() and launch.poll() is None:
            assert time.monotonic() < deadline, log.read_text()[-3000:]
            time.sleep(0.005)  # polling the launch's own log: the switch must come before the nodes read
        switched = maps / "switched.geojson"
        switched.symlink_to(maps / "edited.geojson")
        os.replace(switched, current)
        code = launch.wait(timeout=300)
    finally:
        _stop(launch)
    out = log.read_text()
    assert code != 0, out[-4000:]
    assert "the map is not the one the run checked" in out, out[-4000:]
    assert "outcome: docked" not in out and "Traceback" not in out, out[-4000:]
    print(f"\nros2 launch, map switched after the check: exit {code}, refused naming the map")
