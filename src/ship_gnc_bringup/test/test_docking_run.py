"""End to end: `ship-gnc run` as a user runs it (every node its own process), the bag it
records, the report, recovery after SIGKILL, and every kind of bad input."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fault_run import FaultRun, children
from readme_sample import check_sample, readme_sample

from gnc_testkit import SHIP_GNC, scenario_copy, ship_gnc
from ship_gnc_bringup.harness import poll_until

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

def truth_series(bag: Path) -> np.ndarray:
    from ship_gnc_bag.bag_read import read_bag

    rows = []
    for _, _, m in read_bag(bag, topics={"/ship/ground_truth"}):
        p, q, v = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
        rows.append((m.header.stamp.sec, m.header.stamp.nanosec, p.x, p.y, q.z, q.w, v.linear.x, v.linear.y,
                     v.angular.z))
    return np.array(rows)


@pytest.fixture(scope="module")
def south_harbour_run(tmp_path_factory) -> Path:
    """The demo's own command (``make demo``: ``ship-gnc run south_harbour --out DIR``) once for
    this file; its printed output kept beside the run as ``stdout.txt``."""
    out = tmp_path_factory.mktemp("south_harbour") / "demo_south_harbour_20000101_000000"
    result = ship_gnc("run", "south_harbour", "--out", str(out), timeout=1800.0)
    print(result.stdout[-3000:])
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (out.parent / "stdout.txt").write_text(result.stdout)
    return out


def test_the_readme_sample_is_what_make_demo_prints(south_harbour_run):
    """README.md's sample block is what the demo's command printed (tools/readme_sample.py)."""
    printed = (south_harbour_run.parent / "stdout.txt").read_text()
    print(printed)  # the sample, as this run printed it
    check_sample(readme_sample(), printed.splitlines())


def check_docked(run: Path) -> dict:
    report = json.loads((run / "report.json").read_text())
    assert report["docked"] is True
    assert report["final_position_error_m"] < 5.0 and report["final_heading_error_deg"] < 5.0
    assert report["min_hull_clearance_m"] > 0.0  # the hull never touched land
    print(f"\n{run.name}: docked at {report['time_to_dock_s']:.0f} s, final error "
          f"{report['final_position_error_m']:.2f} m {report['final_heading_error_deg']:.2f} deg, "
          f"minimum hull clearance {report['min_hull_clearance_m']:.2f} m")
    return report


def test_south_harbour_docks_with_the_ferry(south_harbour_run):
    report = check_docked(south_harbour_run)
    assert report["waypoint_switches"] >= 3
    for name in ("trajectory.png", "states.png", "thrust.png"):
        assert (south_harbour_run / name).stat().st_size > 10_000


def test_the_bags_mpc_statistics_cover_every_step_of_the_run(south_harbour_run):
    """The report's MPC step and solve times come from the MPC's last status in the bag;
    `ship-gnc run` stops the plant and waits for one more, so it counts every step."""
    from ship_gnc_bag.bag_read import read_bag
    from ship_gnc_common.ros_conversions import latest_status_values

    statuses = [m for _, _, m in read_bag(south_harbour_run / "bag", topics={"/diagnostics"})]
    mpc = latest_status_values(statuses, "mpc")
    steps = len(np.unique(truth_series(south_harbour_run / "bag")[:, 0]))
    # the MPC answers every step the plant published except, possibly, the very last one
    assert int(mpc["steps"]) >= steps - 1 > 200
    report = json.loads((south_harbour_run / "report.json").read_text())
    assert report["mpc_solve_time_median_ms"] == float(mpc["solve_time_median_ms"])


def test_every_status_in_the_bag_is_stamped_with_a_sim_time_of_the_run(south_harbour_run):
    """No node but the recorder sends a status before its clock runs (status_gate.py): none
    is stamped 0 (an MPC that had not heard /clock yet stamped 0 a status recorded at 15 s)
    nor with the wall clock (the plant, the clock's source, stamped its own with it), every
    stamp within the run's simulated time.  The recorder's start-up statuses are the
    handshake ``ship-gnc run`` waits on (sent on a change of its matches, or once a second)."""
    from ship_gnc_bag.bag_read import read_bag

    at_zero: dict[str, int] = {}
    stamps: dict[str, float] = {}
    for _, _, array in read_bag(south_harbour_run / "bag", topics={"/diagnostics"}):
        stamp = array.header.stamp.sec + 1e-9 * array.header.stamp.nanosec
        for status in array.status:
            node = status.name.split(":")[0]
            if stamp == 0.0:
                at_zero[node] = at_zero.get(node, 0) + 1
            stamps[node] = max(stamps.get(node, 0.0), stamp)
    end_s = truth_series(south_harbour_run / "bag")[-1, 0]
    print(f"\nstatuses stamped 0: {at_zero}; latest stamp per node {stamps}, last ground truth {end_s:.0f} s")
    assert set(at_zero) <= {"recorder"}, at_zero
    assert set(stamps) == {"plant", "guidance", "navigation", "mpc", "recorder"}
    assert all(0.0 < s <= end_s + 60.0 for s in stamps.values()), stamps  # a minute past the end at most


def test_low_latency_run_docks_with_the_mpc_polling_on_its_own_core(tmp_path):
    from ship_gnc_bag.bag_read import read_bag
    from ship_gnc_common.ros_conversions import latest_status_values

    # the open-water step (410 s of sim time): the polling path, not the route, is under test
    result = ship_gnc("run", "open_water_step", "--low-latency", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stdout[-3000:]
    check_docked(tmp_path / "run")
    statuses = [m for _, _, m in read_bag(tmp_path / "run" / "bag", topics={"/diagnostics"})]
    mpc = latest_status_values(statuses, "mpc")
    # the polling path ran (how many states it took depends on the machine's load: a step slower
    # than the 20 ms window is taken by the executor instead)
    assert 0 < int(mpc["states_busy_polled"]) <= int(mpc["steps"])


def test_south_harbour_docks_under_the_thesis_upper_bias(tmp_path):
    """The thesis's upper bias (1e6 N north, 1e5 N east, 1e5 N m) on the whole approach.  In the
    direct simulator (the same blocks in one process, test_direct.py shows it the graph's twin):
    the graph docks South Harbour once, for the other tests of this file."""
    scenario = scenario_copy(tmp_path, "south_harbour", replace=(
        "disturbances: {}", "disturbances: {bias: {force_north_n: 1.0e6, force_east_n: 1.0e5, moment_down_nm: 1.0e5}}"))
    result = ship_gnc("run", str(scenario), "--direct", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stdout[-3000:]
    check_docked(tmp_path / "run")


def test_dogleg_channel_docks(tmp_path):
    result = ship_gnc("run", "dogleg_channel", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stdout[-3000:]
    check_docked(tmp_path / "run")


# a scenario addition for the runs that are compared step by step: the plant waits for each
# step's command as long as a live graph may take (with the default 2 s of wall time, a node
# held up that long by load, yet not long enough for the run monitor to call it frozen, made
# the plant hold the last command: the runs were no longer each other's or the direct run's twin)
PATIENT_PLANT = "  plant: {lockstep_wait_timeout_s: 120.0}\n"


def test_two_lockstep_runs_are_identical(tmp_path):
    runs = []
    scenario = scenario_copy(tmp_path, "open_water_step", extra=PATIENT_PLANT)
    for k in range(2):
        result = ship_gnc("run", str(scenario), "--out", str(tmp_path / f"run{k}"))
        assert result.returncode == 0, result.stdout[-2000:]
        series = truth_series(tmp_path / f"run{k}" / "bag")
        # a step the plant re-sent while the graph connected is recorded twice: keep one
        _, first = np.unique(series[:, 0] * 1e9 + series[:, 1], return_index=True)
        runs.append(series[np.sort(first)])
    a, b = runs
    # each run ends when `ship-gnc run` sees the docked state, a few steps later or earlier;
    # every step both runs have must be the same (decoded values: rclpy leaves CDR padding unset)
    n = min(len(a), len(b))
    assert a[n - 1, 0] >= 180  # the common part covers the whole step response, to docked
    assert np.array_equal(a[:n], b[:n])


def test_a_lockstep_run_whose_plant_missed_steps_says_so(tmp_path):
    """A lockstep run is the direct run's twin only if every step was answered: a plant that
    held a command because none came within lockstep_wait_timeout_s (a loaded machine) is
    named on stderr, not left to show up as a different trajectory (here forced: 0.1 ms, less
    than the three hops plant -> navigation -> MPC -> plant take).  The run can be shorter than
    the plant's diagnostics period: the warning must not depend on a status that happened to come."""
    scenario = scenario_copy(tmp_path, "open_water_step", extra="  plant: {lockstep_wait_timeout_s: 0.0001}\n")
    result = ship_gnc("run", str(scenario), "--out", str(tmp_path / "run"), "--no-report")
    # the plant running on without commands leaves the MPC's states stale: where its fallback
    # then answers FALLBACK_STREAK_LIMIT steps in a row the run ends `node failed` naming it
    # (issue 18: never a silent time limit); either way the missed steps are named
    assert result.returncode in (0, 1) or (
        result.returncode == 3 and "outcome: node failed: mpc: answered its fallback" in result.stdout), \
        result.stdout[-2000:] + result.stderr[-2000:]
    if result.returncode == 3:
        # ended by the streak within seconds, maybe before any plant status came: the outcome
        # names why the MPC fell back (its states went stale while the plant went on)
        assert "(last: stale: " in result.stdout, result.stdout[-2000:]
    else:
        assert "warning: the plant missed the step at t = " in result.stderr, result.stdout[-2000:] + result.stderr
        assert "not the deterministic one" in result.stderr


def test_bag_reads_back_with_rosbags_mcap_ros2_and_rclpy(south_harbour_run):
    from rclpy.serialization import deserialize_message
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from ship_gnc_bag.bag_read import mcap_file, read_bag
    from ship_gnc_bag.recorder_node import message_class

    bag = south_harbour_run / "bag"
    ours = truth_series(bag)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    for path in (bag, mcap_file(bag)):  # the rosbag2 directory and the bare .mcap
        with AnyReader([path], default_typestore=typestore) as reader:
            conns = [c for c in reader.connections if c.topic == "/ship/ground_truth"]
            xs = [reader.deserialize(raw, c.msgtype).pose.pose.position.x for c, _, raw in reader.messages(conns)]
        assert np.array_equal(np.array(xs), ours[:, 2])
    from mcap.reader import make_reader

    with open(mcap_file(bag), "rb") as handle:
        reader = make_reader(handle)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schema = next(s for s in summary.schemas.values() if s.name == "nav_msgs/msg/Odometry")
        assert schema.encoding == "ros2msg"
        assert ("=" * 80 + "\nMSG: geometry_msgs/PoseWithCovariance") in schema.data.decode()
        channel = next(c for c in summary.channels.values() if c.topic == "/ship/ground_truth")
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_") and "reliability: reliable" in \
            channel.metadata["offered_qos_profiles"]
        raws = [m.data for _, ch, m in reader.iter_messages(topics=["/ship/ground_truth"])]
        assert any(m.name == "rosbag2" for m in reader.iter_metadata())
    cls = message_class("nav_msgs/msg/Odometry")
    assert np.array_equal(np.array([deserialize_message(r, cls).pose.pose.position.x for r in raws]), ours[:, 2])
    assert [m.pose.pose.position.x for _, _, m in read_bag(bag, topics={"/ship/ground_truth"})] == list(ours[:, 2])
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["ros_distro"] == "jazzy"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/ship/ground_truth"] == len(ours)


def test_sigkill_of_the_recorder_then_recover_keeps_all_but_the_last_second(tmp_path):
    """SIGKILL the recorder once the run is 150 simulated seconds in (judged from the run's own
    progress lines, not from the bag's size: under load the first 200 kB may hold only start-up
    messages); `ship-gnc recover` keeps every ground truth up to the last flush."""
    from ship_gnc_bag.bag_read import mcap_file

    out = tmp_path / "run"
    run = FaultRun(["south_harbour", "--out", str(out), "--real-time", "100", "--progress-period", "0.5"])
    try:
        run.wait_for_line("graph connected", 120.0)
        poll_until(lambda: run.last_progress_s() >= 150.0 or run.exited_at is not None, 120.0,
                   "a progress line past t = 150 s")
        sim_s_before_kill = run.last_progress_s()
        killed_at = run.signal_node("recorder", signal.SIGKILL)
        code = run.wait(120.0)
    finally:
        run.kill()
    assert code != 0 and "recorder" in run.output  # the run names the dead node
    recovered = tmp_path / "recovered"
    result = ship_gnc("recover", str(mcap_file(out / "bag")), "--out", str(recovered))
    assert result.returncode == 0, result.stdout + result.stderr
    series = truth_series(recovered)
    assert np.all(np.diff(series[:, 0]) > 0)
    print(f"\nrecovered {len(series)} ground-truth messages (to t = {series[-1, 0]:.0f} s) after SIGKILL at "
          f"t >= {sim_s_before_kill:.0f} s; the run ended {run.exited_at - killed_at:.1f} s after the kill")
    # paced at 100x: one wall second is at most 100 s of sim time, the flush period 0.5 s
    assert series[-1, 0] >= sim_s_before_kill - (100.0 + 10.0)  # at most one wall second plus a step lost
    assert re.search(r"\d+ s simulated in", run.output)


@pytest.mark.parametrize(("edit", "needle"), [
    (("vessel: ropax_ferry", "vessel: ropax_ferry\n  tide_m: 1.0"), "scenario.tide_m"),
    (("helsinki_south_harbour.geojson", "atlantis.geojson"), "does not exist"),
    (("berth: {x_east_m: -1930.0", "berth: {x_east_m: -2500.0"), "on land"),
    (("disturbances: {}", "disturbances: {}\n  navigation: {estimator.magic: true}"),
     "scenario.navigation.estimator.magic"),
    (("disturbances: {}", "disturbances: {}\n  navigation: {estimator.enabled: 1.5}"),
     "scenario.navigation.estimator.enabled"),
])
def test_bad_scenarios_fail_before_any_node_starts(tmp_path, edit, needle):
    scenario = scenario_copy(tmp_path, "south_harbour", replace=edit)
    result = ship_gnc("run", str(scenario), "--out", str(tmp_path / "run"))
    assert result.returncode == 2 and needle in result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    assert not (tmp_path / "run" / "logs").exists()  # nothing was started


def test_unreachable_berth_is_named(tmp_path):
    scenario = scenario_copy(tmp_path, "south_harbour", extra="  guidance: {safety_margin_m: 120.0}\n")
    result = ship_gnc("run", str(scenario), "--out", str(tmp_path / "run"))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "unreachable" in result.stderr or "from an obstacle" in result.stderr


def test_a_node_crashing_mid_run_is_named_and_the_bag_stays_readable(tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.Popen([str(SHIP_GNC), "run", "south_harbour", "--out", str(out), "--real-time", "100"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    bag_file = out / "bag" / "bag_0.mcap"
    poll_until(lambda: bag_file.exists() and bag_file.stat().st_size >= 100_000, 60.0, "100 kB of bag")
    mpc = children(proc.pid).get("mpc_node")
    assert mpc
    os.kill(mpc, signal.SIGKILL)
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 3 and "'mpc' exited early" in stdout
    assert "Traceback" not in stdout.split("outcome:")[1]
    report = json.loads((out / "report.json").read_text())
    assert report["messages_read"] > 0 and not report["truncated"]


def test_report_on_truncated_foreign_and_garbage_files(tmp_path, south_harbour_run):
    from ship_gnc_bag.bag_read import mcap_file

    whole = mcap_file(south_harbour_run / "bag")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    result = ship_gnc("report", str(cut))
    # what can be read is reported, and the exit code says the bag is damaged
    assert result.returncode == 2 and "TRUNCATED" in result.stdout and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "truncated" in result.stderr
    foreign = tmp_path / "foreign"  # a ros2 bag written by another program, with none of our topics
    _write_foreign_bag(foreign)
    result = ship_gnc("report", str(foreign))
    assert "not in this bag" in result.stdout and "Traceback" not in result.stderr
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"this is not an mcap file at all" * 10)
    result = ship_gnc("report", str(garbage))
    assert result.returncode == 2 and "Traceback" not in result.stderr and "garbage.mcap" in result.stderr
    result = ship_gnc("report", str(tmp_path / "nothing_here"))
    assert result.returncode == 2 and "does not exist" in result.stderr


def _write_foreign_bag(directory: Path) -> None:
    """A rosbag2-style bag directory written with the mcap library's own writer (not ours):
    two std_msgs/String messages on /chatter, CDR-serialized by rclpy."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    directory.mkdir()
    with open(directory / "chatter_0.mcap", "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="a foreign recorder")
        schema = writer.register_schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data\n")
        channel = writer.register_channel(topic="/chatter", message_encoding="cdr", schema_id=schema)
        for i, text in enumerate(("hello", "world")):
            writer.add_message(channel_id=channel, log_time=i * 10**9, publish_time=i * 10**9, sequence=i,
                               data=serialize_message(String(data=text)))
        writer.finish()


def test_replay_republishes_the_bag(south_harbour_run):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry

    from ship_gnc_bringup.harness import Graph

    expected = len(truth_series(south_harbour_run / "bag"))
    with Graph() as graph:
        received = graph.probe.record("/ship/ground_truth", Odometry)
        # the replay starts once both topics a consumer of the run listens to have a matched
        # subscriber (replay.WAITED_TOPICS): with the ground truth alone it waited the whole
        # 30 s for a pose subscriber that never came, a fixed sleep instead of a condition
        graph.probe.record("/ship/pose", PoseStamped)
        proc = subprocess.Popen([str(SHIP_GNC), "replay", str(south_harbour_run / "bag"), "--rate", "1000",
                                 "--wait-for-subscribers", "30"], env=graph.env, stdout=subprocess.PIPE, text=True)
        graph.wait_until(lambda: proc.poll() is not None, 120.0, "the replay to finish")
        out = proc.stdout.read()
        graph.wait_until(lambda: len(received.messages) >= expected, 20.0, "every replayed ground-truth message")
    assert proc.returncode == 0 and "replayed" in out
    stamps = [m.header.stamp.sec for m in received.messages]
    assert stamps == sorted(stamps)  # in the original order


def test_replay_returns_only_once_a_subscriber_that_fell_behind_has_every_message(tmp_path, monkeypatch):
    """The replay's publishers go only after every subscriber acknowledged every message: a
    subscriber that does not spin during the whole replay (its process held up by load) still
    finds all of them once it does (a reliable message is re-sent only by a live publisher)."""
    import threading

    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from ship_gnc_bag.bag_format import BagWriter, QosProfile
    from ship_gnc_bag.replay import replay
    from ship_gnc_bringup.harness import DomainLease, Probe

    bag = BagWriter(tmp_path / "bag")
    for topic in ("/ship/ground_truth", "/ship/pose"):
        bag.add_topic(topic, "nav_msgs/msg/Odometry", [QosProfile()])
    for k in range(300):
        msg = Odometry()
        msg.header.stamp.sec = k
        for topic in ("/ship/ground_truth", "/ship/pose"):
            bag.write(topic, serialize_message(msg), k * 10**9)
    bag.close()
    lease = DomainLease()
    probe = None
    try:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(lease.domain_id))
        probe = Probe(lease.domain_id, name="behind")
        truth, pose = probe.record("/ship/ground_truth", Odometry), probe.record("/ship/pose", Odometry)
        sent: list[int] = []
        worker = threading.Thread(target=lambda: sent.append(replay(tmp_path / "bag", 1000.0, 30.0)))
        worker.start()
        worker.join(120.0)  # the probe does not spin meanwhile
        assert sent == [600]
        for _ in range(2000):
            before = len(truth.messages) + len(pose.messages)
            probe.spin_once(0.0)
            if len(truth.messages) + len(pose.messages) == before == 600:
                break
        assert [m.header.stamp.sec for m in truth.messages] == list(range(300)) == \
            [m.header.stamp.sec for m in pose.messages]
    finally:
        if probe is not None:
            probe.shutdown()
        lease.release()


DOCKING_STUDY = Path(sys.prefix) / "lib" / "ship_gnc_sim" / "docking_study"


def test_docking_study_runs_every_case_and_tabulates_it(tmp_path):
    study = tmp_path / "small.yaml"
    study.write_text("study:\n  name: small\n  scenario: open_water_step\n  cases:\n"
                     "    - {name: calm, disturbances: {}}\n"
                     "    - name: noise with the estimator\n"
                     "      disturbances: {noise: {enabled: true}}\n"
                     "      navigation: {estimator.enabled: true}\n")
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    done = subprocess.run([str(DOCKING_STUDY), str(study), "--out", str(tmp_path / "out"),
                           "--json", str(tmp_path / "rows.json")], capture_output=True, text=True, env=env,
                          timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    rows = json.loads((tmp_path / "rows.json").read_text())
    assert [r["case"] for r in rows] == ["calm", "noise with the estimator"]
    assert all(r["outcome"] == "docked" and r["final_position_error_m"] < 5.0 for r in rows)
    # the cases really differ: the noisy one ran with the estimator on its own scenario file
    scenario = (tmp_path / "out" / "noise_with_the_estimator" / "scenario.yaml").read_text()
    assert "estimator.enabled: true" in scenario and rows[0]["energy_j"] != rows[1]["energy_j"]
    print("\n" + done.stdout.split("\n", 2)[-1])


def test_docking_study_refuses_a_bad_case_before_anything_runs(tmp_path):
    study = tmp_path / "bad.yaml"
    study.write_text("study:\n  scenario: dogleg_channel\n  cases:\n    - {name: calm, disturbances: {}}\n"
                     "    - {name: gale, disturbances: {wind: {speed_knots: 40.0}}}\n")
    done = subprocess.run([str(DOCKING_STUDY), str(study), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "study.cases[1] ('gale')" in done.stderr and "speed_knots" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "out" / "calm" / "run").exists()
