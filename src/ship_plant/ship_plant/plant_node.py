"""ROS 2 node around :class:`ship_plant.plant_step.PlantBlock`: publishes measurements and
/clock, takes thrust.  The block owns the step bookkeeping (which step is due, command
acceptance, missed steps, the hold and its timeout, the output guard); this node owns only
the wall-clock side of lockstep (waiting, re-publishing) and the messages.

Two clock modes:

* ``lockstep``: deterministic and as fast as the graph allows.  At each step the plant
  publishes /clock and the measurements stamped ``t_k``, then waits (wall time, at most
  ``lockstep_wait_timeout_s`` while this process runs: see ``lockstep_wait.py``; for the very
  first command without limit, while the graph connects) for the command stamped ``t_k``,
  re-publishing the same measurement every ``lockstep_republish_period_s`` in case
  discovery dropped it, and only then integrates one step.  Downstream nodes treat a
  repeated stamp as a repeat.
* ``realtime``: integrates every ``integration_dt_s / real_time_factor`` wall seconds and
  applies the latest valid command (zero-order hold).

In both modes a command is integrated only after :class:`CommandGate` accepted it, and
the thrust drops to zero when no valid command arrived for ``command_timeout_s``.
"""

from __future__ import annotations

import math
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_live_parameters, wall_clock
from ship_gnc_common.stack_config import resolve_vessel_file
from ship_gnc_common.status_gate import StatusGate, status_signature
from ship_gnc_common.topics import (
    CLOCK,
    DIAGNOSTICS,
    SHIP_GROUND_TRUTH,
    SHIP_POSE,
    SHIP_THRUST,
    SHIP_THRUST_CMD,
    SHIP_TWIST,
    STATE_QOS_DEPTH,
)
from ship_gnc_model.dynamics import ShipModel, warm_compiled_rk4
from ship_gnc_model.vessel import load_vessel
from ship_plant.lockstep_wait import wait_for_command
from ship_plant.plant_step import CommandInput, PlantBlock, PlantDiverged
from ship_plant.settings import PlantSettings, plant_settings

NS = conv.NS_PER_S
EXIT_DIVERGED = 4  # the plant's state is no longer finite (the harness names the node)


def _live_check(candidate: dict) -> str | None:
    """Live sets the plant would not apply are refused: the pace exists only in realtime mode."""
    if candidate["clock_mode"] != "realtime":
        return "real_time_factor applies in clock_mode realtime; this plant runs lockstep (as fast as it can)"
    return None


class PlantNode(Node):
    """The ship plant simulator node (thin adapter: parameters and messages only)."""

    def __init__(self) -> None:
        super().__init__("plant")
        params, self.live = declare_live_parameters(self, "plant", _live_check)
        self.cfg: PlantSettings = plant_settings(params, f"parameters of node '{self.get_name()}'")
        vessel = load_vessel(resolve_vessel_file(self.cfg.vessel))
        # numba's RK4 (the same bits as the Python one, tested; the direct simulator's too): the
        # Python sub-steps cost ~2.5 ms of CPU per 10 s step on the lockstep loop's critical path,
        # the compiled ones ~0.06 ms.  Loaded (from its disk cache) here, before the first step.
        self.block = PlantBlock(self.cfg, ShipModel(vessel, self.cfg.model), compiled=True)
        warm_compiled_rk4()

        qos = QoSProfile(depth=STATE_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pose_pub = self.create_publisher(PoseStamped, SHIP_POSE, qos)
        self.twist_pub = self.create_publisher(TwistStamped, SHIP_TWIST, qos)
        self.thrust_pub = self.create_publisher(WrenchStamped, SHIP_THRUST, qos)
        self.truth_pub = self.create_publisher(Odometry, SHIP_GROUND_TRUTH, qos)
        self.clock_pub = self.create_publisher(Clock, CLOCK, QoSProfile(depth=1))
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, qos)
        self.cmd_sub = self.create_subscription(WrenchStamped, SHIP_THRUST_CMD, self._on_command, qos)
        # no status before the clock runs (status_gate.py): none stamped 0 or before sim time
        self._status_gate = StatusGate(lambda: self.block.sim_ns > 0, hold_until_started=True)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=wall_clock())  # heartbeat
        if self.cfg.clock_mode == "realtime":
            self._tick_timer = self.create_timer(self.cfg.integration_dt_s / self.cfg.real_time_factor,
                                                 self._realtime_tick)
            self.block.measure()
            self._publish_measurement()
        self.get_logger().info(
            f"vessel '{vessel.name}', {self.cfg.clock_mode} mode, step {self.cfg.step_period_s} s, "
            f"dt {self.cfg.integration_dt_s} s")

    # --- commands -------------------------------------------------------------------------
    def _on_command(self, msg: WrenchStamped) -> None:
        cmd = CommandInput(conv.stamp_to_ns(msg.header.stamp), msg.header.frame_id, conv.wrench_from_msg(msg),
                           conv.wrench_is_planar(msg))
        reason = self.block.offer_command(cmd)
        if reason is not None:
            self.get_logger().warning(
                f"rejected thrust command ({reason.value}): frame '{msg.header.frame_id}', stamp "
                f"{cmd.stamp_ns / NS:.3f} s at sim time {self.block.sim_ns / NS:.3f} s; "
                f"rejected so far {dict(self.block.gate.rejected)}",
                throttle_duration_sec=self.cfg.log_throttle_s)

    # --- lockstep -------------------------------------------------------------------------
    def run_lockstep(self, executor: SingleThreadedExecutor) -> None:
        """Step forever: publish t_k, wait for the command stamped t_k, integrate."""
        # /clock too: a consumer that must see every step's time from t = 0 waits like one of
        # the measurements (its subscription may be matched after theirs)
        publishers = {p.topic_name: p for p in (self.pose_pub, self.twist_pub, self.thrust_pub, self.truth_pub,
                                                self.clock_pub)}
        wanted = []
        for topic, count in self.cfg.lockstep_wait_for_subscribers:
            if self.resolve_topic_name(topic) not in publishers:
                raise ConfigError(f"parameters of node '{self.get_name()}'", "lockstep_wait_for_subscribers",
                                  f"'{topic}' is not a topic this node publishes ({sorted(publishers)})")
            wanted.append((publishers[self.resolve_topic_name(topic)], count))

        def ready() -> bool:
            commander = not self.cfg.lockstep_wait_for_commander or self.count_publishers(self.cmd_sub.topic_name) > 0
            return commander and all(pub.get_subscription_count() >= count for pub, count in wanted)

        while rclpy.ok() and not ready():
            self.get_logger().info("waiting for a thrust command publisher and the subscribers of "
                                   f"{list(self.cfg.lockstep_wait_for_subscribers)}",
                                   throttle_duration_sec=self.cfg.log_throttle_s)
            executor.spin_once(timeout_sec=0.05)
        while rclpy.ok():
            self.block.measure()
            self._publish_measurement()
            # Until the first valid command the graph is still connecting (discovery can take
            # seconds): wait as long as it takes, so every run starts from the same step.
            first = self.block.first_command_pending
            wait_for_command(lambda: self.block.command_received, lambda s: executor.spin_once(timeout_sec=s),
                             self._publish_measurement, rclpy.ok,
                             math.inf if first else self.cfg.lockstep_wait_timeout_s,
                             self.cfg.lockstep_republish_period_s)
            if not self.block.command_received:
                self.get_logger().warning(
                    f"no valid command for step t = {self.block.sim_ns / NS:.1f} s within "
                    f"{self.cfg.lockstep_wait_timeout_s} s; holding the last one "
                    f"({self.block.missed_steps + 1} steps missed)",
                    throttle_duration_sec=self.cfg.log_throttle_s)
            self.block.finish_step()

    # --- realtime -------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        if "real_time_factor" in self.live.take_changes():  # a live set: pace the next ticks by it
            self._tick_timer.timer_period_ns = self.cfg.integration_dt_s / self.live.values["real_time_factor"] * 1e9
        out = self.block.tick()
        self._publish_clock()
        if out is not None:
            self._publish_measurement()

    # --- shared ---------------------------------------------------------------------------
    def _publish_clock(self) -> None:
        self.clock_pub.publish(Clock(clock=conv.ns_to_stamp(self.block.sim_ns)))

    def _publish_measurement(self) -> None:
        """The one place measurements leave: PlantBlock.measure() refused non-finite ones."""
        out = self.block.output
        m, t = out.measurement, out.stamp_ns
        if self.cfg.clock_mode == "lockstep":
            self._publish_clock()
        self.pose_pub.publish(conv.pose_to_msg(m.eta, t, self.cfg.map_frame))
        self.twist_pub.publish(conv.twist_to_msg(m.nu, t, self.cfg.base_frame))
        self.thrust_pub.publish(conv.wrench_to_msg(m.tau, t, self.cfg.base_frame))
        self.truth_pub.publish(
            conv.odometry_to_msg(m.eta_true, m.nu_true, t, self.cfg.map_frame, self.cfg.base_frame))

    def _publish_diagnostics(self) -> None:
        message, values = self.block.diagnostics()
        level = DiagnosticStatus.OK if message == "ok" else DiagnosticStatus.WARN
        if not self._status_gate.allow(status_signature(level, message, values)):
            return
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: thrust commands", level, message,
                                                   "ship_plant", values, conv.ns_to_stamp(self.block.sim_ns)))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_plant plant_node``."""
    def spin(node: PlantNode, executor: SingleThreadedExecutor) -> None:
        try:
            if node.cfg.clock_mode == "lockstep":
                node.run_lockstep(executor)
            else:
                executor.spin()
        except PlantDiverged as exc:  # the output guard: nothing non-finite is published
            print(f"plant: stopping: {exc}", file=sys.stderr, flush=True)
            raise SystemExit(EXIT_DIVERGED) from None

    return run_node("plant", PlantNode, spin, args)


if __name__ == "__main__":
    sys.exit(main())
