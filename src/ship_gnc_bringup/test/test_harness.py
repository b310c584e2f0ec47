"""The harness itself: domain leases, argument building, early death and stop escalation."""

from __future__ import annotations

import os
import signal
import sys
from types import SimpleNamespace

import pytest

from gnc_testkit import CONFIG, wait_until_matched
from ship_gnc_bringup.harness import DomainLease, Graph, HarnessError, NodeDied, NodeSpec, StopTimeouts, ros_args

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

def test_domain_leases_are_exclusive():
    first = DomainLease()
    try:
        with pytest.raises(HarnessError):
            DomainLease(first.domain_id)
        second = DomainLease()
        assert second.domain_id != first.domain_id
        second.release()
    finally:
        first.release()


def test_ros_args_match_ros2_run_syntax():
    spec = NodeSpec("ship_plant", "plant_node", name="plant", params_files=["a.yaml"],
                    overrides={"noise.enabled": True, "x": [1.0, 2.0], "mode": "realtime"})
    assert ros_args(spec) == ["--ros-args", "-r", "__node:=plant", "--params-file", "a.yaml",
                              "-p", "noise.enabled:=true", "-p", "x:=[1.0, 2.0]", "-p", "mode:=realtime"]


def test_missing_executable_is_named():
    with Graph() as graph, pytest.raises(HarnessError, match="no executable .*no_such_node"):
        graph.start(NodeSpec("ship_plant", "no_such_node"))


def test_a_node_that_dies_is_reported_with_its_output():
    with Graph() as graph:
        graph.start(NodeSpec("ship_plant", "plant_node", name="plant", overrides={"clock_mode": "warp"}))
        with pytest.raises(NodeDied, match="'plant' exited early with code 2(.|\n)*clock_mode") as died:
            graph.wait_for_publishers("/ship/pose", 1, 20.0)
    assert died.value.description == "'plant' exited early with code 2" and "clock_mode" in died.value.tail


def test_the_harness_and_the_run_monitor_name_a_death_in_the_same_words():
    """Whichever of the two polls sees a killed node first, the outcome line reads the same
    (a CI run once had the harness's wait win the race and print other words)."""
    from ship_gnc_bringup.run_monitor import describe_exit as monitor_words

    died = NodeDied("mpc", -9, "last line")
    assert died.description == monitor_words("mpc", -9) == "'mpc' exited early with code -9 (SIGKILL)"
    assert "\n" not in died.description and str(died).endswith(":\nlast line")
    assert NodeDied("plant", -200).description == "'plant' exited early with code -200"  # no such signal


class DiesBetweenPolls:
    """A process handle that runs at its first poll and has been SIGKILLed at every later one:
    the death falls between the run monitor's poll and the harness's liveness check."""

    def __init__(self) -> None:
        self.pid, self.polls = os.getpid(), 0  # a live pid that is never stopped (process state)

    def poll(self) -> int | None:
        self.polls += 1
        return None if self.polls == 1 else -signal.SIGKILL


def test_a_death_between_the_monitors_poll_and_the_liveness_check_is_the_monitors_outcome():
    """The CI race of test_runtime_faults, made deterministic: the monitor (graph.watch) polls
    first and sees the node alive, the harness's own check then sees it dead.  The wait still
    ends with the monitor's RunStopped (ship-gnc run stops at once, the same outcome line and
    exit code), not with the harness's NodeDied."""
    from ship_gnc_bringup.run_monitor import RunMonitor, RunStopped

    with Graph() as graph:
        popen = DiesBetweenPolls()
        graph.processes.append(SimpleNamespace(spec=NodeSpec("ship_mpc", "mpc_node", name="mpc"), popen=popen,
                                               output=lambda: "last words"))
        RunMonitor(graph)
        with pytest.raises(RunStopped) as stopped:
            graph.wait_until(lambda: False, 30.0, "nothing")
    assert popen.polls >= 3  # the monitor was asked again after the harness saw the death
    assert stopped.value.outcome == "node failed: 'mpc' exited early with code -9 (SIGKILL)"
    assert stopped.value.exit_code == 3 and stopped.value.details == "last words"


def test_without_a_watch_a_death_is_the_harness_s_node_died():
    with Graph() as graph:
        graph.processes.append(SimpleNamespace(spec=NodeSpec("ship_mpc", "mpc_node", name="mpc"),
                                               popen=DiesBetweenPolls(), output=lambda: ""))
        graph.processes[0].popen.poll()  # past its first poll: dead from now on
        with pytest.raises(NodeDied, match=r"'mpc' exited early with code -9 \(SIGKILL\)"):
            graph.wait_until(lambda: False, 30.0, "nothing")


def test_children_get_the_private_domain_and_localhost_discovery():
    with Graph() as graph:
        assert graph.env["ROS_DOMAIN_ID"] == str(graph.domain_id)
        assert graph.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_sigint_stops_a_node_cleanly():
    with Graph() as graph:
        graph.start(NodeSpec("ship_plant", "plant_node", name="plant", params_files=[CONFIG / "ship_gnc.yaml"]))
        graph.wait_for_publishers("/ship/pose", 1, 20.0)
        report = graph.stop(StopTimeouts(sigint_s=10.0))
    assert report["plant"] == (0, "SIGINT"), graph.processes[0].output()[-2000:]


STUBBORN = """
import signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)
if sys.argv[1] == 'term':
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
print('ready', flush=True)
while True:
    signal.pause()
"""


@pytest.mark.parametrize(("mode", "final_signal"), [("int", "SIGTERM"), ("term", "SIGKILL")])
def test_stop_escalates_to_sigterm_then_sigkill(mode, final_signal):
    with Graph() as graph:
        proc = graph.start_command("stubborn", [sys.executable, "-c", STUBBORN, mode])
        graph.wait_until(lambda: "ready" in proc.output(), 30.0, "the stubborn process")
        report = graph.stop(StopTimeouts(sigint_s=0.5, sigterm_s=0.5, sigkill_s=5.0))
    code, signal_name = report["stubborn"]
    assert signal_name == final_signal and code is not None and code < 0


SLOW_CLEAN_STOP = """
import signal, sys, time
def stop(*_):
    time.sleep(2.5)  # a clean teardown on a loaded machine: slower than usual, well inside 5 s
    sys.exit(0)
signal.signal(signal.SIGINT, stop)
signal.signal(signal.SIGTERM, lambda *_: None)  # as ros_main: a second signal lets the stop finish
print('ready', flush=True)
while True:
    signal.pause()
"""


def test_the_failure_stop_lets_a_slow_clean_teardown_finish():
    """ship-gnc run's stop after a runtime fault sends SIGKILL only after the nodes' own
    teardown watchdog; a node that takes 2.5 s to stop cleanly exits 0 (it was SIGKILLed
    2 s in, and the frozen-node test, which expects exit code 0, failed on a slow machine)."""
    from ship_gnc_bringup.cli import FAILURE_STOP_SIGINT_S, FAILURE_STOP_SIGTERM_S
    from ship_gnc_common.ros_main import TEARDOWN_TIMEOUT_S

    assert FAILURE_STOP_SIGINT_S + FAILURE_STOP_SIGTERM_S >= TEARDOWN_TIMEOUT_S + 1.0
    with Graph() as graph:
        proc = graph.start_command("slow", [sys.executable, "-c", SLOW_CLEAN_STOP])
        graph.wait_until(lambda: "ready" in proc.output(), 30.0, "the slow process")
        report = graph.stop(StopTimeouts(sigint_s=FAILURE_STOP_SIGINT_S, sigterm_s=FAILURE_STOP_SIGTERM_S))
    assert report["slow"] == (0, "SIGTERM"), proc.output()


def test_a_probe_recording_keeps_every_message_that_arrived_while_it_did_not_spin():
    """A recording loses nothing while its Python thread is busy (a loaded machine, a long
    monitor check): the middleware's threads receive and acknowledge a burst of 300 steps
    meanwhile, and every one is there when the probe spins again.  With a keep-last-100 queue
    only the newest 100 were (ship-gnc run's hull judge would miss the steps between).  One
    wait step then takes all of them, not one per check of its condition."""
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt32

    from ship_gnc_bringup.harness import Probe

    lease = DomainLease()
    sender = receiver = None
    try:
        sender, receiver = Probe(lease.domain_id, name="sender"), Probe(lease.domain_id, name="receiver")
        received = receiver.record("/steps", UInt32)
        publisher = sender.node.create_publisher(UInt32, "/steps",
                                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        subscription = list(receiver.node.subscriptions)[-1]
        wait_until_matched(publisher, subscription, (sender, receiver))
        for k in range(300):  # the receiver does not spin meanwhile
            publisher.publish(UInt32(data=k))
        assert publisher.wait_for_all_acked(Duration(seconds=30.0))  # all in the receiver's queue
        receiver.spin_once(0.0)
        assert len(received.messages) == 1  # spin_once takes one
        receiver.spin_pending(0.0)  # what a wait_until does between two checks: all that is queued
        assert [m.data for m in received.messages] == list(range(300))
    finally:
        for probe in (sender, receiver):
            if probe is not None:
                probe.shutdown()
        lease.release()


def test_a_second_stop_signal_with_stderr_on_a_full_disk_does_not_raise_in_the_node(monkeypatch):
    """A node's stderr is its log file, on the disk that may be full (the recorder's failure):
    the note a second stop signal writes there must not raise from the signal handler, in the
    middle of the teardown that ship-gnc run's failure stop is waiting for."""
    from ship_gnc_common import ros_main

    monkeypatch.setattr(ros_main, "STOP_SIGNALS", [])
    saved = os.dup(2)
    try:
        with open("/dev/full", "w") as full:  # every write: ENOSPC
            os.dup2(full.fileno(), 2)
            ros_main._note_signal(signal.SIGINT, None)
            ros_main._note_signal(signal.SIGTERM, None)
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    assert ros_main.STOP_SIGNALS == ["SIGINT", "SIGTERM"]


def test_the_waits_return_with_the_probes_own_endpoints_matched():
    """wait_for_subscribers / wait_for_publishers return only once the probe's own publisher
    and subscription on the topic have matched the node's endpoints, not when discovery
    merely shows them: a state published before its writer matched the node's reader is
    lost (a loaded CI run timed out waiting for a test's first command so)."""
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import Float64MultiArray

    with Graph() as graph:
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=[CONFIG / "ship_gnc.yaml"],
                             overrides={"use_sim_time": False}))
        pub = graph.probe.node.create_publisher(Float64MultiArray, "/navigation/state", 10)
        graph.probe.record("/ship/thrust_cmd", WrenchStamped)
        graph.wait_for_subscribers("/navigation/state", 1, 30.0)
        graph.wait_for_publishers("/ship/thrust_cmd", 1, 30.0)
        assert pub.get_subscription_count() >= 1
        sub = next(s for s in graph.probe.node.subscriptions if s.topic_name == "/ship/thrust_cmd")
        assert sub.get_publisher_count() >= 1


def test_publish_until_sends_again_until_answered_then_stops():
    """A request whose answer is lost (the node's writer matched the probe's reader late) is
    sent again every resend period until the answer comes, and not once more after it."""
    with Graph() as graph:
        sent: list[int] = []
        graph.publish_until(lambda: sent.append(len(sent)), lambda: len(sent) >= 3, 30.0, "the third send",
                            resend_s=0.001)
        assert sent == [0, 1, 2]
        graph.publish_until(lambda: sent.append(len(sent)), lambda: True, 30.0, "an answer already there")
        assert sent == [0, 1, 2, 3]  # the request itself always goes out once
        with pytest.raises(HarnessError, match="timed out after 0.05 s waiting for nothing"):
            graph.publish_until(lambda: sent.append(len(sent)), lambda: False, 0.05, "nothing", resend_s=0.01)
        assert len(sent) > 5  # resent while it waited
