"""The guidance node as a process: latched route and markers, stamped references, refusal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from gnc_testkit import CONFIG
from ship_gnc_bringup.harness import Graph, NodeSpec
from ship_gnc_common import frames
from ship_gnc_common import ros_conversions as conv

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

PARAMS = [CONFIG / "ship_gnc.yaml"]
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_route_is_latched_and_references_carry_the_pose_stamp():
    with Graph() as graph:
        graph.start(NodeSpec("ship_guidance", "guidance_node", name="guidance", params_files=PARAMS,
                             overrides={"use_sim_time": False}))
        graph.wait_for_publishers("/guidance/route", 1, 30.0)
        # a late joiner still gets the route and the map
        got = graph.wait_for_messages({"/guidance/route": Path, "/guidance/markers": MarkerArray}, 20.0, LATCHED)
        route, markers = got["/guidance/route"], got["/guidance/markers"]
        assert len(route.poses) >= 3 and route.header.frame_id == "map"
        assert {m.ns for m in markers.markers} >= {"land", "quay", "route", "waypoint_areas"}
        berth = route.poses[-1].pose.position
        assert (berth.x, berth.y) == (-1930.0, 1850.0)  # the scenario berth, ENU on the wire
        pose_pub = graph.probe.node.create_publisher(PoseStamped, "/ship/pose", 10)
        refs = graph.probe.record("/guidance/reference", PoseStamped)
        limits = graph.probe.record("/guidance/speed_limit", TwistStamped)
        graph.wait_for_subscribers("/ship/pose", 1, 20.0)
        start = conv.pose_to_msg(frames.pose_enu_to_ned(150.0, -2200.0, math.radians(100.0)),
                                 70 * conv.NS_PER_S, "map")
        # guidance may answer before its writer has matched the reference subscription made just
        # now: the pose again until a reference comes back (a repeated stamp gets the same answer)
        graph.publish_until(lambda: pose_pub.publish(start), lambda: bool(refs.messages) and bool(limits.messages),
                            20.0, "a reference")
        ref = refs.messages[0]
        assert conv.stamp_to_ns(ref.header.stamp) == 70 * conv.NS_PER_S and ref.header.frame_id == "map"
        assert np.all(np.isfinite(conv.pose_from_msg(ref)))
        # the speed schedule with the reference (contract 4): same stamp, base_link, |surge| >= |sway| > 0
        limit = limits.messages[0]
        assert conv.stamp_to_ns(limit.header.stamp) == 70 * conv.NS_PER_S and limit.header.frame_id == "base_link"
        assert 0.0 < limit.twist.linear.y <= limit.twist.linear.x <= 2.5


def test_unreachable_berth_refuses_to_start_naming_the_cause(tmp_path):
    import json

    from shapely.geometry import box, mapping

    ring = box(-300, -300, 300, 300).difference(box(-200, -200, 200, 200))
    doc = {"type": "FeatureCollection", "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
           "features": [{"type": "Feature", "properties": {"kind": "land", "name": "lagoon wall"},
                         "geometry": json.loads(json.dumps(mapping(ring)))}]}
    (tmp_path / "lagoon.geojson").write_text(json.dumps(doc))
    scenario = tmp_path / "lagoon.yaml"
    scenario.write_text("scenario:\n  name: lagoon\n  map: lagoon.geojson\n  vessel: ropax_ferry\n"
                        "  start: {x_east_m: -1000.0, y_north_m: 0.0, heading_nautical_deg: 90.0}\n"
                        "  berth: {x_east_m: 0.0, y_north_m: 0.0, heading_nautical_deg: 90.0}\n"
                        "  guidance: {approach_distance_m: 50.0}\n")
    with Graph() as graph:
        proc = graph.start(NodeSpec("ship_guidance", "guidance_node", name="guidance", params_files=PARAMS,
                                    overrides={"scenario": str(scenario)}))
        code = graph.wait_exit(proc, 30.0)
    assert code == 2 and "unreachable" in proc.output() and "Traceback" not in proc.output()


def test_mission_state_is_latched_and_no_non_finite_value_leaves_guidance():
    """Transport of the rules: the latched mission state, a future stamp refused against the
    node's own clock, a huge pose answered with a finite reference, finite diagnostics."""
    import time

    from diagnostic_msgs.msg import DiagnosticArray

    with Graph() as graph:
        graph.start(NodeSpec("ship_guidance", "guidance_node", name="guidance", params_files=PARAMS,
                             overrides={"use_sim_time": False, "diagnostics_period_s": 0.2}))
        graph.wait_for_publishers("/guidance/mission_state", 1, 30.0)
        got = graph.wait_for_messages({"/guidance/mission_state": DiagnosticArray}, 20.0, LATCHED)
        status = got["/guidance/mission_state"].status[0]
        assert status.name == "guidance: mission" and status.message == "underway"
        assert {kv.key: kv.value for kv in status.values}["since_s"] == "0.000"
        diags = graph.probe.record("/diagnostics", DiagnosticArray)
        refs = graph.probe.record("/guidance/reference", PoseStamped)
        pose_pub = graph.probe.node.create_publisher(PoseStamped, "/ship/pose", 10)
        graph.wait_for_subscribers("/ship/pose", 1, 20.0)
        now_ns = time.time_ns()  # the node's clock without sim time is the wall clock
        future = conv.pose_to_msg(frames.pose_enu_to_ned(150.0, -2200.0, 1.0), now_ns + 1000 * conv.NS_PER_S, "map")
        huge = conv.pose_to_msg(np.array([1e308, 1e308, 0.0]), now_ns, "map")

        pose_pub.publish(future)
        graph.publish_until(lambda: pose_pub.publish(huge), lambda: len(refs.messages) >= 1, 20.0,
                            "a reference to the huge pose")
        assert conv.stamp_to_ns(refs.messages[0].header.stamp) == now_ns  # the future stamp never answered
        assert np.all(np.isfinite(conv.pose_from_msg(refs.messages[0])))

        def values() -> dict:
            return conv.latest_status_values(diags.messages, "guidance")
        graph.wait_until(lambda: values().get("rejected_pose_future") == "1", 10.0, "the future pose counted")
        for array in diags.messages:
            for kv in (kv for s in array.status for kv in s.values):
                assert kv.value.lower() not in ("nan", "inf", "-inf"), kv
