"""Trust boundaries on real node processes (issue 18): a foreign ``guidance/mission_state``
"docked" or one foreign ``mpc/thrust_need`` ends the run as interference, never docked or
aborted; ``use_sim_time`` is read-only on every node.  Graph tests: run this file on its own."""

from __future__ import annotations

import time

import pytest
from fault_run import foreign_run, interference_outcome
from rclpy.parameter import Parameter

from gnc_testkit import CONFIG
from ship_gnc_bringup.harness import Graph, NodeSpec

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)
PARAMS = [CONFIG / "ship_gnc.yaml"]


@pytest.mark.parametrize("stamp", ["zero", "now", "zero_then_gone"])
def test_a_foreign_docked_mission_state_ends_the_run_as_interference(tmp_path, stamp):
    """The attack: a second process publishes a latched "docked" (stamp 0 or the graph's sim
    time) once the run steps; it ended the run docked, exit 0, 2.7 km from the berth.
    ``zero_then_gone``: the publisher delivers once and is destroyed at once, so a periodic
    scan of the publishers may never list it; the run's matched count still names it."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    args = ["south_harbour", "--out", str(tmp_path / "run"), "--no-report", "--progress-period", "0.5"]
    with foreign_run(args) as (run, make_probe):
        run.wait_for_line("graph connected", 180.0)
        probe = make_probe()
        clock = probe.record("/clock", Clock)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        publisher = probe.node.create_publisher(DiagnosticArray, "/guidance/mission_state", latched)
        appeared = time.monotonic()
        msg = DiagnosticArray()
        msg.status = [DiagnosticStatus(name="guidance: mission", message="docked",
                                       values=[KeyValue(key="since_s", value="0.0")])]
        if stamp == "zero_then_gone":  # one message, delivered to the run's two subscribers, then gone
            publisher.publish(msg)
            while publisher.get_subscription_count() < 2 and time.monotonic() < appeared + 30.0:
                probe.spin_once(0.005)
            probe.node.destroy_publisher(publisher)  # at once: a scan may never list it
        while run.exited_at is None and time.monotonic() < appeared + 60.0:
            if stamp != "zero_then_gone":
                if stamp == "now" and clock.messages:
                    msg.header.stamp = clock.messages[-1].clock
                publisher.publish(msg)
            probe.spin_once(0.05)
        code = run.wait(60.0)
    print(f"\nforeign docked ({stamp}): {interference_outcome(run, code, '/guidance/mission_state')}")


def test_one_foreign_thrust_need_ends_the_run_as_interference_not_as_an_abort(tmp_path):
    """The attack the input fuzzer found: one ``mpc/thrust_need`` of three sway limits, stamped
    with the step guidance is at, from another process that leaves at once.  Guidance took it
    as the MPC's and aborted the mission, and the run would have ended ``aborted`` (exit 5)
    600 s later.  The publishers of the inputs one message acts on are now counted as they
    match (topics.ONE_MESSAGE_INPUTS), so the run names the visitor even when no scan listed it
    (``had 1 publisher(s)``; a scan that did list it names it as ``has a publisher``)."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    args = ["south_harbour", "--out", str(tmp_path / "run"), "--no-report", "--progress-period", "0.5"]
    with foreign_run(args) as (run, make_probe):
        run.wait_for_line("graph connected", 180.0)
        probe = make_probe()
        clock = probe.record("/clock", Clock)  # the step the graph is at, before the publisher exists
        listening = time.monotonic()
        while not clock.messages and time.monotonic() < listening + 30.0:
            probe.spin_once(0.01)
        assert clock.messages, "no /clock within 30 s"
        publisher = probe.node.create_publisher(WrenchStamped, "/mpc/thrust_need",
                                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        appeared = time.monotonic()
        # guidance, the recorder and the run's own watch (a scan may list this publisher
        # meanwhile and end the run: interference all the same)
        while publisher.get_subscription_count() < 3 and run.exited_at is None and time.monotonic() < appeared + 30.0:
            probe.spin_once(0.005)
        need = WrenchStamped()
        need.header.frame_id = "base_link"
        need.header.stamp = clock.messages[-1].clock  # the step the graph is at
        need.wrench.force.y = -3.0e6  # FLU: 3 MN to port, three sway limits of the ferry
        publisher.publish(need)
        probe.spin_once(0.05)
        probe.node.destroy_publisher(publisher)  # at once: a scan may never list it
        code = run.wait(120.0)
    print(f"\nforeign thrust need: {interference_outcome(run, code, '/mpc/thrust_need')}")


def test_use_sim_time_is_read_only_on_every_node():
    from rclpy.parameter_client import AsyncParameterClient

    nodes = [("ship_navigation", "navigation_node", "navigation"), ("ship_gnc_bag", "recorder_node", "recorder"),
             ("ship_mpc", "mpc_node", "mpc"), ("ship_plant", "plant_node", "plant")]
    with Graph() as graph:
        for package, executable, name in nodes:
            overrides = {"bag_directory": str(graph.log_dir / "bag")} if name == "recorder" else {}
            if name == "plant":
                overrides["lockstep_wait_for_commander"] = True
            graph.start(NodeSpec(package, executable, name=name, params_files=PARAMS, overrides=overrides))
        for _, _, name in nodes:
            client = AsyncParameterClient(graph.probe.node, name)
            graph.wait_until(lambda c=client: c.services_are_ready(), 60.0, f"the parameter services of {name}")

            def value(c=client, n=name) -> bool:
                got = c.get_parameters(["use_sim_time"])
                graph.wait_until(got.done, 30.0, f"use_sim_time of {n}")
                return got.result().values[0].bool_value

            before = value()
            future = client.set_parameters([Parameter("use_sim_time", value=not before)])
            graph.wait_until(future.done, 30.0, f"the answer to setting use_sim_time on {name}")
            result = future.result().results[0]
            assert not result.successful and "read once at start-up" in result.reason, (name, result.reason)
            assert value() is before, name  # unchanged


def test_an_iteration_limit_that_cripples_the_mpc_is_refused_before_any_node_starts(tmp_path):
    """The attack that got past every refusal (issue 18, item 4): ``mpc.daqp.iter_limit: 1`` lay
    inside its old range (1-10^6), and every step then answered the fallback.  The check now
    refuses an iteration limit below the QP's 3 N inputs: ``ship-gnc run`` exits 2 in one line
    naming the scenario's key, no node started, no bag written.  (The fallback streak itself
    is named from the MPC's diagnostics by ``test_trust_inputs.py::test_the_run_names_an_mpc_fallback_streak``.)"""
    from gnc_testkit import scenario_copy, ship_gnc

    scenario = scenario_copy(tmp_path, "south_harbour", "  mpc: {daqp.iter_limit: 1}\n")
    done = ship_gnc("run", str(scenario), "--out", str(tmp_path / "run"), "--no-report", timeout=120.0)
    errors = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stdout[-2000:] + done.stderr[-2000:]
    named = [line for line in errors if "scenario.mpc.daqp.iter_limit" in line and "must be >= 3 x the horizon" in line]
    assert named, errors
    assert "Traceback" not in done.stderr and not (tmp_path / "run" / "bag").exists()
