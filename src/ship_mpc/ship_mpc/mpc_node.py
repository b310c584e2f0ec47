"""ROS 2 node: ``navigation/state`` in, ``ship/thrust_cmd`` out, one QP per step.

A thin adapter around :class:`ship_mpc.mpc_step.MpcBlock`, which owns the per-step rules
(repeats, stamps checked at both ends, stale / non-finite / Ts-spacing fallbacks: hold the
last safe command once, then zero, stamped ``t_k`` so the plant can go on; the output
guard).  The command carries the state's stamp ``t_k`` (lockstep).
Diagnostics carry solve time, iterations, status and slack; ``mpc/predicted_path`` shows
the predicted poses in ``map``.
"""

from __future__ import annotations

import sys
import time
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PolygonStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.frames import enu_yaw_to_ned_heading, quaternion_xyzw_to_yaw, wrap_angle
from ship_gnc_common.realtime import own_core, spin_busy_polling
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_live_parameters, wall_clock
from ship_gnc_common.stack_config import resolve_vessel_file
from ship_gnc_common.stamps import clock_reading, finite_diagnostics, future_tolerance_ns, seconds_to_ns
from ship_gnc_common.status_gate import StatusGate, status_signature
from ship_gnc_common.topics import (
    DIAGNOSTICS,
    GUIDANCE_CORRIDOR,
    GUIDANCE_REFERENCE_PATH,
    GUIDANCE_ROUTE,
    GUIDANCE_SPEED_LIMIT,
    MPC_PREDICTED_PATH,
    MPC_THRUST_NEED,
    NAVIGATION_STATE,
    SHIP_THRUST_CMD,
    STATE_QOS_DEPTH,
)
from ship_gnc_model.vessel import load_vessel
from ship_mpc.controller import MpcController
from ship_mpc.mpc_step import MpcAnswer, MpcBlock, Stamped
from ship_mpc.settings import built_controller, mpc_settings, node_settings, thrust_authority

TIMING_WINDOW = 1000  # steps kept for the median / p99 in diagnostics


def predicted_poses_ned(origin: np.ndarray, eta_b: np.ndarray) -> np.ndarray:
    """Vessel-parallel predicted poses back to NED around ``origin = [N, E, psi]``."""
    c, s = np.cos(origin[2]), np.sin(origin[2])
    north = origin[0] + c * eta_b[:, 0] - s * eta_b[:, 1]
    east = origin[1] + s * eta_b[:, 0] + c * eta_b[:, 1]
    psi = np.array([wrap_angle(float(origin[2] + p)) for p in eta_b[:, 2]])
    return np.column_stack([north, east, psi])


class MpcNode(Node):
    """Adapter around :class:`MpcController`."""

    def __init__(self) -> None:
        super().__init__("mpc")
        source = f"parameters of node '{self.get_name()}'"
        params, self.live = declare_live_parameters(self, "mpc", lambda p: self._weights_problem(p, source))
        self.cfg = node_settings(params, source)
        self.vessel = vessel = load_vessel(resolve_vessel_file(self.cfg.vessel))
        settings = mpc_settings(params, vessel, source)
        self.controller = built_controller(vessel, settings, source, "mpc weights, input_rate_max_per_s and horizon")
        self.block = MpcBlock(self.controller, seconds_to_ns(self.cfg.state_max_age_s),
                              future_tolerance_ns(params, source),
                              corridor_max_age_ns=seconds_to_ns(float(params["constraints.corridor_max_age_s"])),
                              authority=thrust_authority(params, vessel, settings),
                              match_exact=str(params["constraints.match"]) == "exact")
        self._path_step_ns = seconds_to_ns(settings.sample_time_s)
        self._berth_psi_ned: float | None = None  # from the last pose of guidance/route
        self._need_stamp = -1
        self._pending: tuple | None = None  # a state waiting for guidance's inputs of its step
        self._discovery_timer = None  # the first state's bounded wait for guidance (guidance_discovery_wait_s)
        self.step_times_s: deque[float] = deque(maxlen=TIMING_WINDOW)
        self.solve_times_s: deque[float] = deque(maxlen=TIMING_WINDOW)
        self._rejected_logged = 0
        self.states_busy_polled = 0
        self.last_answer_s = 0.0  # perf_counter() of the last command: the busy-poll window starts there
        self._path_msg = Path()  # reused: building 20 poses anew costs more than the QP
        self._cmd_msg = conv.wrench_to_msg(np.zeros(3), 0, self.cfg.base_frame)  # reused likewise

        self._clock = self.get_clock()
        qos = QoSProfile(depth=STATE_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.cmd_pub = self.create_publisher(WrenchStamped, SHIP_THRUST_CMD, qos)
        self.path_pub = self.create_publisher(Path, MPC_PREDICTED_PATH, QoSProfile(depth=1))
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, qos)
        self.need_pub = self.create_publisher(WrenchStamped, MPC_THRUST_NEED, qos)
        self._state_sub = self.create_subscription(Float64MultiArray, NAVIGATION_STATE, self._on_state, qos)
        self.create_subscription(PolygonStamped, GUIDANCE_CORRIDOR, self._on_corridor, qos)
        self.create_subscription(TwistStamped, GUIDANCE_SPEED_LIMIT, self._on_speed_limit, qos)
        if settings.reference_mode == "trajectory":
            self.create_subscription(Path, GUIDANCE_REFERENCE_PATH, self._on_reference_path, qos)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(Path, GUIDANCE_ROUTE, self._on_route, latched)
        # no status before the clock runs (status_gate.py): none stamped 0 or before sim time
        self._status_gate = StatusGate(lambda: self.get_clock().now().nanoseconds > 0, hold_until_started=True)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=wall_clock())
        self.get_logger().info(
            f"{settings.formulation}, N = {settings.horizon_steps} at Ts = {settings.sample_time_s} s, "
            f"{settings.terminal_cost} terminal cost, solver {settings.solver}, {self.controller.qp.nz} variables")

    def _weights_problem(self, candidate: dict, source: str) -> str | None:
        """Weights set at run time: refused when this run's preset does not use them, or when
        the controller cannot be built with them (named); None when they can be applied."""
        integral = candidate["formulation"] == "integral_action"
        group = {"scaled": integral and candidate["weights_preset"] == "scaled",
                 "thesis": integral and candidate["weights_preset"] == "thesis", "plain": not integral}
        for name, value in self.live.values.items():
            prefix = name.split(".")[0]
            if candidate[name] != value and not group.get(prefix, True):
                return (f"{name} has no effect in this run (weights_preset {candidate['weights_preset']}, "
                        f"formulation {candidate['formulation']}); both are read once at start-up")
        try:
            trial = MpcController(self.vessel, mpc_settings(candidate, self.vessel, source))
        except Exception as exc:  # noqa: BLE001 - any failure to build refuses the set, with its reason
            return f"the controller cannot be built with these weights: {exc}"
        return self.block.trial_problem(trial)  # tried: one solve on the current state

    def _apply_live_changes(self) -> None:
        """Weights set at run time (checked when set): a controller rebuilt with them takes
        over from the last command."""
        if not self.live.take_changes():
            return
        controller = MpcController(self.vessel, mpc_settings(self.live.values, self.vessel, self.get_name()))
        controller.reset(self.controller.u_prev)
        self.controller = self.block.controller = controller

    def _on_state(self, msg: Float64MultiArray) -> None:
        start = time.perf_counter()
        self._apply_live_changes()
        try:
            nav = conv.nav_state_from_msg(msg)
        except ValueError as exc:
            self.block.reject_malformed(str(exc))
            return self._log_rejections()
        pending, self._pending = self._pending, None
        if pending is not None and pending[0].stamp_ns < nav.stamp_ns:
            self._step(*pending)  # a newer step came: answer the waiting one with what there is
        if not self.block.guidance_expected and self.block.controller.settings.reference_mode == "trajectory":
            # guidance discovered: even the first state waits for its step's reference path
            self.block.guidance_expected = self.count_publishers(GUIDANCE_REFERENCE_PATH) > 0
            if not self.block.guidance_expected and self.block.match_exact and self.block.last_stamp_ns is None \
                    and self._discovery_timer is None and self.cfg.guidance_discovery_wait_s > 0.0:
                # the first state, guidance not discovered yet (discovery runs per process): wait for
                # its path, bounded, so that the first command is the direct run's
                self.block.guidance_expected = True
                self._discovery_timer = self.create_timer(self.cfg.guidance_discovery_wait_s,
                                                          self._guidance_not_found, clock=wall_clock())
        if self.block.waiting(nav.stamp_ns):  # lockstep: guidance's inputs of this step first
            self._pending = (nav, start)
            return
        self._step(nav, start)

    def _guidance_not_found(self) -> None:
        """The first state's wait for guidance is over: without a path publisher it is answered
        with what there is (the set-point), and later states no longer wait for a path."""
        self._discovery_timer.cancel()
        if self.count_publishers(GUIDANCE_REFERENCE_PATH) == 0 and not self.block.has_had("reference_path"):
            self.block.guidance_expected = False
            self.get_logger().warning(f"no guidance/reference_path publisher after "
                                      f"{self.cfg.guidance_discovery_wait_s} s: the first state is answered "
                                      "without a reference path")
            self._release_pending()

    def _release_pending(self) -> None:
        if self._pending is not None and not self.block.waiting(self._pending[0].stamp_ns):
            pending, self._pending = self._pending, None
            self._step(*pending)

    def _step(self, nav, start: float) -> None:
        answer = self.block.step(self.block.inputs(nav, self._berth_psi_ned),
                                 clock_reading(self._clock.now().nanoseconds))
        if answer is None:
            return self._log_rejections()
        # the step's thrust need leaves before its command: guidance gets it in one hop, the next
        # pose only after the plant stepped on the command (two), so in lockstep guidance judges
        # pose k + 1 with need k as the direct run does (before, the need often came after that
        # pose and an abort took effect a step later than in the direct run: test_direct.py)
        need = self.block.last_need
        if need is not None and self.block.last_need_stamp_ns != self._need_stamp and np.all(np.isfinite(need.need)):
            self._need_stamp = self.block.last_need_stamp_ns  # contract 6: base_link at the berth heading
            self.need_pub.publish(conv.wrench_to_msg(need.need, self._need_stamp, self.cfg.base_frame))
        self._answer(answer, start)
        if answer.rejected is not None:
            return self._log_rejections()
        step = answer.step
        if step is None:
            return
        self.solve_times_s.append(step.solve_time_s)
        predicted = self.controller.predicted_eta(step)  # after the command: off the critical path
        if predicted.size:
            poses = predicted_poses_ned(nav.origin_ned, predicted)
            if np.all(np.isfinite(poses)):  # output guard
                self.path_pub.publish(conv.timed_path_to_msg(self._path_msg, poses, nav.stamp_ns, self._path_step_ns,
                                                             self.cfg.map_frame, 1))  # pose j at t_k + (j + 1) Ts
        if step.status != "optimal":
            self.get_logger().warning(f"QP not solved ({step.solver_status}): {step.status} command",
                                      throttle_duration_sec=self.cfg.log_throttle_s)

    def _on_corridor(self, msg: PolygonStamped) -> None:
        """Keep the latest corridor; the block judges its age and shape at the next state."""
        if msg.header.frame_id != self.cfg.map_frame:
            self.block.rejected["corridor_wrong_frame"] += 1
            return self._log_rejections()
        self._offer("corridor", Stamped(conv.stamp_to_ns(msg.header.stamp), conv.polygon_from_msg(msg)))

    def _offer(self, name: str, got: Stamped) -> None:
        """Hand guidance's input to the block (which keeps it for its step or refuses it), then
        answer a state that waited for it."""
        if not self.block.offer(name, got, clock_reading(self._clock.now().nanoseconds)):
            return self._log_rejections()
        self._release_pending()

    def _on_reference_path(self, msg: Path) -> None:
        """Keep the latest reference path; the block judges its age and shape at the next state."""
        if msg.header.frame_id != self.cfg.map_frame:
            self.block.rejected["reference_path_wrong_frame"] += 1
            return self._log_rejections()
        self._offer("reference_path", Stamped(conv.stamp_to_ns(msg.header.stamp), conv.timed_path_from_msg(msg)))

    def _on_speed_limit(self, msg: TwistStamped) -> None:
        if msg.header.frame_id != self.cfg.base_frame:
            self.block.rejected["speed_limit_wrong_frame"] += 1
            return self._log_rejections()
        self._offer("speed_limit", Stamped(conv.stamp_to_ns(msg.header.stamp),
                                           np.array([msg.twist.linear.x, msg.twist.linear.y], dtype=float)))

    def _on_route(self, msg: Path) -> None:
        """The berth heading (the route's last pose) for the thrust need; a route in another
        frame, empty or with a non-finite last heading is rejected and counted."""
        if msg.header.frame_id != self.cfg.map_frame:
            self.block.rejected["route_wrong_frame"] += 1
            return self._log_rejections()
        if not msg.poses:
            self.block.rejected["route_empty"] += 1
            return self._log_rejections()
        q = msg.poses[-1].pose.orientation
        psi = enu_yaw_to_ned_heading(quaternion_xyzw_to_yaw(q.x, q.y, q.z, q.w))
        if not np.isfinite(psi):
            self.block.rejected["route_non_finite"] += 1
            return self._log_rejections()
        self._berth_psi_ned = float(psi)

    def poll_state(self) -> bool:
        """Take and handle one waiting state without the executor (the busy-poll path);
        False when none is waiting."""
        sub = self._state_sub
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return False
        self.states_busy_polled += 1
        self._on_state(taken[0])
        return True

    def _answer(self, answer: MpcAnswer, start: float) -> None:
        """The one place commands leave: the block's guard made ``u`` finite; checked again."""
        u = answer.u if np.all(np.isfinite(answer.u)) else np.zeros(3)
        self.cmd_pub.publish(conv.update_wrench_msg(self._cmd_msg, u, answer.stamp_ns))
        self.last_answer_s = time.perf_counter()
        if not answer.repeat:
            self.step_times_s.append(self.last_answer_s - start)

    def _log_rejections(self) -> None:
        total = sum(self.block.rejected.values())
        if total != self._rejected_logged:
            self._rejected_logged = total
            self.get_logger().warning(f"{self.block.last_problem}; rejected so far {dict(self.block.rejected)}",
                                      throttle_duration_sec=self.cfg.log_throttle_s)

    def _publish_diagnostics(self) -> None:
        """The one place diagnostics leave this node, every number finite."""
        values = self.block.diagnostics()
        values["states_busy_polled"] = str(self.states_busy_polled)
        for name, window in (("step_time", self.step_times_s), ("solve_time", self.solve_times_s)):
            if window:
                times = np.array(window) * 1e3
                values.update({f"{name}_median_ms": f"{np.median(times):.4f}",
                               f"{name}_p99_ms": f"{np.percentile(times, 99):.4f}",
                               f"{name}_max_ms": f"{np.max(times):.4f}"})
        values, _ = finite_diagnostics(values)
        bad = sum(self.block.rejected.values()) or values["fallbacks"] != "0"
        level = DiagnosticStatus.WARN if bad else DiagnosticStatus.OK
        if not self._status_gate.allow(status_signature(level, str(bad), values)):
            return
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: controller", level, "degraded" if bad else "ok",
                                                   "ship_mpc", values, self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_mpc mpc_node``."""
    def spin(node: MpcNode, executor: SingleThreadedExecutor) -> None:
        if node.cfg.executor_cpu_core >= 0:
            try:
                own_core(node.cfg.executor_cpu_core)
            except (ValueError, OSError) as exc:  # e.g. a cpuset without that core
                raise ConfigError(f"parameters of node '{node.get_name()}'", "executor_cpu_core", str(exc)) from None
        spin_busy_polling(executor, executor.context.ok, node.poll_state, lambda: node.last_answer_s,
                          node.cfg.busy_poll_s)

    return run_node("mpc", MpcNode, spin, args=args)


if __name__ == "__main__":
    sys.exit(main())
