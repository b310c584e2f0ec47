"""The run monitor's decisions on plain data: heartbeat ages, process states, recorder
statuses, foreign publishers (no ROS; the graph is a stand-in with an injected clock)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from gnc_testkit import wait_until_matched
from ship_gnc_bringup.run_monitor import (
    Endpoint,
    InterferenceWatch,
    RunMonitor,
    RunStopped,
    freeze_limit_s,
    is_stopped,
    process_state,
    recorder_problem,
    safe_write_text,
    stale_nodes,
    suspicious_publishers,
)
from ship_gnc_run.outcome import EXIT_CODES, INTERFERENCE, NODE_FAILED, RECORDER_FAILED


def gid(pid: int, entity: int = 1) -> tuple[int, ...]:
    """A Fast DDS endpoint GID of process ``pid`` (vendor 01.0f, host 78.fd, pid LE, ...)."""
    return (0x01, 0x0F, 0x78, 0xFD, pid & 0xFF, (pid >> 8) & 0xFF, 0x12, 0x34, 0, 0, 0, 0, 0, 0, 0x13, entity)


def test_freeze_limit_is_the_deadline_less_the_margin():
    assert freeze_limit_s(0.0) == 2.5  # lockstep: the 3 s floor
    assert freeze_limit_s(1.0) == 2.5
    assert freeze_limit_s(10.0) == 19.5  # real time, 10 s steps: 2 steps


def test_a_node_with_its_own_limit_is_stale_only_past_it():
    """The recorder (disk writes, topic discovery on its one thread) has a longer limit than
    the control nodes; a control node past the common limit is still named."""
    beats = {"plant": 9.9, "recorder": 7.0, "mpc": 7.0}
    own = {"recorder": 10.0}
    assert stale_nodes(beats, now_s=10.0, limit_s=2.5, own_limits=own) == [("mpc", pytest.approx(3.0))]
    beats = {"plant": 17.9, "recorder": 7.0, "mpc": 17.9}
    assert stale_nodes(beats, now_s=18.0, limit_s=2.5, own_limits=own) == [("recorder", pytest.approx(11.0))]


def test_stale_nodes_only_while_someone_else_still_beats():
    beats = {"plant": 10.0, "mpc": 7.5, "guidance": 9.9}
    assert stale_nodes(beats, now_s=10.1, limit_s=2.0) == [("mpc", pytest.approx(2.6))]
    assert stale_nodes(beats, now_s=9.0, limit_s=2.0) == []
    # every heartbeat old at once: the watcher fell behind, nobody is named
    assert stale_nodes({"plant": 1.0, "mpc": 1.0}, now_s=10.0, limit_s=2.0) == []


@pytest.mark.graph
def test_process_state_sees_a_stopped_process():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        assert not is_stopped(process_state(child.pid))
        os.kill(child.pid, signal.SIGSTOP)
        # the kernel marks it stopped once the signal is delivered (milliseconds)
        deadline = time.monotonic() + 10.0
        while not is_stopped(process_state(child.pid)) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert is_stopped(process_state(child.pid))
    finally:
        child.kill()
        child.wait()
    assert process_state(child.pid) is None  # reaped: gone from /proc


def test_recorder_problem_reads_error_statuses_of_the_recorder_only():
    ok = ("recorder: bag", 0, "runs/x/bag")
    other = ("mpc: control", 2, "solver failed")
    bad = ("recorder: bag", 2, "recorder failed: disk full (ENOSPC) writing runs/x/bag after 10 messages")
    assert recorder_problem([ok, other]) is None
    assert recorder_problem([ok, bad]) == "disk full (ENOSPC) writing runs/x/bag after 10 messages"


def test_a_publisher_from_another_process_is_foreign_at_once():
    own = {"/plant", "/mpc"}
    pubs = {"/ship/pose": [Endpoint("/plant", gid(100))],
            "/clock": [Endpoint("/plant", gid(100)), Endpoint("/plant", gid(4242))]}
    found = suspicious_publishers(pubs, own, own_pids=[100, 200])
    assert list(found) == [("/clock", gid(4242))]
    assert found[("/clock", gid(4242))].certain and "second clock" in found[("/clock", gid(4242))].reason
    # infrastructure topics never count (every ros2cli process publishes there)
    assert not suspicious_publishers({"/rosout": [Endpoint("/x", gid(9))]}, own, [100])


def test_without_pids_in_the_gid_names_decide_and_need_confirmation():
    own = {"/plant", "/mpc"}
    opaque = (7,) * 16  # another middleware's GID layout
    pubs = {"/ship/thrust_cmd": [Endpoint("/mpc", opaque), Endpoint("/mpc", (8,) * 16)],
            "/ship/pose": [Endpoint("/plant", (9,) * 16), Endpoint("/intruder", (10,) * 16)]}
    found = suspicious_publishers(pubs, own, own_pids=[100])
    assert set(found) == {("/ship/thrust_cmd", (7,) * 16), ("/ship/thrust_cmd", (8,) * 16),
                          ("/ship/pose", (10,) * 16)}
    assert not any(s.certain for s in found.values())
    watch = InterferenceWatch(confirm_s=1.0)
    assert watch.update(found, 0.0) is None
    assert watch.update(found, 0.5) is None
    assert watch.update(found, 1.0) in {s.reason for s in found.values()}
    assert "2 publishers from node '/mpc'" in found[("/ship/thrust_cmd", (7,) * 16)].reason
    # a transient (gone at the next scan) is forgotten
    watch = InterferenceWatch(confirm_s=1.0)
    watch.update(found, 0.0)
    assert watch.update({}, 0.6) is None and watch.update(found, 1.2) is None


def test_safe_write_text_reports_a_refused_write_in_one_line(tmp_path, capsys):
    target = tmp_path / "not_a_dir" / "report.json"
    (tmp_path / "not_a_dir").write_text("a file where a directory should be")
    assert safe_write_text(target, "{}", "the report") is False
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "could not write the report" in err


# --- RunMonitor on a stand-in graph ----------------------------------------------------------
@dataclass
class FakeProc:
    label: str
    pid: int
    code: int | None = None
    log: str = ""

    def __post_init__(self) -> None:
        self.spec = SimpleNamespace(label=self.label)
        self.popen = SimpleNamespace(pid=self.pid, poll=lambda: self.code)

    def output(self) -> str:
        return self.log


@dataclass
class FakeNode:
    publishers: dict = field(default_factory=dict)
    callbacks: list = field(default_factory=list)

    def create_subscription(self, _type, _topic, callback, _qos):
        self.callbacks.append(callback)

    def get_name(self):
        return "harness_probe_1"

    def get_topic_names_and_types(self):
        return [(t, ["x/msg/Y"]) for t in self.publishers]

    def get_publishers_info_by_topic(self, topic):
        return self.publishers[topic]

    def get_subscriptions_info_by_topic(self, topic):
        return []


def info(node: str, pid: int):
    return SimpleNamespace(node_name=node, node_namespace="/", endpoint_gid=list(gid(pid)))


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def monitor_on(procs, publishers=None):
    node = FakeNode(publishers or {})
    graph = SimpleNamespace(processes=procs, probe=SimpleNamespace(node=node), domain_id=150, watch=None)
    clock = Clock()
    heartbeats = SimpleNamespace(node=node, spin_once=lambda timeout_s: None, shutdown=lambda: None)
    monitor = RunMonitor(graph, step_wall_s=0.0, clock=clock, heartbeat_probe=heartbeats)
    return monitor, graph, node, clock


def beat(node: FakeNode, name: str, level: int = 0, message: str = "ok") -> None:
    msg = DiagnosticArray(status=[DiagnosticStatus(name=f"{name}: status", level=bytes([level]), message=message)])
    for callback in node.callbacks:
        callback(msg)


def test_monitor_names_the_node_whose_heartbeat_stopped():
    procs = [FakeProc("plant", os.getpid()), FakeProc("mpc", os.getpid())]  # live pids, never stopped
    monitor, graph, node, clock = monitor_on(procs)
    assert graph.watch == monitor.check
    monitor.arm()
    for _ in range(10):  # both beat every 0.5 s for 5 s
        clock.t += 0.5
        beat(node, "plant")
        beat(node, "mpc")
        monitor.check()
    for _ in range(5):  # then only the plant: the mpc is 2.5 s old, not yet over the limit
        clock.t += 0.5
        beat(node, "plant")
        monitor.check()
    clock.t += 0.5
    beat(node, "plant")
    monitor.check()  # 3.0 s: over the limit, but named only if it still holds a moment later
    clock.t += 0.1
    beat(node, "mpc")  # a heartbeat that was queued: the mpc answers after all
    monitor.check()
    for _ in range(6):
        clock.t += 0.5
        beat(node, "plant")
        monitor.check()
    clock.t += 0.5
    beat(node, "plant")
    with pytest.raises(RunStopped) as stopped:
        monitor.check()
    assert stopped.value.outcome.startswith(f"{NODE_FAILED}: 'mpc' stopped answering (no heartbeat for 3.5 s")
    assert stopped.value.exit_code == EXIT_CODES[NODE_FAILED] and stopped.value.node == "mpc"


def test_a_stopped_node_whose_heartbeat_age_is_confirmed_first_is_still_named_frozen(monkeypatch):
    """Two ways to see one SIGSTOP: the kernel's stopped state (named after 0.5 s of it) and the
    heartbeat's age (named 0.25 s after it passed the limit).  A monitor that ran late (a
    loaded machine held this process for seconds after the stop) looks at the state for the
    first time when the age is already past the limit; it still names the freeze as one."""
    from ship_gnc_bringup import run_monitor

    mpc_pid = os.getpid() + 1
    monkeypatch.setattr(run_monitor, "process_state", lambda pid: "T" if pid == mpc_pid else "S")
    procs = [FakeProc("plant", os.getpid()), FakeProc("mpc", mpc_pid)]
    monitor, _, node, clock = monitor_on(procs)
    monitor.arm()
    clock.t += 3.0  # the mpc was stopped right after arming; this process ran again 3 s later
    beat(node, "plant")  # the plant's heartbeats queued meanwhile
    monitor.check()  # stale, and stopped, both seen for the first time
    clock.t += 0.3
    beat(node, "plant")
    with pytest.raises(RunStopped) as stopped:
        monitor.check()  # the age is confirmed (0.25 s) before the stopped state (0.5 s)
    assert stopped.value.outcome.startswith(f"{NODE_FAILED}: 'mpc' froze (its process is stopped")
    assert stopped.value.node == "mpc" and stopped.value.exit_code == EXIT_CODES[NODE_FAILED]


def test_monitor_ignores_heartbeats_until_armed_and_names_exits():
    procs = [FakeProc("plant", os.getpid()), FakeProc("recorder", os.getpid())]
    monitor, _, node, clock = monitor_on(procs)
    clock.t += 60.0  # start-up: no heartbeat for a minute is not a freeze
    monitor.check()
    procs[0].code = -9
    with pytest.raises(RunStopped, match=r"node failed: 'plant' exited early with code -9 \(SIGKILL\)"):
        monitor.check()


def test_monitor_turns_a_recorder_error_or_exit_6_into_recorder_failed():
    procs = [FakeProc("plant", os.getpid()), FakeProc("recorder", os.getpid())]
    monitor, _, node, _ = monitor_on(procs)
    beat(node, "recorder", level=2, message="recorder failed: disk full (ENOSPC) writing b after 3 messages")
    with pytest.raises(RunStopped) as stopped:
        monitor.check()
    assert stopped.value.outcome == f"{RECORDER_FAILED}: disk full (ENOSPC) writing b after 3 messages"
    assert stopped.value.exit_code == 6
    procs = [FakeProc("recorder", os.getpid(), code=6,
                      log="recorder: recorder failed: cannot create the bag in b: read-only file system (EROFS)\n")]
    monitor, *_ = monitor_on(procs)
    with pytest.raises(RunStopped) as stopped:
        monitor.check()
    assert stopped.value.outcome == f"{RECORDER_FAILED}: cannot create the bag in b: read-only file system (EROFS)"


def test_a_node_that_said_why_it_stopped_is_named_in_the_direct_runs_words():
    """The plant ends itself when its state diverges, saying why: the graph's outcome is then
    the direct simulator's ('node failed: plant: <why>'), not only an exit code."""
    why = "the plant's state is not finite at t = 120.0 s (step 12)"
    procs = [FakeProc("plant", os.getpid(), code=4, log=f"[INFO] starting\nplant: stopping: {why}\n")]
    monitor, *_ = monitor_on(procs)
    with pytest.raises(RunStopped) as stopped:
        monitor.check()
    assert stopped.value.outcome == f"{NODE_FAILED}: plant: {why}" and stopped.value.exit_code == 3
    procs = [FakeProc("mpc", os.getpid(), code=-9, log="mpc: stopping: not this one (killed, not ended)\n")]
    monitor, *_ = monitor_on(procs)
    with pytest.raises(RunStopped, match=r"'mpc' exited early with code -9 \(SIGKILL\)"):
        monitor.check()


def test_monitor_stops_on_a_publisher_from_another_process():
    me = os.getpid()
    procs = [FakeProc("plant", me)]
    publishers = {"/ship/pose": [info("plant", me)], "/clock": [info("plant", me)]}
    monitor, _, node, clock = monitor_on(procs, publishers)
    monitor.check()
    publishers["/clock"].append(info("plant", me + 1))  # a second graph's plant
    clock.t += 1.0
    with pytest.raises(RunStopped) as stopped:
        monitor.check()
    assert stopped.value.outcome.startswith(f"{INTERFERENCE}: /clock has a publisher in another process")
    assert "ROS_DOMAIN_ID 150" in stopped.value.outcome and stopped.value.exit_code == 7


def test_a_recorder_dying_at_start_up_names_the_reason_it_printed(tmp_path):
    """Under load the start-up wait can see the recorder's exit before the run's monitor does
    (found as a flake of test_runtime_faults): the outcome then carries the recorder's own
    reason too, not the harness's description of an exit."""
    from ship_gnc_bringup.cli import _died_outcome

    log = tmp_path / "recorder.log"
    log.write_text("recorder: recorder failed: cannot create the bag in /x/bag: read-only file system\n")
    recorder = SimpleNamespace(spec=SimpleNamespace(label="recorder"), popen=SimpleNamespace(poll=lambda: 6),
                               output=log.read_text)
    graph = SimpleNamespace(processes=[recorder])
    outcome, code = _died_outcome(graph, f"{NODE_FAILED}: 'recorder' exited with code 6 during start-up")
    assert (outcome, code) == ("recorder failed: cannot create the bag in /x/bag: read-only file system",
                               EXIT_CODES[RECORDER_FAILED])
    plant = SimpleNamespace(spec=SimpleNamespace(label="plant"), popen=SimpleNamespace(poll=lambda: 1),
                            output=lambda: "")
    assert _died_outcome(SimpleNamespace(processes=[plant]), f"{NODE_FAILED}: plant") == \
        (f"{NODE_FAILED}: plant", EXIT_CODES[NODE_FAILED])


@pytest.mark.graph
def test_the_monitor_takes_every_queued_heartbeat_before_it_judges_ages():
    """After a stall the heartbeats queued in the middleware are all taken in one check (it
    took one per check: a node whose fresh heartbeat sat behind 49 others looked stale)."""
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ship_gnc_bringup.harness import DomainLease, Probe

    lease = DomainLease()
    sender = heartbeats = None
    try:
        sender, heartbeats = Probe(lease.domain_id, name="nodes"), Probe(lease.domain_id, name="run_monitor")
        graph = SimpleNamespace(processes=[], probe=SimpleNamespace(node=FakeNode()), domain_id=lease.domain_id,
                                watch=None)
        monitor = RunMonitor(graph, clock=Clock(), heartbeat_probe=heartbeats)
        publisher = sender.node.create_publisher(DiagnosticArray, "/diagnostics",
                                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        subscription = list(heartbeats.node.subscriptions)[-1]
        wait_until_matched(publisher, subscription, (sender,))
        for k in range(50):
            name = "mpc" if k == 49 else "plant"
            publisher.publish(DiagnosticArray(status=[DiagnosticStatus(name=f"{name}: status", message="ok")]))
        assert publisher.wait_for_all_acked(Duration(seconds=30.0))
        monitor.drain()
        assert monitor.received == 50 and set(monitor.last_beat) == {"plant", "mpc"}
    finally:
        for probe in (sender, heartbeats):
            if probe is not None:
                probe.shutdown()
        lease.release()


def test_the_start_up_wait_counts_a_topic_whose_publisher_is_not_seen_yet_as_not_recorded():
    """ship-gnc run starts the plant only when the recorder takes every per-step topic: a
    topic whose publisher this probe has not discovered yet is not taken (its first volatile
    message would be lost: a loaded CI run's bag lacked step 0's thrust command, published by
    the MPC, the slowest node to start), nor one the recorder has matched with fewer
    publishers than the graph shows; with every publisher seen and matched nothing is missing."""
    from diagnostic_msgs.msg import KeyValue

    from ship_gnc_bringup.cli import RECORDED_BEFORE_START, _recorder_missing

    publishers = {topic: 1 for topic in RECORDED_BEFORE_START}

    class FakeNode:
        def get_subscriptions_info_by_topic(self, topic):
            return [SimpleNamespace(node_name="recorder")]

        def get_publishers_info_by_topic(self, topic):
            return [SimpleNamespace(node_name="x")] * publishers[topic]

    def status(matched: dict[str, int]) -> SimpleNamespace:
        array = DiagnosticArray()
        array.status = [DiagnosticStatus(name="recorder: bag", values=[
            KeyValue(key=f"matched {t}", value=str(n)) for t, n in matched.items()])]
        return SimpleNamespace(messages=[array])

    every = status({topic: 1 for topic in RECORDED_BEFORE_START})
    assert _recorder_missing(FakeNode(), every) == []
    publishers["/ship/thrust_cmd"] = 0  # the MPC's publisher not discovered yet
    assert _recorder_missing(FakeNode(), every) == ["/ship/thrust_cmd"]
    publishers["/ship/thrust_cmd"] = 2  # two publishers seen, one matched
    assert _recorder_missing(FakeNode(), every) == ["/ship/thrust_cmd"]


def test_nodes_start_only_once_the_runs_two_probes_have_discovered_each_other():
    """ship-gnc run starts no node before its probe and its monitor's probe list each other's
    /diagnostics subscription by node name (one completed discovery round on the domain, then
    an interference scan): a node started earlier could join a graph already there before
    the monitor had found it, and that graph then stopped as well."""
    from ship_gnc_bringup.cli import _probes_discovered

    class Node:
        def __init__(self, name: str) -> None:
            self.name, self.sees = name, []

        def get_name(self) -> str:
            return self.name

        def get_subscriptions_info_by_topic(self, topic: str) -> list:
            assert topic == "/diagnostics"
            return [SimpleNamespace(node_name=n) for n in (self.name, *self.sees)]

    probe, heartbeat = Node("harness_probe_1"), Node("run_monitor_1")
    assert not _probes_discovered(probe, heartbeat)  # each lists only its own subscription
    probe.sees = ["run_monitor_1"]
    assert not _probes_discovered(probe, heartbeat)  # one way round is not the round
    heartbeat.sees = ["_NODE_NAME_UNKNOWN_"]
    assert not _probes_discovered(probe, heartbeat)  # the endpoint, not yet its node's name
    heartbeat.sees = ["harness_probe_1"]
    assert _probes_discovered(probe, heartbeat)


def test_unseen_publishers_count_matches_beyond_every_publisher_a_scan_listed():
    from ship_gnc_bringup.run_monitor import unseen_publishers

    seen = {"/guidance/mission_state": {(1,), (2,)}, "/diagnostics": {(3,)}}
    assert unseen_publishers({"/guidance/mission_state": 2, "/diagnostics": 1}, seen) == {}
    assert unseen_publishers({"/guidance/mission_state": 3, "/ship/ground_truth": 1}, seen) == \
        {"/guidance/mission_state": 1, "/ship/ground_truth": 1}


def test_a_publisher_matched_and_gone_between_scans_is_interference_once_confirmed():
    """The attack the periodic scan missed: a foreign latched "docked" delivered, its publisher
    gone before any scan listed it.  The run's subscription matched it: one publisher more than
    every scan saw is interference after the confirmation time, and settle() waits for it."""
    me = os.getpid()
    publishers = {"/guidance/mission_state": [info("guidance", me)]}
    monitor, graph, _, clock = monitor_on([FakeProc("guidance", me)], publishers)
    note = monitor.matched("/guidance/mission_state")
    note(1)  # guidance's own publisher
    monitor.check()  # listed by the scan: nothing unseen
    note(2)  # the foreign one: matched, delivered, gone (never listed)
    clock.t += 0.3
    monitor.scan_now()
    monitor.check()  # pending: the graph's own publisher may be listed a moment after its match

    def spin(_timeout_s: float) -> None:
        clock.t += 0.3

    with pytest.raises(RunStopped) as stopped:
        monitor.settle(spin)
    assert stopped.value.outcome.startswith(f"{INTERFERENCE}: /guidance/mission_state had 1 publisher(s)")
    assert stopped.value.exit_code == 7


def test_settle_returns_at_once_when_nothing_is_pending():
    me = os.getpid()
    publishers = {"/guidance/mission_state": [info("guidance", me)]}
    monitor, _, _, clock = monitor_on([FakeProc("guidance", me)], publishers)
    monitor.matched("/guidance/mission_state")(1)
    spins = []
    monitor.settle(lambda t: spins.append(t))
    assert spins == []
