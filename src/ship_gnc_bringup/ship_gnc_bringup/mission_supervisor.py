"""ROS 2 node ``mission_supervisor``: ends a launched run with its outcome as exit code.

``docking.launch.py`` starts it beside the graph's nodes.  It judges the run from ground
truth, as ``ship-gnc run`` does (:class:`~ship_gnc_bringup.run_end.RunEnd` over the hull
judge: contact, time limit, docked, the abort hold), watches every node's heartbeat on
``/diagnostics`` (a node that stops answering is a failed node) and the publishers of the
graph's topics (a foreign one is interference), and exits with the code of
``outcome.py``'s table; the launch file stops every node when it exits and returns that
code.  A node process that exits is seen by the launch itself (its ``on_exit``).

Before it exits it waits (bounded) until the recorder has written every ground truth and
mission state it received, so the bag holds the run it judged.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time

import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ship_gnc_bringup.run_end import RunEnd, missed_steps_warning
from ship_gnc_bringup.run_monitor import (
    INTERFERENCE_PERIOD_S,
    RECORDER_FREEZE_S,
    STALE_CONFIRM_S,
    Endpoint,
    InterferenceWatch,
    freeze_limit_s,
    recorder_problem,
    stale_nodes,
    suspicious_publishers,
)
from ship_gnc_common import frames, topics
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.ros_main import TEARDOWN_TIMEOUT_S, install_stop_signal_handlers
from ship_gnc_common.ros_params import wall_clock
from ship_gnc_run.outcome import EXIT_TIME_LIMIT, INTERFERENCE, NODE_FAILED, HullJudge

CHECK_PERIOD_S = 0.02  # wall s between two looks at the run
DRAIN_TIMEOUT_S = 30.0
# every node reports and the first step comes within this (wall s), as ship-gnc run's waits
START_TIMEOUT_S = 120.0  # the longest wait for the recorder after the end (wall s)
MISSION_STATUS = "guidance: mission"
# the graph's own topics (relative: inside the launch's namespace) that a foreign publisher must not share
# (every per-step input a node decides on: a foreign /mpc/thrust_need aborted the mission)
WATCHED_TOPICS = (topics.SHIP_GROUND_TRUTH, topics.GUIDANCE_MISSION_STATE,
                  *(topic for topic, _type in topics.DECISION_INPUTS))


class MissionSupervisor(Node):
    """Judges one launched run; ``result`` holds (outcome, exit code) once it ended and the
    recorder caught up (``done``)."""

    def __init__(self) -> None:
        super().__init__("supervisor")
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ("scenario", ""), ("time_limit_s", 0.0), ("abort_hold_s", 0.0), ("length_m", 0.0), ("beam_m", 0.0),
            ("nodes", ""), ("step_wall_s", 0.0), ("run_info", ""), ("recorder", True), ("map_sha256", ""))}
        source = f"parameters of node '{self.get_fully_qualified_name()}'"
        for name in ("time_limit_s", "abort_hold_s", "length_m", "beam_m"):
            if not float(p[name]) > 0.0:
                raise ConfigError(source, name, "must be > 0 (docking.launch.py sets it)")
        from ship_guidance.mission import check_map_digest
        from ship_guidance.scenario import load_scenario

        loaded = load_scenario(str(p["scenario"]))
        check_map_digest(loaded, str(p["map_sha256"]))  # the judge's land is the one guidance plans on
        harbour = loaded.harbour
        self.run_end = RunEnd(HullJudge.for_map(harbour, float(p["length_m"]), float(p["beam_m"])),
                              float(p["time_limit_s"]), float(p["abort_hold_s"]))
        self.labels = [n for n in str(p["nodes"]).split(",") if n]
        self.recorder = bool(p["recorder"]) and "recorder" in self.labels
        self.run_info = str(p["run_info"])
        self.limit_s = freeze_limit_s(float(p["step_wall_s"]))
        self.lockstep = not float(p["step_wall_s"]) > 0.0  # the launch gives a realtime run its step's wall time
        self.plant_values: dict[str, str] = {}  # the plant's latest status (its missed steps)
        self.ns = self.get_namespace().rstrip("/")
        self.own = {f"{self.ns}/{label}" for label in [*self.labels, "supervisor"]}
        self.truths = self.missions = 0
        self.last_truth_s = 0.0
        self.last_beat: dict[str, float] = {}
        self.stale_since: dict[str, float] = {}
        self.recorded: dict[str, int] = {}
        self.recorder_error: str | None = None
        self.interference = InterferenceWatch()
        self.next_scan = 0.0
        self.started = time.monotonic()
        self.armed_at: float | None = None
        self.first_truth_wall: float | None = None  # when the first step came: the run's wall clock starts
        self.ended: tuple[str, int] | None = None  # the outcome, once known
        self.ended_wall = 0.0
        self.result: tuple[str, int] | None = None  # set once the recorder has caught up too
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(Odometry, topics.SHIP_GROUND_TRUTH, self._on_truth, reliable)
        self.create_subscription(DiagnosticArray, topics.GUIDANCE_MISSION_STATE, self._on_mission, latched)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, reliable)
        self.create_timer(CHECK_PERIOD_S, self._check, clock=wall_clock())
        self.get_logger().info(f"judging the run of {', '.join(self.labels)} (time limit {p['time_limit_s']:.0f} s)")

    # --- inputs ------------------------------------------------------------------------
    def _arm_when_running(self, now: float) -> None:
        """Heartbeat ages count once the graph runs: the first step came and every node has
        reported at least once (guidance plans its route for seconds before its first status)."""
        if self.armed_at is None and self.truths and all(label in self.last_beat for label in self.labels):
            self.armed_at = now
            for label in self.labels:
                self.last_beat[label] = max(self.last_beat[label], now)

    def _on_truth(self, msg: Odometry) -> None:
        self.truths += 1
        if self.first_truth_wall is None:
            self.first_truth_wall = time.monotonic()
        q = msg.pose.pose.orientation
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.last_truth_s = t
        self.run_end.truth(t, msg.pose.pose.position.x, msg.pose.pose.position.y,
                           frames.quaternion_xyzw_to_yaw(q.x, q.y, q.z, q.w))

    def _on_mission(self, msg: DiagnosticArray) -> None:
        self.missions += 1
        for status in msg.status:
            if status.name == MISSION_STATUS:
                values = {kv.key: kv.value for kv in status.values}
                since = values.get("since_s")
                try:
                    since_s = float(since) if since is not None else None
                except ValueError:
                    since_s = None
                self.run_end.mission(status.message, msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                                     since_s, values.get("reason", ""))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        now = time.monotonic()
        for status in msg.status:
            node = status.name.split(":", 1)[0]
            self.last_beat[node] = now
            if node == "plant":
                self.plant_values = {kv.key: kv.value for kv in status.values}
            if node == "recorder":
                for kv in status.values:
                    if kv.key.startswith("recorded "):
                        self.recorded[kv.key.removeprefix("recorded ")] = int(kv.value)
            level = status.level[0] if isinstance(status.level, (bytes, bytearray)) else int(status.level)
            if self.recorder_error is None:
                self.recorder_error = recorder_problem([(status.name, level, status.message)])

    # --- judgement ---------------------------------------------------------------------
    def _check(self) -> None:
        if self.result is not None:
            return
        now = time.monotonic()
        if self.ended is None:
            self.ended = self._find(now)
            if self.ended is not None:
                self.ended_wall = now
                sim = round(self.run_end.ended_at_s) if self.run_end.ended else round(self.last_truth_s)
                connected = self.first_truth_wall or now
                wall = now - connected
                print(f"outcome: {self.ended[0]}; {sim} s simulated in {wall:.1f} s wall "
                      f"(x{sim / max(wall, 1e-9):.0f}), start-up {connected - self.started:.1f} s", flush=True)
        if self.ended is not None and (self._recorder_caught_up() or now - self.ended_wall > DRAIN_TIMEOUT_S):
            self.result = self.ended
            self._warn_of_missed_steps()
            self._write_outcome(self.ended[0])

    def _find(self, now: float) -> tuple[str, int] | None:
        if self.run_end.ended:
            return self.run_end.outcome()
        if self.recorder_error is not None:
            from ship_gnc_run.outcome import EXIT_RECORDER_FAILED, RECORDER_FAILED

            return f"{RECORDER_FAILED}: {self.recorder_error}", EXIT_RECORDER_FAILED
        self._arm_when_running(now)
        if self.armed_at is None and now - self.started > START_TIMEOUT_S:
            from ship_gnc_run.outcome import EXIT_NODE_FAILED

            silent = [label for label in self.labels if label not in self.last_beat] or ["plant (no first step)"]
            return (f"{NODE_FAILED}: {', '.join(silent)} did not start within {START_TIMEOUT_S:.0f} s (no heartbeat)",
                    EXIT_NODE_FAILED)
        if self.armed_at is not None:
            beats = {label: self.last_beat.get(label, self.armed_at) for label in self.labels}
            stale = dict(stale_nodes(beats, now, self.limit_s, {"recorder": max(self.limit_s, RECORDER_FREEZE_S)}))
            self.stale_since = {label: self.stale_since.get(label, now) for label in stale}
            confirmed = [label for label, t in self.stale_since.items() if now - t >= STALE_CONFIRM_S]
            if confirmed:
                from ship_gnc_run.outcome import EXIT_NODE_FAILED

                label = max(confirmed, key=lambda n: stale[n])
                return (f"{NODE_FAILED}: '{label}' stopped answering (no heartbeat for {stale[label]:.1f} s, "
                        f"limit {self.limit_s:.1f} s)", EXIT_NODE_FAILED)
        if now >= self.next_scan:
            self.next_scan = now + INTERFERENCE_PERIOD_S
            reason = self.interference.update(suspicious_publishers(self._graph_publishers(), self.own), now)
            if reason is not None:
                from ship_gnc_run.outcome import EXIT_INTERFERENCE

                return f"{INTERFERENCE}: {reason}", EXIT_INTERFERENCE
        return None

    def _warn_of_missed_steps(self) -> None:
        """Say, as ``ship-gnc run`` does, that a lockstep run whose plant missed a step is not
        the deterministic run (a docking time that differs is explained, not hidden)."""
        warning = missed_steps_warning(self.plant_values, self.last_truth_s) if self.lockstep else None
        if warning is not None:
            print(warning, file=sys.stderr, flush=True)

    def _graph_publishers(self) -> dict[str, list[Endpoint]]:
        names = [f"{self.ns}/{t}" for t in WATCHED_TOPICS] + [topics.CLOCK]
        return {name: [Endpoint(f"{i.node_namespace.rstrip('/')}/{i.node_name}", tuple(i.endpoint_gid))
                       for i in self.get_publishers_info_by_topic(name)] for name in names}

    def _recorder_caught_up(self) -> bool:
        if not self.recorder or self.recorder_error is not None or "recorder" not in self.last_beat:
            return True
        truth = f"{self.ns}/{topics.SHIP_GROUND_TRUTH}"
        missions = f"{self.ns}/{topics.GUIDANCE_MISSION_STATE}"
        return self.recorded.get(truth, 0) >= self.truths and self.recorded.get(missions, 0) >= min(self.missions, 1)

    def _write_outcome(self, outcome: str) -> None:
        """The outcome into the run information beside the bag (what ``ship-gnc run`` writes)."""
        if not self.run_info:
            return
        try:
            with open(self.run_info) as stream:
                info = yaml.safe_load(stream) or {}
            info["outcome"] = outcome
            with open(self.run_info, "w") as stream:
                yaml.safe_dump(info, stream, sort_keys=False)
        except (OSError, yaml.YAMLError) as exc:
            print(f"supervisor: could not write the outcome into {self.run_info}: {exc}", file=sys.stderr)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_gnc_bringup mission_supervisor``: spin until the run
    ended, exit with its code (a stop signal first: the time limit's code, as ``ship-gnc run``
    interrupted).  The stop is ``ros_main``'s: signals only note, the context's shutdown ends
    the spin, and a middleware teardown that hangs is cut short, with the run's code."""
    import signal
    import threading

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    install_stop_signal_handlers()
    rclpy.init(args=args)
    executor = SingleThreadedExecutor()
    node = None
    code = EXIT_TIME_LIMIT
    try:
        node = MissionSupervisor()
        executor.add_node(node)
        while rclpy.ok() and node.result is None:
            executor.spin_once(timeout_sec=0.1)
        if node.result is not None:
            code = node.result[1]
    except ConfigError as exc:
        print(f"supervisor: refusing to start: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():  # a signal during start-up is the requested stop, anything else is an error
            raise
    finally:
        watchdog = threading.Timer(TEARDOWN_TIMEOUT_S, lambda: os._exit(code))
        watchdog.daemon = True
        watchdog.start()
        if node is not None:
            node.destroy_node()
        with contextlib.suppress(RuntimeError):  # the signal handler shut the context down first
            rclpy.try_shutdown()
        for sig in (signal.SIGINT, signal.SIGTERM):  # the launch's stop arriving now must not kill the exit
            signal.signal(sig, signal.SIG_IGN)
    return code


if __name__ == "__main__":
    sys.exit(main())
