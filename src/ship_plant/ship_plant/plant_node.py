"""ROS 2 node around :class:`PlantSimulator`: publishes measurements and /clock, takes thrust.

Two clock modes:

* ``lockstep``: deterministic and as fast as the graph allows.  At each step the plant
  publishes /clock and the measurements stamped ``t_k``, then waits (wall time, at most
  ``lockstep_wait_timeout_s``; for the very first command without limit, while the graph
  connects) for the command stamped ``t_k``, re-publishing the same
  measurement every ``lockstep_republish_period_s`` in case discovery dropped it, and
  only then integrates one step.  Downstream nodes treat a repeated stamp as a repeat.
* ``realtime``: integrates every ``integration_dt_s / real_time_factor`` wall seconds and
  applies the latest valid command (zero-order hold).

In both modes a command is integrated only after :class:`CommandGate` accepted it, and
the thrust drops to zero when no valid command arrived for ``command_timeout_s``.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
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
from ship_gnc_common.ros_params import declare_stack_parameters
from ship_gnc_common.stack_config import resolve_vessel_file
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
from ship_gnc_common.vessel import load_vessel
from ship_plant.command_gate import CommandGate, CommandHold
from ship_plant.model import ShipModel
from ship_plant.settings import PlantSettings, plant_settings
from ship_plant.simulator import Measurement, PlantSimulator

NS = conv.NS_PER_S


class PlantNode(Node):
    """The ship plant simulator node (thin adapter: parameters and messages only)."""

    def __init__(self) -> None:
        super().__init__("plant")
        params = declare_stack_parameters(self, "plant")
        self.cfg: PlantSettings = plant_settings(params, f"parameters of node '{self.get_name()}'")
        vessel = load_vessel(resolve_vessel_file(self.cfg.vessel))
        x0 = np.concatenate([self.cfg.start_eta, np.zeros(6)])
        self.sim = PlantSimulator(ShipModel(vessel, self.cfg.model), self.cfg.integration_dt_s, x0,
                                  self.cfg.disturbances, self.cfg.noise, self.cfg.seed)
        self.step_ns = round(self.cfg.step_period_s * NS)
        self.dt_ns = round(self.cfg.integration_dt_s * NS)
        self.sim_ns = 0
        self.missed_steps = 0
        self.gate = CommandGate(self.cfg.base_frame)
        self.hold = CommandHold(round(self.cfg.command_timeout_s * NS))
        self._step_command_received = False
        self._measurement: Measurement | None = None

        qos = QoSProfile(depth=STATE_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.pose_pub = self.create_publisher(PoseStamped, SHIP_POSE, qos)
        self.twist_pub = self.create_publisher(TwistStamped, SHIP_TWIST, qos)
        self.thrust_pub = self.create_publisher(WrenchStamped, SHIP_THRUST, qos)
        self.truth_pub = self.create_publisher(Odometry, SHIP_GROUND_TRUTH, qos)
        self.clock_pub = self.create_publisher(Clock, CLOCK, QoSProfile(depth=1))
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, qos)
        self.cmd_sub = self.create_subscription(WrenchStamped, SHIP_THRUST_CMD, self._on_command, qos)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics)
        if self.cfg.clock_mode == "realtime":
            self.create_timer(self.cfg.integration_dt_s / self.cfg.real_time_factor, self._realtime_tick)
            self._take_measurement()
            self._publish_measurement()
        self.get_logger().info(
            f"vessel '{vessel.name}', {self.cfg.clock_mode} mode, step {self.cfg.step_period_s} s, "
            f"dt {self.cfg.integration_dt_s} s")

    # --- commands -------------------------------------------------------------------------
    def _on_command(self, msg: WrenchStamped) -> None:
        stamp_ns = conv.stamp_to_ns(msg.header.stamp)
        tau = conv.wrench_from_msg(msg)
        if self.cfg.clock_mode == "lockstep":
            reason = self.gate.check(msg.header.frame_id, stamp_ns, tau, conv.wrench_is_planar(msg),
                                     step_ns=self.sim_ns)
        else:
            reason = self.gate.check(msg.header.frame_id, stamp_ns, tau, conv.wrench_is_planar(msg),
                                     now_ns=self.sim_ns,
                                     max_age_ns=round(self.cfg.command_max_age_s * NS))
        if reason is not None:
            self.get_logger().warning(
                f"rejected thrust command ({reason.value}): frame '{msg.header.frame_id}', stamp "
                f"{stamp_ns / NS:.3f} s at sim time {self.sim_ns / NS:.3f} s; "
                f"rejected so far {dict(self.gate.rejected)}",
                throttle_duration_sec=self.cfg.log_throttle_s)
            return
        self.hold.accept(tau, self.sim_ns)
        self._step_command_received = True

    # --- lockstep -------------------------------------------------------------------------
    def run_lockstep(self, executor: SingleThreadedExecutor) -> None:
        """Step forever: publish t_k, wait for the command stamped t_k, integrate."""
        publishers = {p.topic_name: p for p in (self.pose_pub, self.twist_pub, self.thrust_pub, self.truth_pub)}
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
        republish_s = self.cfg.lockstep_republish_period_s
        while rclpy.ok():
            self._take_measurement()
            self._publish_measurement()
            start = time.monotonic()
            next_republish = start + republish_s
            # Until the first valid command the graph is still connecting (discovery can take
            # seconds): wait as long as it takes, so every run starts from the same step.
            first = self.gate.accepted == 0
            deadline = math.inf if first else start + self.cfg.lockstep_wait_timeout_s
            while rclpy.ok() and not self._step_command_received:
                now = time.monotonic()
                if now >= deadline:
                    break
                if now >= next_republish:
                    self._publish_measurement()
                    next_republish = now + republish_s
                executor.spin_once(timeout_sec=min(deadline, next_republish) - now)
            if not self._step_command_received:
                self.missed_steps += 1
                self.get_logger().warning(
                    f"no valid command for step t = {self.sim_ns / NS:.1f} s within "
                    f"{self.cfg.lockstep_wait_timeout_s} s; holding the last one "
                    f"({self.missed_steps} steps missed)",
                    throttle_duration_sec=self.cfg.log_throttle_s)
            self._advance(self.step_ns)

    # --- realtime -------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        self._advance(self.dt_ns)
        self._publish_clock()
        if self.sim_ns % self.step_ns == 0:
            self._take_measurement()
            self._publish_measurement()

    # --- shared ---------------------------------------------------------------------------
    def _advance(self, duration_ns: int) -> None:
        command = self.hold.current(self.sim_ns)
        self.sim.advance(command, duration_ns / NS)
        self.sim_ns += duration_ns
        self._step_command_received = False

    def _take_measurement(self) -> None:
        self._measurement = self.sim.measure()

    def _publish_clock(self) -> None:
        self.clock_pub.publish(Clock(clock=conv.ns_to_stamp(self.sim_ns)))

    def _publish_measurement(self) -> None:
        m, t = self._measurement, self.sim_ns
        if self.cfg.clock_mode == "lockstep":
            self._publish_clock()
        self.pose_pub.publish(conv.pose_to_msg(m.eta, t, self.cfg.map_frame))
        self.twist_pub.publish(conv.twist_to_msg(m.nu, t, self.cfg.base_frame))
        self.thrust_pub.publish(conv.wrench_to_msg(m.tau, t, self.cfg.base_frame))
        self.truth_pub.publish(
            conv.odometry_to_msg(m.eta_true, m.nu_true, t, self.cfg.map_frame, self.cfg.base_frame))

    def _publish_diagnostics(self) -> None:
        rejected = self.gate.rejected
        level = DiagnosticStatus.OK
        message = "ok"
        if self.hold.timed_out:
            level, message = DiagnosticStatus.WARN, "command timeout: zero thrust"
        elif sum(rejected.values()):
            level, message = DiagnosticStatus.WARN, "thrust commands rejected"
        values = {
            "sim_time_s": f"{self.sim_ns / NS:.3f}",
            "commands_accepted": str(self.gate.accepted),
            "commands_rejected": str(sum(rejected.values())),
            "missed_steps": str(self.missed_steps),
            "command_timed_out": str(self.hold.timed_out).lower(),
        }
        values.update({f"rejected_{r.value}": str(n) for r, n in sorted(rejected.items())})
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: thrust commands", level, message,
                                                   "ship_plant", values,
                                                   self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_plant plant_node``."""
    def spin(node: PlantNode, executor: SingleThreadedExecutor) -> None:
        if node.cfg.clock_mode == "lockstep":
            node.run_lockstep(executor)
        else:
            executor.spin()

    return run_node("plant", PlantNode, spin, args)


if __name__ == "__main__":
    sys.exit(main())
