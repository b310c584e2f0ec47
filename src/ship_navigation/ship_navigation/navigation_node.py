"""ROS 2 node: plant measurements (+ guidance reference) -> the MPC's state (thesis 3.4).

A thin adapter around :class:`ship_navigation.navigation_step.NavigationBlock`, which owns
the stamp synchroniser, the optional EKF, the state generator and every per-step rule
(repeats, stamps checked at both ends, non-finite and wrong-frame inputs, the output
guard).  Each completed step goes out as ``navigation/state`` and ``navigation/odom``
stamped ``t_k``.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_stack_parameters, wall_clock
from ship_gnc_common.stack_config import resolve_vessel_file
from ship_gnc_common.stamps import clock_reading, future_tolerance_ns
from ship_gnc_common.status_gate import StatusGate, status_signature
from ship_gnc_common.topics import (
    DIAGNOSTICS,
    GUIDANCE_REFERENCE,
    NAVIGATION_ODOM,
    NAVIGATION_STATE,
    SHIP_POSE,
    SHIP_THRUST,
    SHIP_TWIST,
    STATE_QOS_DEPTH,
)
from ship_gnc_model.vessel import load_vessel
from ship_navigation.estimator import ShipEkf
from ship_navigation.navigation_step import NavigationBlock, NavigationOutput, StampedInput, thrust_bound
from ship_navigation.settings import NavigationSettings, navigation_settings


class NavigationNode(Node):
    """Frame transform, state generation and (optional) estimation."""

    def __init__(self) -> None:
        super().__init__("navigation")
        params = declare_stack_parameters(self, "navigation")
        source = f"parameters of node '{self.get_name()}'"
        self.cfg: NavigationSettings = navigation_settings(params, source)
        vessel = load_vessel(resolve_vessel_file(self.cfg.vessel))
        ekf = ShipEkf(vessel, self.cfg.estimator) if self.cfg.estimator_enabled else None
        self.block = NavigationBlock(self.cfg, ekf, future_tolerance_ns(params, source),
                                     thrust_bound(vessel.thrusters.min_force, vessel.thrusters.max_force))
        self._rejected_logged = 0
        self._last_msgs: tuple[int, Float64MultiArray, Odometry] | None = None

        qos = QoSProfile(depth=STATE_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.state_pub = self.create_publisher(Float64MultiArray, NAVIGATION_STATE, qos)
        self.odom_pub = self.create_publisher(Odometry, NAVIGATION_ODOM, qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, qos)
        self.create_subscription(PoseStamped, SHIP_POSE, self._on_pose, qos)
        self.create_subscription(TwistStamped, SHIP_TWIST, self._on_twist, qos)
        self.create_subscription(WrenchStamped, SHIP_THRUST, self._on_thrust, qos)
        if self.cfg.reference_mode == "topic":
            self.create_subscription(PoseStamped, GUIDANCE_REFERENCE, self._on_reference, qos)
        # no status before the clock runs (status_gate.py): none stamped 0 or before sim time
        self._status_gate = StatusGate(lambda: self.get_clock().now().nanoseconds > 0, hold_until_started=True)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=wall_clock())
        self.get_logger().info(f"reference {self.cfg.reference_mode}/{self.cfg.reference_match}, "
                               f"estimator {'on' if ekf else 'off'}")

    def _now(self) -> int | None:
        return clock_reading(self.get_clock().now().nanoseconds)

    def _on_pose(self, msg: PoseStamped) -> None:
        m = StampedInput(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id, conv.pose_from_msg(msg))
        self._publish(self.block.on_pose(m, self._now()))

    def _on_twist(self, msg: TwistStamped) -> None:
        m = StampedInput(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id, conv.twist_from_msg(msg))
        self._publish(self.block.on_twist(m, self._now()))

    def _on_thrust(self, msg: WrenchStamped) -> None:
        m = StampedInput(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id, conv.wrench_from_msg(msg))
        self._publish(self.block.on_thrust(m, self._now()))

    def _on_reference(self, msg: PoseStamped) -> None:
        m = StampedInput(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id, conv.pose_from_msg(msg))
        self._publish(self.block.on_reference(m, self._now()))

    def _publish(self, out: NavigationOutput | None) -> None:
        """The one place states leave this node (the block's guard made them finite)."""
        total = sum(self.block.rejected.values())
        if total != self._rejected_logged:
            self._rejected_logged = total
            self.get_logger().warning(f"rejected inputs so far {dict(self.block.rejected)}",
                                      throttle_duration_sec=self.cfg.log_throttle_s)
        if out is None:
            return
        if out.repeat and self._last_msgs is not None and self._last_msgs[0] == out.stamp_ns:
            state_msg, odom = self._last_msgs[1], self._last_msgs[2]
        else:
            state_msg = conv.nav_state_to_msg(out.nav)
            odom = conv.odometry_to_msg(out.eta, out.nu, out.stamp_ns, self.cfg.map_frame, self.cfg.base_frame)
            self._last_msgs = (out.stamp_ns, state_msg, odom)
        self.state_pub.publish(state_msg)
        self.odom_pub.publish(odom)

    def _publish_diagnostics(self) -> None:
        """The one place diagnostics leave this node, every number finite."""
        values = self.block.diagnostics()
        rejected = sum(self.block.rejected.values())
        level = DiagnosticStatus.WARN if rejected else DiagnosticStatus.OK
        message = "inputs rejected" if rejected else "ok"
        if not self._status_gate.allow(status_signature(level, message, values)):
            return
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: state generator", level, message,
                                                   "ship_navigation", values, self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_navigation navigation_node``."""
    return run_node("navigation", NavigationNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
