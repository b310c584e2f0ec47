"""Parameters set at run time on node processes, over the parameter services (what
``ros2 param set`` calls): read-only ones refused with the reason, live ones checked and
applied at the next step, sets that would change nothing refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter

from gnc_testkit import CONFIG
from ship_gnc_bringup.harness import Graph, NodeSpec
from ship_gnc_common import frames
from ship_gnc_common import ros_conversions as conv

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

PARAMS = [CONFIG / "ship_gnc.yaml"]
START = (150.0, -2200.0, math.radians(100.0))  # south_harbour's start, ENU


def _client(graph: Graph, node: str):
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(graph.probe.node, node)
    graph.wait_until(lambda: client.services_are_ready(), 30.0, f"the parameter services of {node}")
    return client


def _set(graph: Graph, client, name: str, value) -> tuple[bool, str]:
    future = client.set_parameters([Parameter(name, value=value)])
    graph.wait_until(future.done, 30.0, f"the answer to setting {name}")
    result = future.result().results[0]
    return result.successful, result.reason


def _describe(graph: Graph, client, name: str):
    future = client.describe_parameters([name])
    graph.wait_until(future.done, 30.0, f"the description of {name}")
    return future.result().descriptors[0]


def test_guidance_applies_a_new_lookahead_at_the_next_pose_and_refuses_bad_sets():
    with Graph() as graph:
        graph.start(NodeSpec("ship_guidance", "guidance_node", name="guidance", params_files=PARAMS,
                             overrides={"use_sim_time": False}))
        client = _client(graph, "guidance")
        pose_pub = graph.probe.node.create_publisher(PoseStamped, "/ship/pose", 10)
        refs = graph.probe.record("/guidance/reference", PoseStamped)
        graph.wait_for_subscribers("/ship/pose", 1, 20.0)

        def reference_for(stamp_s: int) -> float:
            """Distance from the ship to the reference answered for a pose at the start."""
            pose = conv.pose_to_msg(frames.pose_enu_to_ned(*START), stamp_s * conv.NS_PER_S, "map")

            def answered() -> bool:
                return any(conv.stamp_to_ns(r.header.stamp) == stamp_s * conv.NS_PER_S for r in refs.messages)
            graph.publish_until(lambda: pose_pub.publish(pose), answered, 20.0, f"the reference for t = {stamp_s} s")
            ref = next(r for r in refs.messages if conv.stamp_to_ns(r.header.stamp) == stamp_s * conv.NS_PER_S)
            return math.hypot(ref.pose.position.x - START[0], ref.pose.position.y - START[1])

        before = reference_for(70)
        assert _set(graph, client, "lookahead_m", -5.0)[0] is False
        assert _set(graph, client, "lookahead_m", "far")[0] is False
        assert reference_for(80) == before  # refused sets changed nothing
        ok, _ = _set(graph, client, "lookahead_m", 20.0)
        assert ok
        after = reference_for(90)
        assert before > 40.0 and abs(after - 20.0) < 1.0, (before, after)  # before: min(80 m, speed limit * lead)
        ok, reason = _set(graph, client, "safety_margin_m", 1.0)
        assert not ok and "read-only" in reason
        d = _describe(graph, client, "lookahead_m")
        assert "[m]" in d.description and "live" in d.description and not d.read_only
        assert d.floating_point_range[0].from_value == 0.0
        assert _describe(graph, client, "safety_margin_m").read_only


def test_mpc_weights_are_live_and_sets_with_no_effect_are_refused():
    with Graph() as graph:
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=PARAMS,
                             overrides={"use_sim_time": False}))
        client = _client(graph, "mpc")
        ok, reason = _set(graph, client, "thesis.stage_factor", 0.1)  # the scaled preset runs
        assert not ok and "no effect" in reason
        ok, reason = _set(graph, client, "scaled.speed_per_mps", math.inf)
        assert not ok and "range" in reason
        ok, reason = _set(graph, client, "sample_time_s", 5.0)
        assert not ok and "read-only" in reason
        assert _set(graph, client, "scaled.position_per_m", 2.0)[0]
        assert np.isclose(_describe(graph, client, "scaled.position_per_m").floating_point_range[0].from_value, 0.0)


def test_the_lockstep_plant_refuses_a_real_time_factor_it_would_not_use():
    with Graph() as graph:
        graph.start(NodeSpec("ship_plant", "plant_node", name="plant", params_files=PARAMS))
        client = _client(graph, "plant")
        ok, reason = _set(graph, client, "real_time_factor", 5.0)
        assert not ok and "lockstep" in reason
        ok, reason = _set(graph, client, "vessel", "supply_vessel")
        assert not ok and "read-only" in reason
