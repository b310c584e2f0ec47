"""ROS 2 node: plans the route at start-up, then one reference per step (thesis 3.2, 4.4).

A thin adapter around :class:`ship_guidance.guidance_step.GuidanceBlock`, which owns every
per-step rule (repeats, stamp checks at both ends, switching, reference mode, docked
judgement, output guard): each ``ship/pose`` stamped ``t_k`` becomes ``guidance/reference``
stamped ``t_k``; ``ship/twist`` of the same step decides the mission state, published on
change on ``guidance/mission_state`` (latched, stamped with the sim time the state was
reached).  The route (nav_msgs/Path) and the map (MarkerArray) are latched for late
joiners.  A map or scenario that cannot be planned makes the node refuse to start.
"""

from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PolygonStamped, PoseStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from ship_gnc_common import frames
from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_live_parameters, wall_clock
from ship_gnc_common.run_files import read_run_files, run_files_text
from ship_gnc_common.stack_config import resolve_vessel_file
from ship_gnc_common.stamps import clock_reading, future_tolerance_ns
from ship_gnc_common.status_gate import StatusGate, status_signature
from ship_gnc_common.topics import (
    DIAGNOSTICS,
    GUIDANCE_CORRIDOR,
    GUIDANCE_MARKERS,
    GUIDANCE_MISSION_STATE,
    GUIDANCE_REFERENCE,
    GUIDANCE_REFERENCE_PATH,
    GUIDANCE_ROUTE,
    GUIDANCE_RUN_FILES,
    GUIDANCE_SPEED_LIMIT,
    MPC_THRUST_NEED,
    SHIP_POSE,
    SHIP_TWIST,
    STATE_QOS_DEPTH,
)
from ship_guidance.guidance_step import GuidanceBlock, MissionState, PoseInput, TwistInput
from ship_guidance.markers import map_and_route_markers
from ship_guidance.mission import build_mission
from ship_guidance.safety import SafetyMonitor, safety_settings
from ship_guidance.settings import guidance_settings
from ship_guidance.switcher import tolerance_schedule

MISSION_STATUS_NAME = "guidance: mission"


def waypoint_eta(x: float, y: float, yaw: float) -> np.ndarray:
    """An ENU waypoint as Fossen's ``eta`` (NED) for the message conversion."""
    return frames.pose_enu_to_ned(x, y, yaw)


def mission_state_msg(state: MissionState) -> DiagnosticArray:
    """TEAM contract 3: one status ``guidance: mission``, message = the state."""
    level = DiagnosticStatus.OK if state.state in ("underway", "docked") else DiagnosticStatus.WARN
    values = {"state": state.state, "since_s": f"{state.since_s:.3f}", "reason": state.reason}
    return conv.diagnostics_msg(MISSION_STATUS_NAME, level, state.state, "ship_guidance", values,
                                conv.ns_to_stamp(state.stamp_ns))


def _settings_problem(candidate: dict, source: str) -> str | None:
    """Why a candidate parameter set is not valid guidance settings, or None."""
    try:
        guidance_settings(candidate, source)
    except ConfigError as exc:
        return str(exc)
    return None


def speed_limit_msg(limit_mps: tuple[float, float], stamp_ns: int, frame: str) -> TwistStamped:
    """TEAM contract 4: twist.linear.x = largest |surge|, linear.y = largest |sway| (m/s), base_link."""
    msg = TwistStamped()
    msg.header.stamp = conv.ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame
    msg.twist.linear.x, msg.twist.linear.y = float(limit_mps[0]), float(limit_mps[1])
    return msg


class GuidanceNode(Node):
    """Waypoint guidance over a Voronoi route (adapter around :class:`GuidanceBlock`)."""

    def __init__(self) -> None:
        super().__init__("guidance")
        source = f"parameters of node '{self.get_name()}'"
        params, self.live = declare_live_parameters(self, "guidance", lambda p: _settings_problem(p, source))
        self.mission = build_mission(params, source)
        self._effective = {**params, **self.mission.scenario.guidance_overrides}  # as build_mission merged them
        self.cfg = self.mission.settings
        vessel = self.mission.vessel
        thrusters = vessel.thrusters
        lo = np.array(thrusters.min_force, dtype=float)
        lo[0] = max(lo[0], -thrusters.astern_max_force_n)  # contract 7, as the MPC bounds it
        safety = SafetyMonitor(safety_settings(params, source, self.mission.scenario), self.mission.scenario.harbour,
                               self.mission.route.waypoints, vessel.length_m, vessel.beam_m, lo,
                               np.array(thrusters.max_force, dtype=float), vessel.damping_matrix)
        self.block = GuidanceBlock(self.mission, future_tolerance_ns(params, source), safety=safety)
        self._warned = 0

        qos = QoSProfile(depth=STATE_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.reference_pub = self.create_publisher(PoseStamped, GUIDANCE_REFERENCE, qos)
        self.speed_limit_pub = self.create_publisher(TwistStamped, GUIDANCE_SPEED_LIMIT, qos)
        self.corridor_pub = self.create_publisher(PolygonStamped, GUIDANCE_CORRIDOR, qos)
        self.reference_path_pub = self.create_publisher(Path, GUIDANCE_REFERENCE_PATH, qos)
        self._reference_path_msg = Path()  # reused: 21 poses built anew each step cost more than the rest
        self.route_pub = self.create_publisher(Path, GUIDANCE_ROUTE, latched)
        self.markers_pub = self.create_publisher(MarkerArray, GUIDANCE_MARKERS, latched)
        self.mission_pub = self.create_publisher(DiagnosticArray, GUIDANCE_MISSION_STATE, latched)
        self.run_files_pub = self.create_publisher(String, GUIDANCE_RUN_FILES, latched)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, qos)
        # the thrust need first: where it and the next pose wait together, the executor takes the
        # subscriptions in this order, and need k belongs before pose k + 1 (as in the direct run)
        self.create_subscription(WrenchStamped, MPC_THRUST_NEED, self._on_thrust_need, qos)
        self.create_subscription(PoseStamped, SHIP_POSE, self._on_pose, qos)
        self.create_subscription(TwistStamped, SHIP_TWIST, self._on_twist, qos)
        # no status before the clock runs (status_gate.py): none stamped 0 or before sim time
        self._status_gate = StatusGate(lambda: self.get_clock().now().nanoseconds > 0, hold_until_started=True)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=wall_clock())
        self._publish_route()
        self._publish_run_files()
        self.mission_pub.publish(mission_state_msg(self.block.mission_state))
        route = self.mission.route
        self.get_logger().info(
            f"scenario '{self.mission.scenario.name}': {len(route.waypoints)} waypoints, {route.length_m:.0f} m, "
            f"minimum clearance {route.min_clearance_m:.1f} m (needs {0.5 * self.mission.vessel.beam_m:.1f} m "
            f"half beam + margin)")

    def _publish_route(self) -> None:
        wps = self.mission.route.waypoints
        etas = np.array([waypoint_eta(w.x_m, w.y_m, w.yaw_rad) for w in wps])
        self.route_pub.publish(conv.path_to_msg(etas, 0, self.cfg.map_frame))
        tolerances = [*tolerance_schedule(self.cfg.position_tolerances_m, len(wps) - 1), self.cfg.docking.position_m]
        self.markers_pub.publish(map_and_route_markers(self.mission.scenario.harbour, self.mission.route, tolerances,
                                                       self.cfg.map_frame))

    def _publish_run_files(self) -> None:
        """The scenario, map and vessel files the route was planned with, latched: any
        recorder then puts the run's inputs into its bag (``ship-gnc report`` reads them)."""
        scenario = self.mission.scenario
        files = read_run_files(scenario.source, scenario.map_path, resolve_vessel_file(scenario.vessel),
                               scenario.harbour.text)
        self.run_files_pub.publish(String(data=run_files_text(files)))

    def _warn_rejections(self) -> None:
        total = sum(self.block.rejected.values())
        if total != self._warned:
            self._warned = total
            self.get_logger().warning(f"rejected inputs so far {dict(self.block.rejected)}",
                                      throttle_duration_sec=self.cfg.log_throttle_s)

    def _apply_live_changes(self) -> None:
        """Lookahead and switching tolerances set at run time (checked when set) take effect now."""
        changes = self.live.take_changes()
        if not changes:
            return
        self._effective.update(changes)
        self.cfg = self.block.cfg = guidance_settings(self._effective, f"parameters of node '{self.get_name()}'")
        n, sw = len(self.mission.route.waypoints) - 1, self.block.switcher
        sw.position_tol = [*tolerance_schedule(self.cfg.position_tolerances_m, n), self.cfg.docking.position_m]
        sw.yaw_tol = [*tolerance_schedule(self.cfg.yaw_tolerances_rad, n), self.cfg.docking.heading_rad]
        self._publish_route()  # the markers show the new tolerances
        self.get_logger().info(f"applied {changes}")

    def _on_pose(self, msg: PoseStamped) -> None:
        self._apply_live_changes()
        pose = PoseInput(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id, conv.pose_from_msg(msg))
        out = self.block.step_pose(pose, clock_reading(self.get_clock().now().nanoseconds))
        if out is None:
            return self._warn_rejections()
        # corridor and speed limit before the reference: navigation answers the reference with
        # the state the MPC steps on, so these are in the MPC's queues first (and the MPC waits
        # for its step's, MpcBlock.waiting, should DDS deliver them later all the same)
        if not out.repeat and self.block.safety is not None and self.block.safety.settings.corridor_enabled:
            # no region this step (the ship inside an obstacle): an empty polygon, which the MPC
            # refuses like a lost corridor, instead of silence it would wait for
            vertices = self.block.last_corridor if self.block.last_corridor is not None else np.zeros((0, 2))
            self.corridor_pub.publish(conv.polygon_to_msg(vertices, out.stamp_ns, self.cfg.map_frame))
        self.speed_limit_pub.publish(speed_limit_msg(out.speed_limit_mps, out.stamp_ns, self.block.base_frame))
        self.reference_pub.publish(conv.pose_to_msg(out.eta_ref, out.stamp_ns, self.cfg.map_frame))
        # the reference path after the reference: its poses, message and serialisation (~1 ms of
        # CPU) are then off the lockstep loop's critical path; an MPC that follows it waits for
        # its step's (MpcBlock.waiting), the default one does not subscribe
        path = self.block.reference_path()
        if path is not None:
            self.reference_path_pub.publish(conv.timed_path_to_msg(self._reference_path_msg, path, out.stamp_ns,
                                                                   out.path_step_ns, self.cfg.map_frame))
        self._mission_changed(self.block.step_held_twist())  # a twist of this step that came first
        if out.switched:
            wp = self.block.switcher.active_waypoint
            self.get_logger().info(f"t = {out.stamp_ns / 1e9:.0f} s: waypoint {self.block.switcher.active} "
                                   f"({wp.kind}) at ({wp.x_m:.0f}, {wp.y_m:.0f})")
            self._publish_diagnostics()  # on every switch too: the count in a bag is then final

    def _on_twist(self, msg: TwistStamped) -> None:
        twist = TwistInput(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id, conv.twist_from_msg(msg))
        self._mission_changed(self.block.step_twist(twist))

    def _mission_changed(self, changed: MissionState | None) -> None:
        if changed is not None:
            self.mission_pub.publish(mission_state_msg(changed))
            self._publish_diagnostics()

    def _on_thrust_need(self, msg: WrenchStamped) -> None:
        """``mpc/thrust_need`` (base_link at the berth heading): the abort check (contract 6)."""
        need = conv.wrench_from_msg(msg)  # FRD
        if msg.header.frame_id != self.block.base_frame or not np.all(np.isfinite(need)):
            self.block.rejected["thrust_need_bad"] += 1
            return self._warn_rejections()
        changed = self.block.step_thrust_need(need, conv.stamp_to_ns(msg.header.stamp))
        if changed is not None:
            self.get_logger().warning(f"mission aborted: {changed.reason}")
            self.mission_pub.publish(mission_state_msg(changed))
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        """The one place diagnostics leave this node: the block's values are finite-guarded."""
        values = self.block.diagnostics()
        message = self.block.mission_state.state
        if not self._status_gate.allow(status_signature(DiagnosticStatus.OK, message, values)):
            return
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: waypoints", DiagnosticStatus.OK, message,
                                                   "ship_guidance", values, self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_guidance guidance_node``."""
    return run_node("guidance", GuidanceNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
