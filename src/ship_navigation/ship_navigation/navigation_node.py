"""ROS 2 node: plant measurements (+ guidance reference) -> the MPC's state (thesis 3.4).

For each step ``t_k`` it waits for ``ship/pose``, ``ship/twist`` and ``ship/thrust`` stamped
``t_k`` (and, in ``reference.mode: topic`` with ``match: exact``, ``guidance/reference``
stamped ``t_k``), optionally filters pose and velocity with :class:`ShipEkf`, builds the
augmented state with :class:`StateGenerator` and publishes ``navigation/state`` and
``navigation/odom`` stamped ``t_k``.  A repeated stamp is answered with the same output.
Non-finite values, wrong frames and stamps older than the last processed step are
rejected and counted, never used.
"""

from __future__ import annotations

import sys
from collections import Counter

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.nav_state import NavState
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_stack_parameters, wall_clock
from ship_gnc_common.stack_config import resolve_vessel_file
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
from ship_gnc_common.vessel import load_vessel
from ship_navigation.estimator import ShipEkf
from ship_navigation.settings import NavigationSettings, navigation_settings
from ship_navigation.state_generator import StateGenerator, reference_in_vessel_frame

PENDING_LIMIT = 64  # steps kept while waiting for their other messages (memory bound)


class NavigationNode(Node):
    """Frame transform, state generation and (optional) estimation."""

    def __init__(self) -> None:
        super().__init__("navigation")
        params = declare_stack_parameters(self, "navigation")
        self.cfg: NavigationSettings = navigation_settings(params, f"parameters of node '{self.get_name()}'")
        vessel = load_vessel(resolve_vessel_file(self.cfg.vessel))
        self.generator = StateGenerator()
        self.ekf = ShipEkf(vessel, self.cfg.estimator) if self.cfg.estimator_enabled else None
        self.rejected: Counter = Counter()
        self.steps = 0
        self._pending: dict[int, dict[str, np.ndarray]] = {}
        self._references: dict[int, np.ndarray] = {}
        self._last_stamp: int | None = None
        self._last_out: tuple[Float64MultiArray, Odometry] | None = None

        qos = QoSProfile(depth=STATE_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.state_pub = self.create_publisher(Float64MultiArray, NAVIGATION_STATE, qos)
        self.odom_pub = self.create_publisher(Odometry, NAVIGATION_ODOM, qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, qos)
        self.create_subscription(PoseStamped, SHIP_POSE, self._on_pose, qos)
        self.create_subscription(TwistStamped, SHIP_TWIST, self._on_twist, qos)
        self.create_subscription(WrenchStamped, SHIP_THRUST, self._on_thrust, qos)
        if self.cfg.reference_mode == "topic":
            self.create_subscription(PoseStamped, GUIDANCE_REFERENCE, self._on_reference, qos)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=wall_clock())
        self.get_logger().info(f"reference {self.cfg.reference_mode}/{self.cfg.reference_match}, "
                               f"estimator {'on' if self.ekf else 'off'}")

    # --- inputs ---------------------------------------------------------------------------
    def _reject(self, what: str, reason: str, stamp_ns: int) -> None:
        self.rejected[f"{what}_{reason}"] += 1
        self.get_logger().warning(f"rejected {what} ({reason}) stamped {stamp_ns / 1e9:.3f} s; "
                                  f"rejected so far {dict(self.rejected)}",
                                  throttle_duration_sec=self.cfg.log_throttle_s)

    def _accept(self, what: str, frame_id: str, expected_frame: str, stamp_ns: int, values: np.ndarray) -> bool:
        if not np.all(np.isfinite(values)):
            self._reject(what, "non_finite", stamp_ns)
        elif frame_id != expected_frame:
            self._reject(what, "wrong_frame", stamp_ns)
        elif self._last_stamp is not None and stamp_ns < self._last_stamp:
            self._reject(what, "stale", stamp_ns)
        else:
            return True
        return False

    def _on_pose(self, msg: PoseStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        if stamp == self._last_stamp and self._last_out is not None:
            self.state_pub.publish(self._last_out[0])  # the plant re-sent an unanswered step
            self.odom_pub.publish(self._last_out[1])
            return
        if self._accept("pose", msg.header.frame_id, self.cfg.map_frame, stamp, conv.pose_from_msg(msg)):
            self._store(stamp, "eta", conv.pose_from_msg(msg))

    def _on_twist(self, msg: TwistStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        if stamp == self._last_stamp:
            return
        nu = conv.twist_from_msg(msg)
        if self._accept("twist", msg.header.frame_id, self.cfg.base_frame, stamp, nu):
            self._store(stamp, "nu", nu)

    def _on_thrust(self, msg: WrenchStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        if stamp == self._last_stamp:
            return
        tau = conv.wrench_from_msg(msg)
        if self._accept("thrust", msg.header.frame_id, self.cfg.base_frame, stamp, tau):
            self._store(stamp, "tau", tau)

    def _on_reference(self, msg: PoseStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        eta_ref = conv.pose_from_msg(msg)
        if self._accept("reference", msg.header.frame_id, self.cfg.map_frame, stamp, eta_ref):
            self._references[stamp] = eta_ref
            while len(self._references) > PENDING_LIMIT:
                del self._references[min(self._references)]
            self._try_process()

    def _store(self, stamp: int, key: str, value: np.ndarray) -> None:
        self._pending.setdefault(stamp, {})[key] = value
        while len(self._pending) > PENDING_LIMIT:
            del self._pending[min(self._pending)]
        self._try_process()

    def _reference_for(self, stamp: int) -> np.ndarray | None:
        if self.cfg.reference_mode == "fixed":
            return self.cfg.fixed_reference_ned
        if self.cfg.reference_match == "exact":
            return self._references.get(stamp)
        older = [s for s in self._references if s <= stamp]
        return self._references[max(older)] if older else None

    # --- processing -----------------------------------------------------------------------
    def _try_process(self) -> None:
        for stamp in sorted(self._pending):
            sample = self._pending[stamp]
            eta_ref = self._reference_for(stamp)
            if len(sample) < 3 or eta_ref is None:
                continue
            self._process(stamp, sample["eta"], sample["nu"], sample["tau"], eta_ref)
            for old in [s for s in self._pending if s <= stamp]:
                del self._pending[old]
            for old in [s for s in self._references if s < stamp]:
                del self._references[old]
            return

    def _process(self, stamp: int, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray, eta_ref: np.ndarray) -> None:
        if self.ekf is not None:
            eta, nu = self.ekf.update(stamp, eta, nu, tau)
        state = self.generator.update(stamp, eta, nu, tau)
        ref_b = reference_in_vessel_frame(eta_ref, eta)
        state_msg = conv.nav_state_to_msg(NavState(state, ref_b, eta, stamp))
        odom = conv.odometry_to_msg(eta, nu, stamp, self.cfg.map_frame, self.cfg.base_frame)
        self.state_pub.publish(state_msg)
        self.odom_pub.publish(odom)
        self._last_stamp, self._last_out = stamp, (state_msg, odom)
        self.steps += 1

    def _publish_diagnostics(self) -> None:
        rejected = sum(self.rejected.values())
        values = {"steps": str(self.steps), "rejected": str(rejected),
                  "estimator": "on" if self.ekf else "off", "waiting_steps": str(len(self._pending))}
        values.update({f"rejected_{k}": str(v) for k, v in sorted(self.rejected.items())})
        if self.ekf is not None:
            b = self.ekf.bias
            values.update({"bias_north_n": f"{b[0]:.1f}", "bias_east_n": f"{b[1]:.1f}",
                           "bias_moment_nm": f"{b[2]:.1f}"})
        level = DiagnosticStatus.WARN if rejected else DiagnosticStatus.OK
        message = "inputs rejected" if rejected else "ok"
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: state generator", level, message,
                                                   "ship_navigation", values, self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_navigation navigation_node``."""
    return run_node("navigation", NavigationNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
