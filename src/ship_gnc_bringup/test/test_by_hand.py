"""The graph started node by node as a user would with `ros2 run`, in real time, in an
unusual order with gaps between the starts (each waits for the previous one to be up).

The parameter files are the ones the README gives for South Harbour (config/south_harbour_by_hand.yaml);
the test points guidance and the plant at the open-water step scenario instead (410 s of sim time
against South Harbour's ~4200 s), so the same by-hand start-up docks in seconds, not minutes."""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from gnc_testkit import CONFIG
from ship_gnc_bringup.harness import Graph, NodeSpec

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

PARAMS = [CONFIG / "ship_gnc.yaml", CONFIG / "south_harbour_by_hand.yaml"]
# config/scenarios/open_water_step.yaml's start, in ROS yaw (nautical 0 deg = ENU 90 deg)
OPEN_WATER_START = {"start_pose.x_east_m": 0.0, "start_pose.y_north_m": 0.0, "start_pose.yaw_enu_deg": 90.0}
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_nodes_started_by_hand_in_real_time_dock():
    with Graph() as graph:
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=PARAMS))
        graph.wait_for_publishers("/ship/thrust_cmd", 1, 30.0)
        graph.start(NodeSpec("ship_guidance", "guidance_node", name="guidance", params_files=PARAMS,
                             overrides={"scenario": "open_water_step"}))
        graph.wait_for_publishers("/guidance/route", 1, 30.0)
        # the README's real-time factor (50x): its command_max_age_s of 5 sim s is 100 ms of wall
        # time for the MPC's answer; at 100x (50 ms) a loaded machine (load 6-8 on the 2 cores)
        # made the turning MPC late, the plant refused its commands as stale and the ship took
        # 110-130 s of wall time to dock instead of 15 s
        graph.start(NodeSpec("ship_plant", "plant_node", name="plant", params_files=PARAMS,
                             overrides=OPEN_WATER_START))
        graph.wait_for_publishers("/ship/pose", 1, 30.0)  # the ship already drifts in real time
        graph.start(NodeSpec("ship_navigation", "navigation_node", name="navigation", params_files=PARAMS))
        mission = graph.probe.record("/guidance/mission_state", DiagnosticArray, LATCHED)
        graph.wait_until(lambda: bool(mission.messages) and mission.messages[-1].status[0].message == "docked",
                         120.0, "docked in real time")  # ~400 s sim at 50x: 8 s
        report = graph.stop()
    assert all(code == 0 for code, _ in report.values()), report
