"""The plant node as a real process (own ROS_DOMAIN_ID, localhost-only), via the harness."""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from gnc_testkit import CONFIG
from ship_gnc_bringup.harness import Graph, NodeSpec
from ship_gnc_common import ros_conversions as conv
from ship_gnc_model.dynamics import ShipModel
from ship_gnc_model.vessel import load_vessel
from ship_plant.simulator import PlantSimulator

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

NS = conv.NS_PER_S
# The commander answers each step within milliseconds; the wait window only has to be far
# longer than a loaded CI machine can delay that answer (a late answer would be a missed step
# and change the trajectory), never short enough to be a deadline a test depends on.
FAST = {"lockstep_wait_timeout_s": 10.0, "lockstep_republish_period_s": 0.1, "diagnostics_period_s": 0.2}


class Commander:
    """Answers each new measurement stamp with ``policy(step_index, stamp_ns)`` messages.

    A step is answered only once the command publisher has matched the plant's subscription:
    the plant starts stepping as soon as it has discovered this publisher, and a command
    published before the publisher's own side matched is lost (volatile), while each step is
    answered once, so a lost first command left the lockstep plant waiting for ever.  The
    plant re-publishes an unanswered measurement, which is answered once the match is there.
    Keep-all subscriptions: a test process held up by load loses no measurement (a keep-last
    queue of 10 dropped real-time steps behind a half-second stall).
    """

    def __init__(self, graph: Graph, policy) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        node = graph.probe.node
        self.pub = node.create_publisher(WrenchStamped, "/ship/thrust_cmd", 10)
        self.policy = policy
        self.stamps: list[int] = []
        self.truth: list[Odometry] = []
        keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(PoseStamped, "/ship/pose", self._on_pose, keep_all)
        node.create_subscription(Odometry, "/ship/ground_truth", self.truth.append, keep_all)

    def _on_pose(self, msg: PoseStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        if self.stamps and stamp == self.stamps[-1]:
            return  # a re-publication of the step already answered
        if self.pub.get_subscription_count() == 0:
            return  # the answer would be lost: answer the plant's re-publication instead
        self.stamps.append(stamp)
        for command in self.policy(len(self.stamps) - 1, stamp):
            self.pub.publish(command)


def command(tau_frd, stamp_ns: int, frame: str = "base_link") -> WrenchStamped:
    return conv.wrench_to_msg(np.asarray(tau_frd, dtype=float), stamp_ns, frame)


def plant(overrides: dict | None = None) -> NodeSpec:
    return NodeSpec("ship_plant", "plant_node", name="plant",
                    params_files=[CONFIG / "ship_gnc.yaml"], overrides={**FAST, **(overrides or {})})


def latest_diagnostics(graph: Graph, recorder, key: str, predicate, timeout_s: float = 60.0) -> dict:
    """The plant's latest status values once ``predicate`` holds for ``key`` (the timeout only bounds a
    run that never gets there: under load a status period can take several wall seconds)."""
    def values():
        return conv.latest_status_values(recorder.messages, "plant")
    graph.wait_until(lambda: key in values() and predicate(values()[key]), timeout_s, f"diagnostics {key}")
    return values()


def reference_trajectory(commands: list[np.ndarray], step_s: float) -> list[np.ndarray]:
    """The same run in-process: what the node must reproduce to the last bit."""
    vessel = load_vessel(CONFIG / "vessels" / "ropax_ferry.yaml")
    x0 = np.zeros(9)
    sim = PlantSimulator(ShipModel(vessel), 0.1, x0)
    out = [sim.x.copy()]
    for tau in commands:
        sim.advance(tau, step_s)
        out.append(sim.x.copy())
    return out


def test_lockstep_steps_exactly_and_matches_the_model():
    steps = 25
    taus = [np.array([4e6, 2e5 * math.sin(k / 3.0), 1e8 * math.cos(k / 5.0)]) for k in range(steps)]
    with Graph() as graph:
        # every /clock from t = 0: the plant starts once this probe's clock subscription is
        # matched (under load it was matched after the pose's, and the first clock went unseen)
        graph.start(plant({"start_pose.yaw_enu_deg": 90.0, "lockstep_wait_for_subscribers": "clock:1"}))
        cmd = Commander(graph, lambda k, stamp: [command(taus[k], stamp)] if k < steps else [])
        clock = graph.probe.record("/clock", Clock)
        # by stamp: a measurement the plant re-publishes while it waits is a second message
        graph.wait_until(lambda: any(conv.stamp_to_ns(o.header.stamp) == steps * 10 * NS for o in cmd.truth)
                         and len(cmd.stamps) > steps, 30.0, "25 lockstep steps")
        report = graph.stop()
    assert report["plant"][0] == 0, "plant must exit cleanly on SIGINT"
    assert cmd.stamps[: steps + 1] == [k * 10 * NS for k in range(steps + 1)]
    # while it waits for a step's command the plant re-sends that step's measurement and
    # /clock (a loaded machine answers later than the 0.1 s re-publish period): the same
    # time again, never an earlier one
    times = [conv.stamp_to_ns(c.clock) for c in clock.messages]
    assert times == sorted(times)
    assert list(dict.fromkeys(times))[:5] == [k * 10 * NS for k in range(5)]
    expected = reference_trajectory(taus, 10.0)
    truth_by_stamp = {conv.stamp_to_ns(o.header.stamp): o for o in cmd.truth}
    for k in (1, 10, steps):
        o = truth_by_stamp[k * 10 * NS]
        north, east = expected[k][0], expected[k][1]
        # ENU on the wire: x east, y north (and bit-identical to the in-process model)
        assert (o.pose.pose.position.x, o.pose.pose.position.y) == (east, north)


def test_bad_commands_are_rejected_counted_and_never_integrated():
    steps = 8
    good = np.array([3e6, 0.0, 0.0])

    def policy(k, stamp):
        if k >= steps:
            return []
        bad = {
            1: command([math.nan, 0.0, 0.0], stamp),
            2: command([1e6, 0.0, 0.0], stamp, frame="map"),
            3: command([1e6, 0.0, 0.0], stamp + 10 * NS),  # stamped for the next step
            4: command([1e6, 0.0, 0.0], stamp - 10 * NS),  # stamped for the previous step
        }
        wrench = command([math.inf, 0.0, 0.0], stamp)
        wrench.wrench.torque.x = math.nan
        bad[5] = wrench
        return ([bad[k]] if k in bad else []) + [command(good, stamp)]

    with Graph() as graph:
        graph.start(plant())
        diagnostics = graph.probe.record("/diagnostics", DiagnosticArray)
        cmd = Commander(graph, policy)
        graph.wait_until(lambda: len(cmd.truth) > steps, 30.0, "8 steps")
        values = latest_diagnostics(graph, diagnostics, "commands_rejected", lambda v: int(v) >= 5)
    assert values["rejected_non_finite"] == "2"
    assert values["rejected_wrong_frame"] == "1"
    assert values["rejected_wrong_step"] == "2"
    assert values["missed_steps"] == "0"
    expected = reference_trajectory([good] * steps, 10.0)
    o = {conv.stamp_to_ns(m.header.stamp): m for m in cmd.truth}[steps * 10 * NS]
    assert o.pose.pose.position.y == expected[steps][0]  # only the good commands moved the ship


def test_command_timeout_drops_thrust_to_zero():
    """The last valid command is held for command_timeout_s (30 s), then the thrust is zero.
    Each unanswered step costs one wait window (1 s of wall time); an answer that a loaded
    machine delays past it is a missed step too (it held the last command, as designed), so
    the hold is judged from the last command the plant accepted, as it reports it, not from
    the step this test meant to answer last (a 1.5 s stall of the test process at step 2 made
    that wrong)."""
    with Graph() as graph:
        graph.start(plant({"command_timeout_s": 30.0, "lockstep_wait_timeout_s": 1.0}))
        diagnostics = graph.probe.record("/diagnostics", DiagnosticArray)
        thrust = graph.probe.record("/ship/thrust", WrenchStamped)
        Commander(graph, lambda k, stamp: [command([4e6, 0.0, 0.0], stamp)] if k < 3 else [])
        values = latest_diagnostics(graph, diagnostics, "command_timed_out", lambda v: v == "true")
        last = round(float(values["last_command_s"]))  # step 0 at least: the first command is waited for
        zero_from = last + 30
        # unanswered steps are re-published (same stamp) while the plant waits: wait on the stamp
        graph.wait_until(lambda: any(conv.stamp_to_ns(m.header.stamp) >= (zero_from + 60) * NS
                                     for m in thrust.messages), 60.0, f"the step at t = {zero_from + 60} s")
    assert last in (0, 10, 20) and int(values["missed_steps"]) >= 2  # 2 steps at least went unanswered, held
    by_stamp = {conv.stamp_to_ns(m.header.stamp): m.wrench.force.x for m in thrust.messages}
    rising = by_stamp[(last + 10) * NS]  # after the last valid command
    # the command was held until t = last + 30 s, then zero: the thruster force decays
    assert by_stamp[zero_from * NS] > rising
    assert by_stamp[(zero_from + 60) * NS] < 0.01 * by_stamp[zero_from * NS]


def test_realtime_mode_accepts_fresh_commands_and_paces_the_clock():
    # command_max_age_s is sim time: 300 s at 20x is 15 s of wall time for the answer to come
    # back, far more than a loaded machine holds this test process up (30 s, 1.5 s of wall
    # time, was a deadline: a stalled Commander's fresh answers arrived stale and were counted
    # as rejected; 1 s of sim time would be a 50 ms wall deadline)
    overrides = {"clock_mode": "realtime", "real_time_factor": 20.0, "step_period_s": 1.0,
                 "integration_dt_s": 0.1, "command_max_age_s": 300.0}
    with Graph() as graph:
        graph.start(plant(overrides))
        diagnostics = graph.probe.record("/diagnostics", DiagnosticArray)
        thrust = graph.probe.record("/ship/thrust", WrenchStamped)
        cmd = Commander(graph, lambda k, stamp: [command([4e6, 0.0, 0.0], stamp)])
        graph.wait_until(lambda: len(cmd.stamps) >= 20, 30.0, "20 real-time measurements")
        values = latest_diagnostics(graph, diagnostics, "commands_accepted", lambda v: int(v) >= 10)
    assert values["commands_rejected"] == "0"
    assert np.all(np.diff(cmd.stamps) == NS)
    assert thrust.messages[-1].wrench.force.x > 1e6


def test_unknown_parameter_refuses_to_start_naming_it():
    with Graph() as graph:
        proc = graph.start(plant({"step_period": 5.0}))
        code = graph.wait_exit(proc, 20.0)
    assert code == 2
    assert "unknown parameter" in proc.output() and "'step_period'" in proc.output()


@pytest.mark.parametrize(("override", "needle"), [
    ({"clock_mode": "warp"}, "'clock_mode'"),
    ({"step_period_s": "ten"}, "'step_period_s'"),
    ({"vessel": "no_such_vessel"}, "no_such_vessel.yaml"),
])
def test_bad_parameter_values_refuse_to_start(override, needle):
    with Graph() as graph:
        proc = graph.start(plant(override))
        code = graph.wait_exit(proc, 20.0)
    assert code == 2 and needle in proc.output() and "Traceback" not in proc.output()


def test_bad_vessel_file_refuses_to_start_naming_file_and_key(tmp_path):
    text = (CONFIG / "vessels" / "ropax_ferry.yaml").read_text()
    bad = tmp_path / "heavy_ferry.yaml"
    bad.write_text(text.replace("mass: {value: 25000, unit: t}", "mass: {value: 25000, unit: m}"))
    with Graph() as graph:
        proc = graph.start(plant({"vessel": str(bad)}))
        code = graph.wait_exit(proc, 20.0)
    out = proc.output()
    assert code == 2 and str(bad) in out and "vessel.mass" in out and "mass unit" in out
