"""Plant, navigation and MPC as three processes (thesis 4.2, 4.3, 4.5 and noise).

Each test starts the graph through the harness on its own ROS domain, runs the step to
[50 m, 50 m, 50 deg] (ENU: x = 50 m east, y = 50 m north, yaw 40 deg) in lockstep and
judges the ground truth the plant published.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray

from gnc_testkit import CONFIG
from ship_gnc_bringup.harness import Graph, NodeSpec
from ship_gnc_common import frames
from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.nav_state import NavState
from ship_gnc_sim.closed_loop import simulate, step_metrics, wire_pose
from ship_gnc_sim.experiments import STEP_REFERENCE, THESIS_FIGURES, controller_settings

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

DEG = math.pi / 180.0
NS = conv.NS_PER_S
PARAMS = [CONFIG / "ship_gnc.yaml"]
# lockstep_wait_timeout_s of the tests that compare step by step: a dead node ends the run's
# wait at once (liveness check), one stopped for good at the wait's own bound; a slow one is waited for
LIVE_GRAPH_WAIT_S = 120.0
REFERENCE = {"reference.mode": "fixed", "reference.x_east_m": 50.0, "reference.y_north_m": 50.0,
             "reference.yaw_enu_deg": 40.0}


def run_graph(duration_s: float, plant: dict | None = None, navigation: dict | None = None,
              mpc: dict | None = None,
              mpc_diagnostics: dict | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, eta NED true, commanded thrust FRD) of a lockstep run of ``duration_s``;
    ``mpc_diagnostics``, if given, receives the MPC's last diagnostics values."""
    with Graph() as graph:
        # the plant steps only once the probe subscribes its ground truth, which the probe does
        # after it has discovered the MPC's command publisher: the probe misses nothing.  It
        # waits for each step's command as long as a live graph may take (the default 2 s of
        # wall time was a deadline: an MPC held up that long by a loaded machine made the plant
        # hold the last command, and the run was no longer the single-process loop's twin)
        gate = {"lockstep_wait_for_subscribers": "ship/ground_truth", "lockstep_wait_timeout_s": LIVE_GRAPH_WAIT_S}
        graph.start(NodeSpec("ship_plant", "plant_node", name="plant", params_files=PARAMS,
                             overrides={**gate, **(plant or {})}))
        graph.start(NodeSpec("ship_navigation", "navigation_node", name="navigation", params_files=PARAMS,
                             # the single-process twin (closed_loop.simulate) runs without the estimator unless
                             # given one: so does the graph (the stack's default is on since issue 17)
                             overrides={**REFERENCE, "estimator.enabled": False, **(navigation or {})}))
        # no guidance in this graph: the first state is not held for a reference path (the twin has none)
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=PARAMS,
                             overrides={"guidance_discovery_wait_s": 0.0, **(mpc or {})}))
        commands = graph.probe.record("/ship/thrust_cmd", WrenchStamped)
        graph.wait_for_publishers("/ship/thrust_cmd", 1, 30.0)
        diags = graph.probe.record("/diagnostics", DiagnosticArray)
        truth = graph.probe.record("/ship/ground_truth", Odometry)
        end = round(duration_s * NS)
        graph.wait_until(lambda: bool(truth.messages) and conv.stamp_to_ns(truth.messages[-1].header.stamp) >= end,
                         180.0, f"{duration_s} s of simulated time")
        if mpc_diagnostics is not None:
            steps = round(duration_s / 10.0)  # Ts of the config: the MPC has answered every step by now
            graph.wait_until(lambda: int(conv.latest_status_values(diags.messages, "mpc").get("steps", 0)) >= steps,
                             30.0, "MPC diagnostics covering the run")
            mpc_diagnostics.update(conv.latest_status_values(diags.messages, "mpc"))
        report = graph.stop()
        outputs = {p.spec.label: p.output()[-2000:] for p in graph.processes}
    failed = {label: outputs[label] for label, (code, _) in report.items() if code != 0}
    assert not failed, f"{report}\n" + "\n".join(f"--- {k}:\n{v}" for k, v in failed.items())
    by_stamp = {conv.stamp_to_ns(m.header.stamp): m for m in truth.messages}
    stamps = sorted(by_stamp)
    eta = np.array([conv.pose_from_msg(_pose(by_stamp[s])) for s in stamps])
    cmd = {conv.stamp_to_ns(m.header.stamp): conv.wrench_from_msg(m) for m in commands.messages}
    tau_cmd = np.array([cmd[s] for s in stamps if s in cmd])
    return np.array(stamps) / NS, eta, tau_cmd


def _pose(odom: Odometry):
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    msg.header = odom.header
    msg.pose = odom.pose.pose
    return msg


def final_error(eta: np.ndarray) -> tuple[float, float]:
    err = eta[-1] - STEP_REFERENCE
    return math.hypot(err[0], err[1]), abs(frames.wrap_angle(err[2])) / DEG


def test_integral_action_converges_and_reproduces_the_single_process_loop(ferry):
    times, eta, _ = run_graph(2000.0)
    position, heading = final_error(eta)
    assert position < 0.5 and heading < 0.5
    metrics = [step_metrics(times, eta[:, i], 0.0, STEP_REFERENCE[i]) for i in range(3)]
    print("\nintegral action, separate processes: overshoot "
          + "/".join(f"{m.overshoot_pct:.2f}" for m in metrics) + " %, rise "
          + "/".join(f"{m.rise_time_s:.0f}" for m in metrics) + " s; thesis 4.3: "
          + THESIS_FIGURES["integral action (thesis 4.3)"])
    pure = np.array([wire_pose(e) for e in simulate(ferry, controller_settings(ferry), STEP_REFERENCE, 2000.0).eta])
    # the same blocks in the same order with the same wire conversions: the same numbers
    n = min(len(eta), len(pure))
    assert n >= 190 and np.array_equal(eta[:n], pure[:n])


def test_busy_polling_mpc_on_its_own_core_runs_the_same_loop(ferry):
    """The low-latency placement (README) changes when the MPC runs, never what it computes."""
    last_core = max(os.sched_getaffinity(0))
    diagnostics: dict = {}
    _, eta, _ = run_graph(500.0, mpc={"busy_poll_s": 0.05, "diagnostics_period_s": 0.2,
                                      "executor_cpu_core": last_core}, mpc_diagnostics=diagnostics)
    pure = np.array([wire_pose(e) for e in simulate(ferry, controller_settings(ferry), STEP_REFERENCE, 500.0).eta])
    n = min(len(eta), len(pure))
    assert n >= 50 and np.array_equal(eta[:n], pure[:n])
    assert int(diagnostics["states_busy_polled"]) > 0  # the polling path, not only the executor, ran


def test_plain_mpc_leaves_a_static_error():
    _, eta, _ = run_graph(2000.0, mpc={"formulation": "plain"})
    position, _ = final_error(eta)
    print(f"\nplain MPC (thesis 4.2), separate processes: final position error {position:.1f} m")
    assert position > 1.0


def test_thesis_upper_bias_is_rejected():
    bias = {"bias.force_north_n": 1e6, "bias.force_east_n": 1e5, "bias.moment_down_nm": 1e5}
    _, eta, _ = run_graph(3000.0, plant=bias)
    position, heading = final_error(eta)
    assert position < 0.5 and heading < 0.5


def test_sample_time_of_one_second_is_stable():
    _, eta, _ = run_graph(1000.0, plant={"step_period_s": 1.0}, mpc={"sample_time_s": 1.0, "min_horizon_s": 0.0})
    position, heading = final_error(eta)
    assert position < 0.5 and heading < 0.5


def test_noise_with_estimator_stays_within_1_m_and_1_deg():
    noise = {"noise.enabled": True, "noise.position_sigma_m": 0.5, "noise.heading_sigma_deg": 0.5, "seed": 1}
    _, eta_on, cmd_on = run_graph(3000.0, plant=noise, navigation={"estimator.enabled": True})
    _, eta_off, cmd_off = run_graph(3000.0, plant=noise)
    half = slice(len(eta_on) // 2, None)
    err = eta_on[half] - STEP_REFERENCE
    position = float(np.max(np.hypot(err[:, 0], err[:, 1])))
    heading = float(np.max(np.abs([frames.wrap_angle(e) for e in err[:, 2]])) / DEG)
    bound = np.array([4e6, 1e6, 4e8])
    std_on = np.std(cmd_on[len(cmd_on) // 2:], axis=0) / bound
    std_off = np.std(cmd_off[len(cmd_off) // 2:], axis=0) / bound
    print(f"\nnoise 0.5 m / 0.5 deg: with estimator max error {position:.2f} m, {heading:.2f} deg; "
          f"thrust std (share of bound) with {np.round(std_on, 4)} without {np.round(std_off, 4)}")
    assert position < 1.0 and heading < 1.0
    assert np.all(std_on < 0.05) and np.all(std_on < std_off)


# --- bad input to the MPC node -------------------------------------------------------------
def nav_msg(state: np.ndarray, stamp_ns: int, ref=(50.0, 0.0, 0.0)) -> Float64MultiArray:
    return conv.nav_state_to_msg(NavState(state, np.array(ref), np.zeros(3), stamp_ns))


def test_mpc_rejects_bad_states_holds_then_zeroes():
    import time

    # against the node's wall clock: steps stamped a few minutes back, well inside a physical
    # state age limit (the parameter's ceiling is 1e6 s; "never stale" is not a value)
    base = (time.time_ns() // NS - 300) * NS
    with Graph() as graph:
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=PARAMS,
                             overrides={"use_sim_time": False, "state_max_age_s": 3600.0, "diagnostics_period_s": 0.2}))
        node = graph.probe.node
        pub = node.create_publisher(Float64MultiArray, "/navigation/state", 10)
        cmds = graph.probe.record("/ship/thrust_cmd", WrenchStamped)
        diags = graph.probe.record("/diagnostics", DiagnosticArray)
        graph.wait_for_subscribers("/navigation/state", 1, 20.0)
        graph.wait_for_publishers("/ship/thrust_cmd", 1, 20.0)

        def send_and_wait(msg, stamp_ns):
            """The command answering ``msg`` (stamped ``stamp_ns``), sent again until it comes:
            the MPC's writer may match the probe's reader after the probe's side matched."""
            seen = len(cmds.messages)

            def answer():
                return next((m for m in cmds.messages[seen:] if conv.stamp_to_ns(m.header.stamp) == stamp_ns), None)
            graph.publish_until(lambda: pub.publish(msg), lambda: answer() is not None, 20.0,
                                f"the command of step {(stamp_ns - base) / NS:g} s")
            return conv.wrench_from_msg(answer())

        good = send_and_wait(nav_msg(np.zeros(18), base + 10 * NS), base + 10 * NS)
        assert good[0] > 0.0
        bad = np.zeros(18)
        bad[4] = math.nan
        held = send_and_wait(nav_msg(bad, base + 20 * NS), base + 20 * NS)
        zero = send_and_wait(nav_msg(bad, base + 30 * NS), base + 30 * NS)
        assert np.array_equal(held, good) and np.array_equal(zero, np.zeros(3))
        pub.publish(nav_msg(np.zeros(18), base + 5 * NS))  # older than the last step: stale
        repeat = send_and_wait(nav_msg(bad, base + 30 * NS), base + 30 * NS)  # a repeat of step 30: same answer
        assert np.array_equal(repeat, zero)
        # every command answered a step that was sent (the stale one never was)
        assert {conv.stamp_to_ns(m.header.stamp) for m in cmds.messages} == {base + k * NS for k in (10, 20, 30)}

        def rejected() -> dict:
            return conv.latest_status_values(diags.messages, "mpc")
        graph.wait_until(lambda: rejected().get("rejected_stale") == "1", 10.0, "stale rejection in diagnostics")
        assert rejected()["rejected_non_finite"] == "2"


def test_mpc_keeps_answering_real_steps_after_a_future_stamped_state():
    """Issue 11: one state stamped 1000 s ahead of the node's clock must not stall the MPC."""
    import time

    with Graph() as graph:
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=PARAMS,
                             # three steps 10 s apart are sent at once against a wall clock: the
                             # tolerance must cover the last of them (20 s ahead), not 1000 s
                             overrides={"use_sim_time": False, "diagnostics_period_s": 0.2,
                                        "stamp_future_tolerance_s": 30.0, "guidance_discovery_wait_s": 0.0}))
        pub = graph.probe.node.create_publisher(Float64MultiArray, "/navigation/state", 10)
        cmds = graph.probe.record("/ship/thrust_cmd", WrenchStamped)
        diags = graph.probe.record("/diagnostics", DiagnosticArray)
        graph.wait_for_subscribers("/navigation/state", 1, 20.0)
        graph.wait_for_publishers("/ship/thrust_cmd", 1, 20.0)
        t0 = time.time_ns() // NS * NS  # the node's clock is the wall clock here
        pub.publish(nav_msg(np.zeros(18), t0 + 1000 * NS))
        for k in range(3):
            pub.publish(nav_msg(np.zeros(18), t0 + 10 * k * NS))

        def stamps() -> list[int]:
            return [conv.stamp_to_ns(m.header.stamp) for m in cmds.messages]
        # the last step sent again until answered (the MPC's writer may match the probe's reader
        # late): a repeat of an answered stamp gets the same answer, a first answer completes it
        graph.publish_until(lambda: pub.publish(nav_msg(np.zeros(18), t0 + 20 * NS)),
                            lambda: t0 + 20 * NS in stamps(), 20.0, "the command of the third step")
        answered = list(dict.fromkeys(stamps()))  # in order, repeats once
        assert answered[-1] == t0 + 20 * NS and set(answered) <= {t0, t0 + 10 * NS, t0 + 20 * NS}
        assert answered == sorted(answered)  # the future state stalled nothing and was never answered

        def values() -> dict:
            return conv.latest_status_values(diags.messages, "mpc")
        graph.wait_until(lambda: values().get("rejected_future") == "1" and values().get("steps") == "3",
                         10.0, "the future state counted and all three steps solved")


def test_without_guidance_the_first_state_is_answered_after_the_discovery_wait():
    """Lockstep, trajectory: the first state waits for guidance's reference path while discovery
    may still be finding guidance (``guidance_discovery_wait_s``); with no guidance in the graph
    it is answered after the wait, named in the log, and the next states are not held."""
    with Graph() as graph:
        mpc = graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=PARAMS,
                                   overrides={"use_sim_time": False, "guidance_discovery_wait_s": 1.0,
                                              "stamp_future_tolerance_s": 30.0}))
        pub = graph.probe.node.create_publisher(Float64MultiArray, "/navigation/state", 10)
        cmds = graph.probe.record("/ship/thrust_cmd", WrenchStamped)
        graph.wait_for_subscribers("/navigation/state", 1, 20.0)
        graph.wait_for_publishers("/ship/thrust_cmd", 1, 20.0)
        t0 = time.time_ns() // NS * NS
        graph.publish_until(lambda: pub.publish(nav_msg(np.zeros(18), t0)),
                            lambda: bool(cmds.messages), 30.0, "the command of the first state")
        graph.publish_until(lambda: pub.publish(nav_msg(np.zeros(18), t0 + 10 * NS)),
                            lambda: conv.stamp_to_ns(cmds.messages[-1].header.stamp) == t0 + 10 * NS, 30.0,
                            "the command of the second state")
        assert "no guidance/reference_path publisher after 1.0 s" in mpc.output()


@pytest.mark.parametrize(("override", "needle"), [
    ({"horizon_steps": 0, "min_horizon_s": 0.0}, "horizon_steps"),
    ({"sample_time_s": 0.0}, "sample_time_s"),
    ({"scaled.heading_per_deg": -1.0}, "scaled.heading_per_deg"),
    ({"input_rate_max_per_s": [1.0, -1.0, 1.0]}, "input_rate_max_per_s"),
    ({"formulation": "fuzzy"}, "formulation"),
    ({"executor_cpu_core": 4096}, "executor_cpu_core"),
    ({"busy_poll_s": -1.0}, "busy_poll_s"),
])
def test_mpc_refuses_to_start_on_bad_parameters(override, needle):
    with Graph() as graph:
        proc = graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=PARAMS, overrides=override))
        code = graph.wait_exit(proc, 30.0)
    assert code == 2 and needle in proc.output() and "Traceback" not in proc.output()


def test_navigation_rejects_non_finite_and_wrong_frame_measurements():
    from geometry_msgs.msg import PoseStamped, TwistStamped

    with Graph() as graph:
        graph.start(NodeSpec("ship_navigation", "navigation_node", name="navigation", params_files=PARAMS,
                             overrides={**REFERENCE, "use_sim_time": False, "diagnostics_period_s": 0.2}))
        node = graph.probe.node
        pose_pub = node.create_publisher(PoseStamped, "/ship/pose", 10)
        twist_pub = node.create_publisher(TwistStamped, "/ship/twist", 10)
        thrust_pub = node.create_publisher(WrenchStamped, "/ship/thrust", 10)
        states = graph.probe.record("/navigation/state", Float64MultiArray)
        diags = graph.probe.record("/diagnostics", DiagnosticArray)
        # each of the three publishers matched: a message sent before its own writer matched
        # the node's reader is lost (the thrust's match says nothing about the pose's)
        for topic in ("/ship/pose", "/ship/twist", "/ship/thrust"):
            graph.wait_for_subscribers(topic, 1, 20.0)
        graph.wait_for_publishers("/navigation/state", 1, 20.0)
        bad_pose = conv.pose_to_msg(np.array([math.nan, 0.0, 0.0]), 0, "map")
        pose_pub.publish(bad_pose)
        twist_pub.publish(conv.twist_to_msg(np.zeros(3), 0, "odom"))  # wrong frame
        pose_pub.publish(conv.pose_to_msg(np.zeros(3), 0, "map"))
        twist_pub.publish(conv.twist_to_msg(np.zeros(3), 0, "base_link"))
        thrust_pub.publish(conv.wrench_to_msg(np.zeros(3), 0, "base_link"))
        # the good pose again until the state comes (navigation's writer may match the probe's
        # reader late): a pose of an answered stamp gets the same state again, counted once
        graph.publish_until(lambda: pose_pub.publish(conv.pose_to_msg(np.zeros(3), 0, "map")),
                            lambda: len(states.messages) >= 1, 20.0, "one navigation state")
        state = conv.nav_state_from_msg(states.messages[0])
        assert np.all(np.isfinite(state.state))
        # the reference 50 m north and 50 m east of a ship heading north
        assert np.allclose(state.reference_b[:2], [50.0, 50.0], atol=1e-9)

        def values() -> dict:
            return conv.latest_status_values(diags.messages, "navigation")
        graph.wait_until(lambda: values().get("rejected") == "2", 10.0, "two rejections in diagnostics")
        assert values()["rejected_pose_non_finite"] == "1" and values()["rejected_twist_wrong_frame"] == "1"
