"""``ship-gnc``: run a docking scenario as a graph of processes, report, recover, replay.

    ship-gnc run SCENARIO [--out DIR] [--real-time [FACTOR]] [--low-latency] [--direct] [--domain-id N]
                          [--live [PORT]] [--wait-for-recorder NODE]
                                                               exit 0 only when docked
    ship-gnc report BAG [--json FILE] [--figures DIR] [--namespace NS]
    ship-gnc recover BAG_OR_MCAP --out DIR                     rebuild a killed recorder's bag
    ship-gnc replay BAG [--rate FACTOR] [--namespace NS]       republish with original timing

Everything that can be checked is checked before any node starts: the scenario and map
(every key and feature), the vessel, the route (start and berth in free water, berth
reachable).  Errors are one line naming the cause; no traceback reaches the user.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ship_gnc_bag.bag_read import BagError
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.ros_conversions import latest_status_values
from ship_gnc_run.outcome import (
    EXIT_BAD_INPUT,
    EXIT_NODE_FAILED,
    EXIT_RECORDER_FAILED,
    EXIT_TIME_LIMIT,
    NODE_FAILED,
    RECORDER_FAILED,
    TIME_LIMIT,
)
from ship_gnc_sim import sweep_cli

EXIT_NOT_DOCKED = EXIT_TIME_LIMIT  # an interrupted run ends like one that ran out of time
# --low-latency: the MPC's busy-poll window, above what a lockstep step takes in wall time from
# its command to the next state (with 0.02 s no state was polled even at load 3; measured 44 ms
# median at load 12 with the plant's compiled RK4, 60 ms before it: docs/lockstep.md), so the
# MPC never sleeps between steps while the run goes on
LOW_LATENCY_POLL_S = 0.1
# lockstep: recorder and MPC report at this wall period instead of their configured one, so
# the end of a run (a few wall seconds long) waits only this long for their last counts
LOCKSTEP_STATUS_PERIOD_S = 0.1
# after a runtime fault: the outcome is known, stop every node at once.  A node stops within
# ~0.5 s of SIGINT (the stop waits on the exits, not on these times); SIGTERM after 1.5 s only
# reaches one still starting up (ros_main's handlers take it as the same stop), and SIGKILL
# comes only after the node's own teardown watchdog (ros_main.TEARDOWN_TIMEOUT_S, 5 s) would
# have ended it: on a loaded machine a clean but slow stop exits 0 and the recorder finalises
# its bag, instead of both dying by SIGKILL two seconds in
FAILURE_STOP_SIGINT_S = 1.5
FAILURE_STOP_SIGTERM_S = 5.5
# a run on a domain the user chose listens this long (wall s) before its nodes start: Fast
# DDS's default participant announcement period (leaseDuration_announcementperiod, 3 s), so
# a graph already there has announced itself at least once even if it answered us late
SHARED_DOMAIN_LISTEN_S = 3.0
# the outcome's words when the MPC's fallback answered step after step (_check_mpc_fallbacks)
FALLBACK_STREAK_WORDS = "answered its fallback"


class Terminated(KeyboardInterrupt):
    """SIGTERM to ``ship-gnc run``: raised in the main thread as Ctrl-C's KeyboardInterrupt is,
    so a supervisor's stop (``kill``, systemd, a CI timeout) takes the same path as Ctrl-C:
    every node stopped cleanly, the bag finalised, exit 1 (an interrupted run)."""


def _raise_terminated(signum: int, _frame: object) -> None:
    raise Terminated(signal.Signals(signum).name)


def interrupted_by(exc: KeyboardInterrupt) -> str:
    """``SIGTERM`` or ``SIGINT``: which stop signal ``exc`` stands for."""
    return "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"


def _config_file() -> Path:
    from ship_gnc_common.stack_config import default_stack_file

    return default_stack_file()


def cmd_run(args: argparse.Namespace) -> int:
    """Plan, start the graph, run to docked / collision / time limit, stop, report."""
    # SIGTERM's default action would end this process at once and leave the nodes (each in a
    # session of its own, so a terminal's Ctrl-C reaches only this process) running
    if threading.current_thread() is threading.main_thread():  # (signal handlers live in the main thread)
        signal.signal(signal.SIGTERM, _raise_terminated)
    if getattr(args, "wait_for_recorder", None) and (args.real_time is not None or args.direct):
        raise ConfigError("ship-gnc run", "--wait-for-recorder", "lockstep graph runs only: in real time the plant "
                          "paces the wall clock from its start; --direct has no graph")
    if args.direct:
        if getattr(args, "live", None) is not None:
            raise ConfigError("ship-gnc run", "--live", "serves a graph's topics; --direct runs without a graph")
        return cmd_run_direct(args)
    run = _GraphRun.prepare(args)  # every check and file before any process starts
    graph = _lease_graph(args, run.run_dir)
    with graph:
        run.on(graph)
    return run.report()


def _low_latency_cores(args: argparse.Namespace) -> tuple[int | None, tuple[int, ...]]:
    """--low-latency: the core of the MPC's control thread and the cores for everything else
    (``(None, ())`` without it: no placement)."""
    if not args.low_latency:
        return None, ()
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        raise ConfigError("--low-latency", "cores", f"needs two cores, this process may use {cores}")
    return cores[-1], tuple(cores[:-1])


def _open_run_dir(args: argparse.Namespace, mission) -> tuple[Path, dict]:
    """The run's directory (refused if a bag is already there) with its run information
    written, and that information ("outcome": "running" until the run ends)."""
    from ship_gnc_bag.report import RUN_INFO
    from ship_gnc_bringup.run_monitor import safe_write_text
    from ship_gnc_common.stack_config import resolve_scenario_file

    scenario, vessel = mission.scenario, mission.vessel
    stamp = datetime.datetime.now().strftime("%Y%m%d_%H%M%S")
    run_dir = Path(args.out) if args.out else Path("runs") / f"{scenario.name}_{stamp}"
    bag_dir = run_dir / "bag"
    if bag_dir.exists() and any(bag_dir.iterdir()):
        raise ConfigError(str(bag_dir), "--out", "a bag is already there; choose another --out")
    run_dir.mkdir(parents=True, exist_ok=True)
    info = {"scenario": scenario.name, "scenario_file": str(resolve_scenario_file(args.scenario)),
            "vessel": vessel.name, "length_m": vessel.length_m, "beam_m": vessel.beam_m,
            "thrust_max": [float(v) for v in vessel.thrusters.max_force],
            "berth": [float(v) for v in scenario.berth], "outcome": "running",
            "docked_position_m": mission.settings.docking.position_m,
            "docked_heading_deg": math.degrees(mission.settings.docking.heading_rad)}
    safe_write_text(run_dir / RUN_INFO, yaml.safe_dump(info, sort_keys=False), "the run information")
    return run_dir, info


def _node_overrides(args: argparse.Namespace, stack, bag_dir: Path, own_core: int | None) -> dict[str, dict]:
    """Each node's parameter overrides for this run (node name -> overrides): the scenario's,
    the clock mode's, the heartbeat's and --low-latency's."""
    from ship_gnc_bringup.run_monitor import heartbeat_overrides

    realtime = args.real_time is not None
    # the recorder and this command's own probe: the run starts once both listen
    listeners = 2 + len(getattr(args, "wait_for_recorder", None) or ())  # and each --wait-for-recorder
    plant = {**stack.plant_overrides, "lockstep_wait_for_subscribers": f"ship/ground_truth:{listeners}"}
    if realtime:
        plant.update({"clock_mode": "realtime", "real_time_factor": float(args.real_time)})
    overrides = {"plant": plant, "guidance": dict(stack.guidance_overrides),
                 "navigation": dict(stack.navigation_overrides), "mpc": dict(stack.mpc_overrides),
                 "recorder": {"bag_directory": str(bag_dir)}}
    for node in ("plant", "guidance", "navigation", "mpc", "recorder"):  # diagnostics are the heartbeat
        overrides[node].update(heartbeat_overrides())
    if not realtime:
        for node in ("mpc", "recorder"):
            overrides[node]["diagnostics_period_s"] = LOCKSTEP_STATUS_PERIOD_S
    if own_core is not None:
        overrides["mpc"].update({"executor_cpu_core": own_core, "busy_poll_s": LOW_LATENCY_POLL_S})
    return overrides


def _lease_graph(args: argparse.Namespace, run_dir: Path):
    """The run's :class:`~ship_gnc_bringup.harness.Graph` on its own domain (or --domain-id)."""
    from ship_gnc_bringup.harness import Graph, HarnessError

    try:
        return Graph(log_dir=run_dir / "logs", domain_id=args.domain_id)
    except HarnessError as exc:  # that domain is leased by another graph on this machine
        raise ConfigError("ship-gnc run", "--domain-id", str(exc)) from None


@dataclass
class _GraphRun:
    """One ``ship-gnc run`` on the graph: what it was started with, what its probe recorded
    and how it ended.  :meth:`prepare` checks and writes everything before any process starts,
    :meth:`on` starts the nodes, watches the run and stops them, :meth:`report` says the
    outcome and writes the report; the exit code is the outcome's."""

    args: argparse.Namespace
    stack: Any  # ship_gnc_run.stack.StackParameters
    params: Path  # the stack parameter file every node gets
    run_dir: Path
    info: dict
    overrides: dict[str, dict]
    rest: tuple[int, ...]  # with --low-latency: the cores for all but the MPC's control thread
    step_wall_s: float  # wall seconds a step is due in (realtime), 0 in lockstep (as fast as the graph)
    run_end: Any  # ship_gnc_bringup.run_end.RunEnd: a contact, the time limit, docked or the abort hold
    started: float
    connected: float
    run_wall: float
    truth: Any = None  # the probe's recordings (harness.Recorder), live once the graph is up
    mission_states: Any = None
    diags: Any = None
    outcome: str = "time limit"
    code: int = EXIT_NOT_DOCKED
    failure: Exception | None = None  # the RunStopped that ended the run early, if one did
    interrupted: str | None = None  # SIGINT or SIGTERM, when a stop signal ended the run
    monitor: Any = None  # ship_gnc_bringup.run_monitor.RunMonitor, made as the graph starts
    report_codes: dict = field(default_factory=dict)

    @property
    def realtime(self) -> bool:
        return self.args.real_time is not None

    @property
    def bag_dir(self) -> Path:
        return self.run_dir / "bag"

    @classmethod
    def prepare(cls, args: argparse.Namespace) -> _GraphRun:
        """Plan and check every file and node setting, open the run directory, say what will
        run and build every node's overrides; no process started yet."""
        from ship_gnc_bringup.harness import Recorder
        from ship_gnc_bringup.run_end import RunEnd
        from ship_gnc_common.stack_config import node_defaults
        from ship_gnc_run.outcome import BerthCheck, HullJudge
        from ship_gnc_run.stack import check_run_inputs, stack_warnings
        from ship_guidance.safety import safety_settings

        params = _config_file()
        realtime = args.real_time is not None
        stack = check_run_inputs(args.scenario, realtime=realtime)  # plans, checks every file and node setting
        mission = stack.mission
        abort_hold_s = safety_settings(stack.guidance, str(mission.scenario.source), mission.scenario).abort_hold_s
        scenario, vessel, route = mission.scenario, mission.vessel, mission.route
        own_core, rest = _low_latency_cores(args)
        run_dir, info = _open_run_dir(args, mission)
        print(f"scenario '{scenario.name}': {len(route.waypoints)} waypoints, {route.length_m:.0f} m from the start, "
              f"hull clearance of the route {route.hull_clearance_m:.1f} m "
              f"(approach {route.approach_hull_clearance_m:.1f} m), "
              f"time limit {mission.time_limit_s:.0f} s; bag {run_dir / 'bag'}")
        print(scenario.harbour.summary())  # every feature of the map counted, what was ignored listed
        for warning in stack_warnings(stack):
            print(f"warning: {warning}")
        overrides = _node_overrides(args, stack, run_dir / "bag", own_core)
        started = time.monotonic()
        recorder = Recorder()  # replaced by the live recordings once the graph is up
        run_end = RunEnd(HullJudge.for_map(scenario.harbour, vessel.length_m, vessel.beam_m), mission.time_limit_s,
                         abort_hold_s, berth=BerthCheck.for_mission(mission))
        step_s = float({**node_defaults("plant"), **overrides["plant"]}["step_period_s"])
        step_wall_s = step_s / float(args.real_time) if realtime else 0.0  # lockstep: as fast as the graph
        if args.low_latency:
            os.sched_setaffinity(0, rest)  # this command's probe too
        return cls(args, stack, params, run_dir, info, overrides, rest, step_wall_s, run_end, started,
                   connected=started, run_wall=started, truth=recorder, mission_states=recorder, diags=recorder)

    def on(self, graph) -> None:
        """Start the nodes on ``graph``, watch the run to its end (or a failure), stop them."""
        from ship_gnc_bringup.harness import HarnessError, NodeDied, StopTimeouts
        from ship_gnc_bringup.run_monitor import RunStopped

        try:
            self._start(graph)
            self._watch(graph)
        except RunStopped as exc:  # a node died or froze, the recorder failed, interference
            self.failure, self.outcome, self.code = exc, exc.outcome, exc.exit_code
            self.run_wall = time.monotonic() - self.started
            sim_end = self.truth.messages[-1].header.stamp.sec if self.truth.messages else 0
            print(f"outcome: {self.outcome}; {sim_end} s simulated in {self.run_wall:.1f} s wall", flush=True)
            if exc.details:
                print(exc.details, file=sys.stderr)
            # stop at once; the orderly stop below then finds nothing left to wait for
            graph.stop(StopTimeouts(sigint_s=FAILURE_STOP_SIGINT_S, sigterm_s=FAILURE_STOP_SIGTERM_S))
        except NodeDied as exc:  # a death the monitor let pass (wait_until asks it first; kept as a guard)
            self.outcome, self.code = _died_outcome(graph, f"{NODE_FAILED}: {exc.description}")
            self.run_wall = time.monotonic() - self.started
            if exc.tail:
                print(exc.tail, file=sys.stderr)
        except HarnessError as exc:
            self.outcome, self.code = _died_outcome(graph, f"{NODE_FAILED}: harness: {exc}")
            self.run_wall = time.monotonic() - self.started
        except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM (Terminated): an interrupted run
            self.interrupted = interrupted_by(exc)
            self.outcome, self.code = TIME_LIMIT, EXIT_NOT_DOCKED  # named "(interrupted by ...)"
            self.run_wall = time.monotonic() - self.connected
            print(f"interrupted by {self.interrupted}: stopping every node", flush=True)
        finally:
            with _stop_signals_deferred() as noted:  # the stop is bounded (SIGKILL last): a signal waits
                self._stop(graph)
            if noted and self.interrupted is None:  # a stop signal after the run's own end: no report
                raise Terminated("SIGTERM") if noted[0] == signal.SIGTERM else KeyboardInterrupt()

    def _start(self, graph) -> None:
        """This run's probes first, then the five nodes; returns once the recorder takes every
        topic, guidance's mission state has come and the plant has stepped once."""
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from ship_gnc_bringup.harness import HarnessError, NodeDied, NodeSpec
        from ship_gnc_bringup.run_monitor import RunMonitor, heartbeat_overrides

        # every wait below checks liveness and interference.  The monitor and the probe are
        # made before the nodes start, so their discovery of a graph already on the domain
        # runs while the nodes still load (seconds before they publish), not after it
        self.monitor = monitor = RunMonitor(graph, self.step_wall_s)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # latched: never misses the change
        # every publisher these subscriptions ever match is counted (a foreign one gone before a scan)
        self.mission_states = graph.probe.record("/guidance/mission_state", DiagnosticArray, latched,
                                                 on_matched=monitor.matched("/guidance/mission_state"))
        self.diags = diags = graph.probe.record("/diagnostics", DiagnosticArray,
                                                on_matched=monitor.matched("/diagnostics"))
        from ship_gnc_bag.recorder_node import message_class
        from ship_gnc_common.topics import ONE_MESSAGE_INPUTS

        for topic, type_name in ONE_MESSAGE_INPUTS:  # one message acts at once: a foreign one-off is named too
            graph.probe.watch_matched(f"/{topic}", message_class(type_name), monitor.matched(f"/{topic}"))
        # No node before one discovery round on the domain has completed: a node makes its
        # endpoints as it starts, and a graph already on the domain that sees them stops
        # too (a foreign /clock).  Under load the nodes started at once were up (the plant
        # took the other graph's thrust commands) before this monitor had found the other
        # graph, and both runs stopped.  This run's two probes, made just now, seeing each
        # other's subscriptions by node name is that round; then one interference scan.
        graph.wait_until(lambda: _probes_discovered(graph.probe.node, monitor.heartbeat_probe.node), 60.0,
                         "this run's probes discovering each other")
        monitor.scan_now()
        monitor.check()
        if graph.domain_chosen:
            # a domain the user chose may hold a graph that this run has not discovered yet
            # (a loaded machine answers a new participant late): listen for one of Fast
            # DDS's periodic participant announcements before any node starts
            _listen_for_other_graphs(graph, monitor, SHARED_DOMAIN_LISTEN_S)
        params, overrides, rest = self.params, self.overrides, self.rest
        graph.start(NodeSpec("ship_gnc_bag", "recorder_node", name="recorder", params_files=[params],
                             overrides=overrides["recorder"], cpu_affinity=rest))
        if getattr(self.args, "live", None) is not None:  # the Foxglove WebSocket server (docs/frames_and_live_view.md)
            graph.start(NodeSpec("ship_gnc_bringup", "live_view_node", name="live_view", params_files=[params],
                                 overrides={"port": self.args.live, **heartbeat_overrides()}, cpu_affinity=rest))
            print(f"live view: ws://127.0.0.1:{self.args.live} (Foxglove: Open connection, Foxglove WebSocket)")
        graph.start(NodeSpec("ship_plant", "plant_node", name="plant", params_files=[params],
                             overrides=overrides["plant"], cpu_affinity=rest))
        graph.start(NodeSpec("ship_guidance", "guidance_node", name="guidance", params_files=[params],
                             overrides=overrides["guidance"], cpu_affinity=rest))
        graph.start(NodeSpec("ship_navigation", "navigation_node", name="navigation", params_files=[params],
                             overrides=overrides["navigation"], cpu_affinity=rest))
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=[params], overrides=overrides["mpc"]))
        # the plant steps once /ship/ground_truth has two subscribers: the recorder, once
        # it records every topic that has a publisher, and then this probe
        try:
            graph.wait_until(lambda: not _recorder_missing(graph.probe.node, diags), 60.0,
                             "the recorder on every topic")
        except NodeDied:
            raise  # named as the death it is, not as a recorder that never subscribed
        except HarnessError as exc:
            node = graph.probe.node
            unpublished = [t for t in RECORDED_BEFORE_START if not node.get_publishers_info_by_topic(t)]
            raise HarnessError(f"{exc}; not recorded: {_recorder_missing(node, diags)}"
                               + (f"; no publisher yet (its node still starting): {unpublished}"
                                  if unpublished else "")) from None
        # another recorder (e.g. rosbag2_recorder) too: its bag complete from step 0
        for name in getattr(self.args, "wait_for_recorder", None) or ():
            graph.wait_until(lambda name=name: not _not_subscribed(graph.probe.node, name), 60.0,
                             f"node '{name}' subscribing to every per-step topic (--wait-for-recorder; `ros2 bag "
                             "record --use-sim-time` subscribes only once /clock has passed 0, after the first step: "
                             "record without --use-sim-time)")
        # Guidance latches its mission state from the start: until it arrives this probe
        # has not matched guidance (Fast DDS may lose a discovery announcement and find
        # the peer seconds later), and a fast lockstep run would pass docked unseen.
        graph.wait_until(lambda: bool(self.mission_states.messages), 60.0, "guidance's first mission state")
        self.truth = graph.probe.record("/ship/ground_truth", Odometry,
                                        on_matched=self.monitor.matched("/ship/ground_truth"))
        graph.wait_until(lambda: bool(self.truth.messages), 60.0, "the first step")
        self.connected = time.monotonic()
        monitor.arm()
        print(f"graph connected in {self.connected - self.started:.1f} s")

    def _watch(self, graph) -> None:
        """Judge every mission state and ground truth as it comes, print progress, until the
        run ends (docked, a contact, the time limit, the abort hold) or --wall-timeout."""
        from ship_gnc_common import frames

        args, run_end = self.args, self.run_end
        mission_states, truth, diags = self.mission_states, self.truth, self.diags
        berth = self.stack.mission.scenario.berth
        state = {"last_print": 0.0, "judged": 0, "missions": 0}

        def progress() -> bool:
            if len(mission_states.messages) > state["missions"]:
                # a mission state is judged only after a scan of the publishers: a foreign one is
                # interference before it can end anything (issue 18: a latched "docked")
                self.monitor.scan_now()
                self.monitor.check()
            # in sim-time order, not arrival order (run_end.py): every mission state and
            # EVERY ground truth received, not only the latest one, goes to the hull judge
            for array in mission_states.messages[state["missions"]:]:
                for status in array.status:
                    if status.name == "guidance: mission":
                        values = {kv.key: kv.value for kv in status.values}
                        run_end.mission(status.message, _stamp_s(array.header.stamp),
                                        _float_or_none(values.get("since_s")), values.get("reason", ""))
            state["missions"] = len(mission_states.messages)
            for m in truth.messages[state["judged"]:]:
                q = m.pose.pose.orientation
                run_end.truth(_stamp_s(m.header.stamp), m.pose.pose.position.x, m.pose.pose.position.y,
                              frames.quaternion_xyzw_to_yaw(q.x, q.y, q.z, q.w))
            state["judged"] = len(truth.messages)
            _check_mpc_fallbacks(diags.messages[state.get("diags", 0):])
            state["diags"] = len(diags.messages)
            if run_end.ended:
                return True
            if not truth.messages:
                return False
            m = truth.messages[-1]
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            px, py = m.pose.pose.position.x, m.pose.pose.position.y
            q = m.pose.pose.orientation
            heading = frames.quaternion_xyzw_to_yaw(q.x, q.y, q.z, q.w)
            now = time.monotonic()
            if now - state["last_print"] > args.progress_period:
                state["last_print"] = now
                active = latest_status_values(diags.messages[-20:], "guidance").get("active_index", "?")
                rtf = t / max(now - self.connected, 1e-9)
                print(f"t = {t:7.0f} s  to berth {math.hypot(px - berth[0], py - berth[1]):7.1f} m "
                      f"{math.degrees(frames.wrap_angle(heading - berth[2])):6.1f} deg  waypoint {active:>2}"
                      f"  x{rtf:6.0f} real time", flush=True)
            return False

        graph.wait_until(progress, args.wall_timeout, "docking, a collision or the scenario's time limit")
        # a foreign publisher on the graph's topics ends the run as interference before any
        # other outcome is taken: scans until none is pending confirmation (a likely suspect, or
        # a publisher matched and gone that no scan listed)
        self.monitor.settle(graph.probe.spin_once)
        self.outcome, self.code = run_end.outcome()
        self.run_wall = time.monotonic() - self.connected

    def _stop(self, graph) -> None:
        """Stop the nodes in the order that leaves a complete bag: the plant first (what the
        bag holds now is the run), the others once the MPC's and recorder's last statuses are in."""
        diags, run_end = self.diags, self.run_end
        # Let the recorder catch up while the publishers still live: a reliable message
        # the recorder has not acknowledged is re-sent only by a publisher that exists.
        _drain_recorder(graph, diags, {"/ship/ground_truth": len(self.truth.messages),
                                       "/guidance/mission_state": len(self.mission_states.messages)})
        if not self.realtime and run_end.ended:
            # the plant's missed-step count is sent every diagnostics period of wall time, and a
            # lockstep run can be shorter than that: take one that covers the run's last step
            _wait_for_status(graph, diags, "plant",
                             lambda v: (_float_or_none(v.get("sim_time_s")) or -1.0) >= run_end.ended_at_s)
        graph.stop(only={"plant"})  # no more steps: what the bag holds now is the run
        # one more MPC status after its last step, so the bag's step and solve statistics
        # cover the whole run (a status comes every diagnostics period of wall time)
        _wait_for_fresh_status(graph, diags, "mpc")
        # the recorder's last count was reported before that status could be in it: one
        # more diagnostics message recorded (the other nodes keep publishing) includes it
        recorded = int(latest_status_values(diags.messages, "recorder").get("recorded /diagnostics", 0))
        _drain_recorder(graph, diags, {"/diagnostics": recorded + 1})
        graph.stop(only={"guidance", "navigation", "mpc"})
        self.report_codes = graph.stop()

    def report(self) -> int:
        """Say the outcome (and a lockstep run's missed steps), record it in the run
        information, build the report and figures from the bag; the exit code."""
        from ship_gnc_bag.report import RUN_INFO, build_report, format_report, write_figures
        from ship_gnc_bringup.run_end import missed_steps_warning
        from ship_gnc_bringup.run_monitor import safe_write_text

        truth, run_end, failure, run_wall = self.truth, self.run_end, self.failure, self.run_wall
        sim_end = truth.messages[-1].header.stamp.sec if truth.messages else 0
        if run_end.ended:
            sim_end = round(run_end.ended_at_s)  # the step the run ended on (the graph stepped on while it stopped)
        plant_values = latest_status_values(self.diags.messages, "plant")
        # a node that died or froze makes the plant miss steps (noise then); an MPC whose fallback
        # answered step after step may have been left stale by those missed steps: said with it
        starved = failure is not None and FALLBACK_STREAK_WORDS in str(failure.outcome)
        warning = missed_steps_warning(plant_values, sim_end)
        if (failure is None or starved) and not self.realtime and warning is not None:
            # said, not hidden: the deterministic lockstep run (the direct one's twin) needs every answer
            print(warning, file=sys.stderr)
        if run_end.unconfirmed_docked:
            print("warning: guidance's mission state said docked where the ground truth was not within the berth's "
                  "docking tolerance: not taken as docked", file=sys.stderr)
        if failure is None:  # a failure's outcome line came as soon as it was found
            how = f" (interrupted by {self.interrupted})" if self.interrupted else ""
            print(f"outcome: {self.outcome}{how}; {sim_end} s simulated in {run_wall:.1f} s wall "
                  f"(x{sim_end / max(run_wall, 1e-9):.0f}), start-up {self.connected - self.started:.1f} s")
        print("node exit codes: " + ", ".join(f"{k} {v[0]}" for k, v in self.report_codes.items()))
        info, run_dir, bag_dir = self.info, self.run_dir, self.bag_dir
        info["outcome"] = self.outcome
        if self.interrupted:
            info["interrupted_by"] = self.interrupted
        safe_write_text(run_dir / RUN_INFO, yaml.safe_dump(info, sort_keys=False), "the run information")
        if self.args.no_report:
            return self.code
        try:
            rep, series = build_report(bag_dir, info)
            print(format_report(rep))
            if safe_write_text(run_dir / "report.json", json.dumps(asdict(rep), indent=1), "the report"):
                for path in write_figures(rep, series, run_dir):
                    print(f"figure: {path}")
        except (BagError, OSError) as exc:
            print(f"report: {exc}" + (f"; try ship-gnc recover {bag_dir}" if failure is not None else ""),
                  file=sys.stderr)
        return self.code


@contextlib.contextmanager
def _stop_signals_deferred():
    """While the graph stops: SIGINT and SIGTERM are noted (the yielded list), not raised: a
    second Ctrl-C or a supervisor's repeated SIGTERM would cut the orderly stop short and
    leave the recorder's bag unfinished.  The stop itself is bounded (SIGKILL last)."""
    noted: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda signum, _frame: noted.append(signum))
    try:
        yield noted
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _check_mpc_fallbacks(arrays: list) -> None:
    """Raise ``RunStopped`` (node failed) when an MPC status says its fallback answered
    ``mpc_step.FALLBACK_STREAK_LIMIT`` steps in a row: the direct run's rule, named, never a
    silent time limit."""
    from ship_gnc_bringup.run_monitor import RunStopped
    from ship_mpc.mpc_step import FALLBACK_STREAK_LIMIT

    for array in arrays:
        for status in array.status:
            if status.name.split(":", 1)[0] != "mpc":
                continue
            values = {kv.key: kv.value for kv in status.values}
            streak = _float_or_none(values.get("fallback_streak_max")) or 0.0
            if streak >= FALLBACK_STREAK_LIMIT:
                raise RunStopped(f"{NODE_FAILED}: mpc: {FALLBACK_STREAK_WORDS} {streak:.0f} steps in a row "
                                 f"(last: {values.get('fallback_streak_why', '?')})", "mpc")


def _stamp_s(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _float_or_none(text: str | None) -> float | None:
    try:
        return float(text) if text is not None else None
    except ValueError:
        return None


def cmd_run_direct(args: argparse.Namespace) -> int:
    """``ship-gnc run SCENARIO --direct``: the same mission, blocks and bag in one process."""
    from ship_gnc_bag.report import build_report, format_report, write_figures
    from ship_gnc_common.stack_config import resolve_scenario_file
    from ship_gnc_run.stack import stack_parameters, stack_warnings
    from ship_gnc_sim.direct import run_direct

    if args.real_time is not None or args.low_latency:
        raise ConfigError("--direct", "--real-time/--low-latency", "the direct simulator runs in lockstep only")
    name = resolve_scenario_file(args.scenario).stem
    stamp = datetime.datetime.now().strftime("%Y%m%d_%H%M%S")
    run_dir = Path(args.out) if args.out else Path("runs") / f"{name}_direct_{stamp}"
    bag_dir = run_dir / "bag"
    if bag_dir.exists() and any(bag_dir.iterdir()):
        raise ConfigError(str(bag_dir), "--out", "a bag is already there; choose another --out")
    params = stack_parameters(args.scenario)  # checked (and cached) before anything runs
    print(params.mission.scenario.harbour.summary())
    for warning in stack_warnings(params):
        print(f"warning: {warning}")
    run_dir.mkdir(parents=True, exist_ok=True)
    result = run_direct(args.scenario, bag_dir=bag_dir)
    print(f"outcome: {result.outcome}; {result.sim_s:.0f} s simulated in {result.wall_s:.2f} s wall "
          f"(x{result.sim_s / max(result.wall_s, 1e-9):.0f}), direct")
    if args.no_report:  # as the graph run: the bag is written, no report or figures
        print(f"bag: {bag_dir}")
        return result.exit_code
    try:
        rep, series = build_report(bag_dir)
        print(format_report(rep))
        (run_dir / "report.json").write_text(json.dumps({**asdict(rep), "outcome": result.outcome}, indent=1))
        for path in write_figures(rep, series, run_dir):
            print(f"figure: {path}")
    except (BagError, OSError) as exc:
        print(f"report: {exc}", file=sys.stderr)
    return result.exit_code


# per-step topics (the direct simulator writes each of them every step too): the plant does not
# step before the recorder takes them all (under load, discovery of the corridor took ten steps)
RECORDED_BEFORE_START = ("/ship/pose", "/ship/twist", "/ship/thrust", "/ship/ground_truth", "/ship/thrust_cmd",
                         "/guidance/reference", "/guidance/corridor", "/guidance/speed_limit", "/mpc/thrust_need",
                         "/navigation/state", "/navigation/odom", "/clock")


def checked_overrides(scenario, node_name: str, defaults: dict) -> dict:
    """The scenario's overrides for ``node_name``, each a known parameter of the right type
    (refused here, before any node starts, naming the scenario key)."""
    from ship_gnc_common.stack_config import coerce

    out = {}
    for name, value in getattr(scenario, f"{node_name}_overrides").items():
        key = f"scenario.{node_name}.{name}"
        if name not in defaults:
            raise ConfigError(scenario.source, key, f"unknown {node_name} parameter (see config/ship_gnc.yaml)")
        out[name] = coerce(value, defaults[name], scenario.source, key)
    return out


def _died_outcome(graph, outcome: str) -> tuple[str, int]:
    """A node's death during start-up or the run: a recorder that exited with its own code
    (it could not write the bag) is a recorder failure, with the reason it printed (the same
    words whether the start-up wait or the run's monitor saw it go first), anything else a
    failed node."""
    from ship_gnc_bringup.run_monitor import recorder_failure_reason

    recorder = next((p for p in graph.processes if p.spec.label == "recorder"), None)
    if recorder is not None and recorder.popen.poll() == EXIT_RECORDER_FAILED:
        why = recorder_failure_reason(recorder.output(), EXIT_RECORDER_FAILED)
        return f"{RECORDER_FAILED}: {why}", EXIT_RECORDER_FAILED
    return outcome, EXIT_NODE_FAILED


def _listen_for_other_graphs(graph, monitor, listen_s: float) -> None:
    """Scan the domain for ``listen_s`` of wall time before the nodes start; raises the
    monitor's :class:`RunStopped` (interference) when another graph's publishers show."""
    until = time.monotonic() + listen_s

    def listened() -> bool:
        monitor.scan_now()
        monitor.check()
        return time.monotonic() >= until
    graph.wait_until(listened, listen_s + 60.0, "the listen on the chosen domain")


def _probes_discovered(probe, heartbeat) -> bool:
    """Each of the two probe nodes lists the other's /diagnostics subscription, named: one
    discovery round (participants, endpoints, node names) has completed on the domain."""
    from ship_gnc_bringup.run_monitor import DIAGNOSTICS_TOPIC

    def sees(node, other) -> bool:
        return any(i.node_name == other.get_name() for i in node.get_subscriptions_info_by_topic(DIAGNOSTICS_TOPIC))
    return sees(probe, heartbeat) and sees(heartbeat, probe)


def _recorder_missing(node, diags) -> list[str]:
    """Topics that must be complete in the bag but that the recorder does not take yet: no
    subscription, no publisher seen yet (each has one in the graph, created at its node's
    start), or (its latest status says) one not yet matched with every publisher the graph
    shows (a volatile message published before the match never reaches the bag).

    Without the publisher check a publisher that this probe had not discovered yet counted as
    matched: the MPC, the slowest node to start, then sent its first command before the
    recorder matched it, and the bag lacked step 0's thrust command (a loaded CI run)."""
    matched = latest_status_values(diags.messages, "recorder")
    missing = []
    for topic in RECORDED_BEFORE_START:
        subscribed = any(i.node_name == "recorder" for i in node.get_subscriptions_info_by_topic(topic))
        publishers = len(node.get_publishers_info_by_topic(topic))
        if not subscribed or publishers == 0 or int(matched.get(f"matched {topic}", 0)) < publishers:
            missing.append(topic)
    return missing


def _not_subscribed(node, name: str) -> list[str]:
    """The per-step topics node ``name`` (another recorder, e.g. ``ros2 bag record``'s
    ``rosbag2_recorder``) has no subscription on yet, as this probe sees the graph."""
    return [topic for topic in RECORDED_BEFORE_START
            if not any(i.node_name == name for i in node.get_subscriptions_info_by_topic(topic))]


def _wait_while_alive(graph, label: str, done: Callable[[], bool], timeout_s: float) -> None:
    """Spin the probe until ``done()``, at most ``timeout_s``, while the node ``label`` lives
    (the end-of-run waits: one that died has nothing more to send)."""
    node = next((p for p in graph.processes if p.spec.label == label), None)
    deadline = time.monotonic() + timeout_s
    while not done() and node is not None and node.alive and time.monotonic() < deadline:
        graph.probe.spin_once(0.05)


def _wait_for_status(graph, diags, name_prefix: str, covers: Callable[[dict[str, str]], bool],
                     timeout_s: float = 5.0) -> None:
    """Wait (bounded) until the latest status from ``name_prefix`` satisfies ``covers``, while
    that node lives."""
    _wait_while_alive(graph, name_prefix, lambda: covers(latest_status_values(diags.messages, name_prefix)),
                      timeout_s)


def _wait_for_fresh_status(graph, diags, name_prefix: str, timeout_s: float = 5.0) -> None:
    """Wait (bounded) for a status from ``name_prefix`` newer than the ones received so far,
    while that node lives.

    "So far" includes every message already queued at this probe: the wait before this one
    (the plant's stop) did not spin it, and a status taken from that queue was published
    before it, while the plant still stepped, so it was no newer than the ones before."""
    def statuses() -> int:
        return sum(1 for a in diags.messages for s in a.status if s.name.startswith(name_prefix))
    graph.probe.spin_pending(0.0)
    before = statuses()
    _wait_while_alive(graph, name_prefix, lambda: statuses() != before, timeout_s)


def _drain_recorder(graph, diags, expected: dict[str, int], timeout_s: float = 30.0) -> None:
    """Wait (bounded) until the recorder has written as many messages of each topic in
    ``expected`` as the probe received, so stopping it loses nothing still queued."""
    def behind() -> dict[str, int]:
        values = latest_status_values(diags.messages, "recorder")
        return {t: n for t, n in expected.items() if int(values.get(f"recorded {t}", 0)) < n}
    # a node may have died (that is what ended the run): only the recorder has to live
    _wait_while_alive(graph, "recorder", lambda: not behind(), timeout_s)
    if behind():
        print(f"the recorder was still behind on {sorted(behind())} when it was stopped", file=sys.stderr)


def cmd_report(args: argparse.Namespace) -> int:
    from ship_gnc_bag.report import build_report, format_report, write_figures

    rep, series = build_report(args.bag, namespace=args.namespace)
    print(format_report(rep))
    if args.json:
        Path(args.json).write_text(json.dumps(asdict(rep), indent=1))
    if args.figures:
        for path in write_figures(rep, series, Path(args.figures)):
            print(f"figure: {path}")
    if not rep.messages_read:
        print(f"ship-gnc report: {rep.bag}: no message of the ship-gnc topics could be read"
              f" ({rep.problem or 'none in this bag'})", file=sys.stderr)
        return EXIT_BAD_INPUT
    if rep.truncated:  # the report above covers only the readable part: say so in the exit code too
        print(f"ship-gnc report: {rep.bag}: damaged or truncated ({rep.problem}); the report covers the "
              f"readable part only (ship-gnc recover rebuilds what can be saved)", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    from ship_gnc_bag.recovery import recover

    count, scan = recover(args.bag, Path(args.out))
    print(f"recovered {count} messages into {args.out}" + (f" ({scan.problem})" if scan.truncated else ""))
    return 0 if count else EXIT_BAD_INPUT


def cmd_replay(args: argparse.Namespace) -> int:
    from ship_gnc_bag.replay import replay

    sent = replay(args.bag, args.rate, args.wait_for_subscribers, args.namespace)
    print(f"replayed {sent} messages")
    return 0


def _domain_id(text: str) -> int:
    """``--domain-id``: an integer Fast DDS accepts with its default ports (0-232)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 232:
        raise argparse.ArgumentTypeError(f"ROS domain id must be an integer in 0..232, got {text!r}")
    return value


def _port(text: str) -> int:
    """``--live``: a TCP port 1-65535."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port must be an integer in 1..65535, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ship-gnc``."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    parser = argparse.ArgumentParser(prog="ship-gnc", description="ship-gnc: docking runs, reports, bags")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario (name in config/scenarios or a YAML path)")
    run.add_argument("scenario")
    run.add_argument("--out", default=None, help="run directory (default runs/<scenario>_<time>)")
    run.add_argument("--real-time", nargs="?", const=1.0, type=float, default=None, metavar="FACTOR",
                     help="pace the run to the wall clock (optionally FACTOR times faster)")
    run.add_argument("--progress-period", type=float, default=1.0, help="wall seconds between progress lines")
    run.add_argument("--wall-timeout", type=float, default=3600.0, help="give up after this many wall seconds")
    run.add_argument("--no-report", action="store_true",
                     help="after the run, skip the report and figures (exit as soon as the graph stopped)")
    run.add_argument("--domain-id", type=_domain_id, default=None, metavar="N",
                     help="run the graph on ROS domain N (e.g. to watch it with ros2 topic echo; "
                          "default: a free domain leased among 1-101, not 42 or 77)")
    run.add_argument("--live", nargs="?", const=8765, type=_port, default=None, metavar="PORT",
                     help="serve the run live to Foxglove over a WebSocket on 127.0.0.1:PORT (default 8765)")
    run.add_argument("--wait-for-recorder", action="append", default=None, metavar="NODE",
                     help="before the first step also wait for node NODE to subscribe to every per-step topic, so "
                          "another recorder's bag is complete from t = 0 (`ros2 bag record`: rosbag2_recorder); "
                          "repeatable, lockstep only")
    run.add_argument("--low-latency", action="store_true",
                     help="the MPC's control thread alone on the last core, busy polling (README 'Low latency')")
    run.add_argument("--direct", action="store_true",
                     help="run the same blocks in one process (no ROS graph): same bag, same report")
    rep = sub.add_parser("report", help="report on a bag directory or .mcap")
    rep.add_argument("bag")
    rep.add_argument("--json", default=None)
    rep.add_argument("--figures", default=None, help="directory for the PNG figures")
    rep.add_argument("--namespace", default=None, metavar="NS",
                     help="the run recorded in namespace NS (e.g. ship1, from a launch's namespace:=ship1); "
                          "default: the one namespace the bag holds a run in")
    rec = sub.add_parser("recover", help="rebuild a bag from a recorder killed mid-run")
    rec.add_argument("bag")
    rec.add_argument("--out", required=True)
    rpl = sub.add_parser("replay", help="republish a bag with its original timing")
    rpl.add_argument("bag")
    rpl.add_argument("--rate", type=float, default=1.0, help="speed factor")
    rpl.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="SECONDS",
                     help="first wait up to this long for a subscriber of the ship's pose and ground truth")
    rpl.add_argument("--namespace", default=None, metavar="NS",
                     help="whose pose and ground truth --wait-for-subscribers waits on, where the bag holds runs "
                          "in several namespaces (default: the one namespace the bag holds a run in)")
    sweep_cli.add_arguments(sub.add_parser("sweep", help="run a sweep study of many cases, resumable (README Sweeps)"))
    args = parser.parse_args(argv)
    handlers = {"run": cmd_run, "report": cmd_report, "recover": cmd_recover, "replay": cmd_replay}
    handlers["sweep"] = sweep_cli.cmd_sweep
    try:
        return handlers[args.command](args)
    except (ConfigError, BagError, FileNotFoundError, FileExistsError) as exc:
        print(f"ship-gnc {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # run: the run directory cannot be made or written (full disk, permission)
        if args.command != "run":
            print(f"ship-gnc {args.command}: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"ship-gnc run: recorder failed: {exc}", file=sys.stderr)
        return EXIT_RECORDER_FAILED
    except KeyboardInterrupt:  # before a command's own handling (a sweep's: 130 and the table kept)
        return sweep_cli.EXIT_INTERRUPTED if args.command == "sweep" else EXIT_NOT_DOCKED


if __name__ == "__main__":
    sys.exit(main())
