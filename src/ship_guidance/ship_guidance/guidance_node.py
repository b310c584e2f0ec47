"""ROS 2 node: plans the route at start-up, then one reference per step (thesis 3.2, 4.4).

On each ``ship/pose`` stamped ``t_k`` the switcher may advance (convex-area test) and the
active waypoint goes out as ``guidance/reference`` stamped ``t_k``; a repeated stamp is
answered with the same reference.  ``ship/twist`` of the same step decides the docked
state (``guidance/docked``).  The route (nav_msgs/Path) and the map (MarkerArray) are
latched (transient local) for late joiners.  A map or scenario that cannot be planned
makes the node refuse to start, naming the cause.
"""

from __future__ import annotations

import math
import sys
from collections import Counter

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from visualization_msgs.msg import MarkerArray

from ship_gnc_common import frames
from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_stack_parameters, wall_clock
from ship_gnc_common.topics import (
    DIAGNOSTICS,
    GUIDANCE_DOCKED,
    GUIDANCE_MARKERS,
    GUIDANCE_REFERENCE,
    GUIDANCE_ROUTE,
    SHIP_POSE,
    SHIP_TWIST,
    STATE_QOS_DEPTH,
)
from ship_guidance.markers import map_and_route_markers
from ship_guidance.mission import build_mission
from ship_guidance.switcher import lookahead_reference, tolerance_schedule


def waypoint_eta(x: float, y: float, yaw: float) -> np.ndarray:
    """An ENU waypoint as Fossen's ``eta`` (NED) for the message conversion."""
    return frames.pose_enu_to_ned(x, y, yaw)


class GuidanceNode(Node):
    """Waypoint guidance over a Voronoi route."""

    def __init__(self) -> None:
        super().__init__("guidance")
        params = declare_stack_parameters(self, "guidance")
        self.mission = build_mission(params, f"parameters of node '{self.get_name()}'")
        self.cfg = self.mission.settings
        self.switcher = self.mission.switcher()
        self.rejected: Counter = Counter()
        self._last_stamp: int | None = None
        self._last_reference: PoseStamped | None = None
        self._last_pose: tuple[float, float, float] | None = None
        self._docked_published: bool | None = None

        qos = QoSProfile(depth=STATE_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.reference_pub = self.create_publisher(PoseStamped, GUIDANCE_REFERENCE, qos)
        self.route_pub = self.create_publisher(Path, GUIDANCE_ROUTE, latched)
        self.markers_pub = self.create_publisher(MarkerArray, GUIDANCE_MARKERS, latched)
        self.docked_pub = self.create_publisher(Bool, GUIDANCE_DOCKED, latched)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, qos)
        self.create_subscription(PoseStamped, SHIP_POSE, self._on_pose, qos)
        self.create_subscription(TwistStamped, SHIP_TWIST, self._on_twist, qos)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=wall_clock())
        self._publish_route()
        self._publish_docked()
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

    def _publish_docked(self) -> None:
        if self._docked_published != self.switcher.docked:
            self.docked_pub.publish(Bool(data=self.switcher.docked))
            self._docked_published = self.switcher.docked
            if self._last_pose is not None:
                self._publish_diagnostics()

    def _reject(self, what: str, reason: str) -> None:
        self.rejected[f"{what}_{reason}"] += 1
        self.get_logger().warning(f"rejected {what} ({reason}); so far {dict(self.rejected)}",
                                  throttle_duration_sec=self.cfg.log_throttle_s)

    def _on_pose(self, msg: PoseStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        if stamp == self._last_stamp and self._last_reference is not None:
            self.reference_pub.publish(self._last_reference)  # a repeated step: same answer
            return
        eta = conv.pose_from_msg(msg)
        if not np.all(np.isfinite(eta)):
            return self._reject("pose", "non_finite")
        if msg.header.frame_id != self.cfg.map_frame:
            return self._reject("pose", "wrong_frame")
        if self._last_stamp is not None and stamp < self._last_stamp:
            return self._reject("pose", "stale")
        x, y, yaw = frames.pose_ned_to_enu(eta)
        if self.switcher.advance(x, y, yaw):
            wp = self.switcher.active_waypoint
            self.get_logger().info(f"t = {stamp / 1e9:.0f} s: waypoint {self.switcher.active} ({wp.kind}) "
                                   f"at ({wp.x_m:.0f}, {wp.y_m:.0f})")
            self._last_pose = (x, y, yaw)
            self._publish_diagnostics()  # on every switch too: the count in a bag is then final
        wp = self.switcher.active_waypoint
        if self.cfg.reference_mode == "lookahead":
            rx, ry, ryaw = lookahead_reference(self.switcher.previous_xy, wp, x, y, self.cfg.lookahead_m)
        else:
            rx, ry, ryaw = wp.x_m, wp.y_m, wp.yaw_rad
        reference = conv.pose_to_msg(waypoint_eta(rx, ry, ryaw), stamp, self.cfg.map_frame)
        self.reference_pub.publish(reference)
        self._last_stamp, self._last_reference, self._last_pose = stamp, reference, (x, y, yaw)

    def _on_twist(self, msg: TwistStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        nu = conv.twist_from_msg(msg)
        if stamp != self._last_stamp or self._last_pose is None:
            return  # the docked state is judged on the pose of the same step
        if not np.all(np.isfinite(nu)):
            return self._reject("twist", "non_finite")
        x, y, yaw = self._last_pose
        self.switcher.check_docked(stamp / 1e9, x, y, yaw, math.hypot(nu[0], nu[1]))
        self._publish_docked()

    def _publish_diagnostics(self) -> None:
        x, y, _ = self._last_pose or (math.nan, math.nan, math.nan)
        values = {"active_index": str(self.switcher.active), "waypoints": str(len(self.switcher.waypoints)),
                  "switches": str(self.switcher.switches), "docked": str(self.switcher.docked).lower(),
                  "distance_to_go_m": f"{self.switcher.distance_to_go(x, y):.1f}",
                  "route_min_clearance_m": f"{self.mission.route.min_clearance_m:.2f}",
                  "rejected": str(sum(self.rejected.values()))}
        values.update({f"rejected_{k}": str(v) for k, v in sorted(self.rejected.items())})
        message = "docked" if self.switcher.docked else "underway"
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: waypoints", DiagnosticStatus.OK, message,
                                                   "ship_guidance", values, self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_guidance guidance_node``."""
    return run_node("guidance", GuidanceNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
