"""The whole docking mission in one process: the graph's step objects wired directly.

Guidance, navigation (with its estimator), MPC and plant (with disturbances and noise) are
the same pure blocks the four nodes wrap (``*_step.py``), called in the order one lockstep
step of the graph takes::

    plant.measure(t_k) -> guidance pose -> reference -> navigation (pose, twist, thrust,
    reference) -> MPC -> command -> plant gate -> guidance twist (mission state) ->
    plant.finish_step()

The loop is :class:`ship_gnc_sim.closed_loop.ControlLoop`: every value crosses the
conversions it crosses on the wire in the graph (``map`` ENU / quaternion / ``base_link``
FLU and back), so the two transports agree to the last bit.  The hull judge of
:mod:`ship_gnc_run.outcome` sees the ground truth of every step, as ``ship-gnc run``
does in the graph.  With ``bag_dir`` the run writes the bag the recorder would write
(same topics, types, QoS, stamps; log time = the sim time, as the recorder's clock under
``use_sim_time`` gives it) and the report is built from that bag; without it nothing is
serialised and the report comes from the run's own series (the sweep's fast path).

TEAM contract 2::

    run_direct(scenario, overrides=None, *, bag_dir=None) -> DirectResult
"""

from __future__ import annotations

import copy
import math
import tempfile
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import shapely
import yaml
from threadpoolctl import threadpool_limits

from ship_gnc_bag.tf_frames import BagTransforms
from ship_gnc_common import frames
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import load_yaml_file
from ship_gnc_common.stack_config import (
    resolve_scenario_file,
)
from ship_gnc_common.stamps import NS_PER_S, future_tolerance_ns, seconds_to_ns
from ship_gnc_model.dynamics import ShipModel
from ship_gnc_model.hull import hull_points
from ship_gnc_run.outcome import EXIT_NODE_FAILED, NODE_FAILED, BerthCheck, HullJudge, final_outcome
from ship_gnc_run.stack import StackParameters, cached_vessel, stack_parameters
from ship_gnc_sim.closed_loop import ControlLoop, wire_pose
from ship_guidance.guidance_step import DOCKED, GuidanceBlock, MissionState
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.safety import SafetyMonitor, safety_settings
from ship_mpc.controller import MpcController
from ship_mpc.mpc_step import MpcBlock, Stamped
from ship_mpc.settings import mpc_settings, node_settings, thrust_authority, thrust_bounds
from ship_navigation.estimator import ShipEkf
from ship_navigation.navigation_step import NavigationBlock, thrust_bound
from ship_navigation.settings import navigation_settings
from ship_plant.plant_step import PlantBlock, PlantDiverged
from ship_plant.settings import plant_settings

OVERRIDE_SECTIONS = ("disturbances", "guidance", "navigation", "mpc", "plant", "limits", "start", "berth", "vessel")
PARAMETER_SECTIONS = ("mpc", "plant")  # parameter overrides the scenario file itself does not carry
DIAGNOSTICS_EVERY_S = 100.0  # sim seconds between the blocks' diagnostics in a direct bag


def truth_enu(eta_true: np.ndarray) -> tuple[float, float, float]:
    """The ground truth as ``ship-gnc run`` reads it from the Odometry: x, y, yaw (ENU)."""
    x, y, yaw = frames.pose_ned_to_enu(eta_true)
    q = frames.yaw_to_quaternion_xyzw(yaw)
    return x, y, frames.quaternion_xyzw_to_yaw(*q)


def merged_scenario_file(scenario: str | Path, overrides: Mapping | None, workdir: Path) -> tuple[Path, dict]:
    """The scenario file with ``overrides`` deep-merged into its ``scenario:`` mapping.

    Returns the file to load (the original when nothing is merged) and the parameter
    sections (``mpc``, ``plant``) that are node parameters rather than scenario keys.
    """
    path = resolve_scenario_file(str(scenario))
    if not overrides:
        return path, {}
    for key in overrides:
        if key not in OVERRIDE_SECTIONS:
            raise ConfigError(str(path), f"overrides.{key}", f"unknown section (known: {list(OVERRIDE_SECTIONS)})")
    doc = load_yaml_file(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict):
        raise ConfigError(str(path), "scenario", "expected one top-level mapping 'scenario'")
    raw = copy.deepcopy(doc["scenario"])
    extra = {k: dict(v) for k, v in overrides.items() if k in PARAMETER_SECTIONS}

    def merge(into: dict, new: Mapping) -> None:
        for k, v in new.items():
            if isinstance(v, Mapping) and isinstance(into.get(k), dict):
                merge(into[k], v)
            else:
                into[k] = copy.deepcopy(dict(v)) if isinstance(v, Mapping) else v

    merge(raw, {k: v for k, v in overrides.items() if k not in PARAMETER_SECTIONS})
    raw["map"] = str((path.parent / str(raw["map"])).resolve())
    out = workdir / path.name
    out.write_text(yaml.safe_dump({"scenario": raw}, sort_keys=False))
    return out, extra


# --- the run ----------------------------------------------------------------------------------
@dataclass
class DirectTrace:
    """Per-step series of a direct run (ENU ground truth as the bag holds it)."""

    t_s: list[float] = field(default_factory=list)
    truth: list[tuple[float, float, float]] = field(default_factory=list)  # x, y, yaw (ENU)
    speed_mps: list[tuple[float, float, float]] = field(default_factory=list)  # body FLU u, v, r
    command: list[np.ndarray] = field(default_factory=list)  # FRD
    command_t_s: list[float] = field(default_factory=list)
    switches: list[tuple[float, int]] = field(default_factory=list)  # (t_s, new active index)
    clearance_m: list[float] = field(default_factory=list)


@dataclass
class DirectResult:
    """TEAM contract 2."""

    outcome: str
    exit_code: int
    report: dict
    sim_s: float
    wall_s: float
    trace: DirectTrace = field(default_factory=DirectTrace)


class DirectSimulator:
    """The four blocks, a hull judge and (optionally) the bag, one lockstep step at a time."""

    def __init__(self, params: StackParameters, bag_dir: Path | None = None) -> None:
        self.params = params
        mission = params.mission
        self.scenario = mission.scenario
        self.vessel = mission.vessel
        plant_cfg = plant_settings(params.plant, "plant parameters")
        if plant_cfg.clock_mode != "lockstep":
            raise ConfigError(self.scenario.source, "plant.clock_mode", "the direct simulator runs in lockstep")
        # compiled RK4 where it applies: the same bits as the plant node's (tested), ~20x faster
        self.plant = PlantBlock(plant_cfg, ShipModel(cached_vessel(plant_cfg.vessel), plant_cfg.model), compiled=True)
        nav_cfg = navigation_settings(params.navigation, "navigation parameters")
        nav_vessel = cached_vessel(nav_cfg.vessel)
        # the process model compiled by numba, as the plant: the same bits as the node's (tested)
        ekf = ShipEkf(nav_vessel, nav_cfg.estimator, compiled=True) if nav_cfg.estimator_enabled else None
        self.navigation = NavigationBlock(nav_cfg, ekf, future_tolerance_ns(params.navigation, "navigation"),
                                          thrust_bound(nav_vessel.thrusters.min_force, nav_vessel.thrusters.max_force))
        mpc_node = node_settings(params.mpc, "mpc parameters")
        mpc_vessel = cached_vessel(mpc_node.vessel)
        self.controller = MpcController(mpc_vessel, mpc_settings(params.mpc, mpc_vessel, "mpc parameters"))
        s = self.controller.settings
        self.mpc = MpcBlock(self.controller, seconds_to_ns(mpc_node.state_max_age_s),
                            future_tolerance_ns(params.mpc, "mpc"),
                            corridor_max_age_ns=seconds_to_ns(float(params.mpc["constraints.corridor_max_age_s"])),
                            authority=thrust_authority(params.mpc, mpc_vessel, s),
                            match_exact=str(params.mpc["constraints.match"]) == "exact")
        self.mpc_cfg = mpc_node
        safety = SafetyMonitor(safety_settings(params.guidance, "guidance parameters", mission.scenario),
                               self.scenario.harbour, mission.route.waypoints, mission.vessel.length_m,
                               mission.vessel.beam_m,
                               *thrust_bounds(mission.vessel), mission.vessel.damping_matrix, compiled=True)
        self.guidance = GuidanceBlock(mission, future_tolerance_ns(params.guidance, "guidance"),
                                      base_frame=plant_cfg.base_frame, safety=safety)
        berth = mission.route.waypoints[-1]
        # as the MPC node reads it from guidance/route (a quaternion on the wire)
        self.berth_psi_ned = float(wire_pose(frames.pose_enu_to_ned(berth.x_m, berth.y_m, berth.yaw_rad))[2])
        self.map_frame, self.base_frame = plant_cfg.map_frame, plant_cfg.base_frame
        self.loop = ControlLoop(self.plant, self.navigation, self.mpc, self.guidance, self.map_frame, self.base_frame,
                                berth_psi_ned=self.berth_psi_ned)
        self.judge = HullJudge.for_map(self.scenario.harbour, self.vessel.length_m, self.vessel.beam_m)
        self.berth = BerthCheck.for_mission(mission)  # docked is confirmed on the ground truth (run_end)
        self.docked_confirmed = False
        self.time_limit_ns = seconds_to_ns(mission.time_limit_s)  # given, or what route and schedule need
        self.trace = DirectTrace()
        self.failure: str | None = None
        self.bag = None if bag_dir is None else _DirectBag(Path(bag_dir), self)

    def run(self) -> None:
        """Step until docked, a contact, the time limit or a diverged plant."""
        if self.bag is not None:
            self.bag.start()
        try:
            while not self.step():
                pass
        except PlantDiverged as exc:
            self.failure = f"plant: {exc}"
        finally:
            if self.bag is not None:
                self.bag.finish()

    def step(self) -> bool:
        """One lockstep step; True when the run ends on it."""
        bag = self.bag
        out = self.loop.measure()
        t, m = out.stamp_ns, out.measurement
        t_s = t / NS_PER_S
        x, y, yaw = truth_enu(m.eta_true)
        if bag is not None:
            bag.measurement(t, m)
        self.trace.t_s.append(t_s)
        self.trace.truth.append((x, y, yaw))
        self.trace.speed_mps.append(tuple(frames.frd_to_flu(m.nu_true).tolist()))
        self.judge.step(t_s, x, y, yaw)
        if self.judge.touched or t >= self.time_limit_ns:
            return True
        rec = self.loop.respond(out)
        if rec.abort_change is not None and bag is not None:
            bag.mission_state(rec.abort_change)
        corridor = self.loop.corridor
        if bag is not None and corridor is not None and corridor.stamp_ns == t and rec.reference is not None \
                and not rec.reference.repeat:
            bag.corridor(corridor)
        if rec.reference is not None:
            if bag is not None:
                bag.reference(rec.reference)
            if rec.reference.switched:
                self.trace.switches.append((t_s, self.guidance.switcher.active))
                if bag is not None:
                    bag.diagnostics(t)
        for nav_out in rec.navigation:
            if bag is not None:
                bag.navigation(nav_out)
        for answer, nav_out in rec.answers:
            self.trace.command.append(answer.u)
            self.trace.command_t_s.append(t_s)
            if bag is not None:
                bag.command(answer, nav_out.nav.origin_ned)
                need = self.mpc.last_need
                if need is not None and self.mpc.last_need_stamp_ns == answer.stamp_ns and answer.step is not None:
                    bag.thrust_need(need.need, answer.stamp_ns)
        if bag is not None:
            if rec.mission_change is not None:
                bag.mission_state(rec.mission_change)
                bag.diagnostics(t)
            elif t % seconds_to_ns(DIAGNOSTICS_EVERY_S) == 0:
                bag.diagnostics(t)
        failed = self.mpc.failure()
        if failed is not None:  # the fallback answered step after step: named, not a silent time limit
            self.failure = f"mpc: {failed}"
            return True
        if self.guidance.mission_state.state == DOCKED and self.berth.within(x, y, yaw):
            self.docked_confirmed = True  # docked by the run's own judgement of the ground truth
            return True
        if self.guidance.abort_held(t):
            return True
        self.loop.finish_step()
        return False

    @property
    def sim_s(self) -> float:
        """Sim time of the last step taken."""
        return self.trace.t_s[-1] if self.trace.t_s else 0.0

    def outcome(self) -> tuple[str, int]:
        """The outcome line and exit code (contract 8)."""
        if self.failure is not None:
            return f"{NODE_FAILED}: {self.failure}", EXIT_NODE_FAILED
        state = self.guidance.mission_state
        aborted = state.reason if state.state == "aborted" else None
        return final_outcome(self.judge.contact, self.docked_confirmed, aborted_reason=aborted)

    def run_info(self, outcome: str) -> dict:
        """What ``ship-gnc run`` writes beside the bag (the report reads it)."""
        return {"scenario": self.scenario.name, "scenario_file": str(self.params.scenario_file),
                "vessel": self.vessel.name, "length_m": self.vessel.length_m, "beam_m": self.vessel.beam_m,
                "thrust_max": [float(v) for v in self.vessel.thrusters.max_force],
                "berth": [float(v) for v in self.scenario.berth], "outcome": outcome, "transport": "direct"}

    def series_report(self, outcome: str) -> dict:
        """The report's fields from the run's own series (no bag): the same definitions."""
        from ship_gnc_bag.report import Report

        rep = Report(bag="", messages_read=0, truncated=False, problem="no bag (direct run without bag_dir)")
        tr = self.trace
        berth = self.guidance.switcher.waypoints[-1]
        state = self.guidance.mission_state
        rep.docked = self.docked_confirmed and not self.judge.touched
        rep.time_to_dock_s = state.since_s if self.docked_confirmed else None
        if tr.t_s:
            rep.duration_s = tr.t_s[-1] - tr.t_s[0]
            x, y, yaw = tr.truth[-1]
            rep.final_position_error_m = float(math.hypot(x - berth.x_m, y - berth.y_m))
            rep.final_heading_error_deg = float(abs(math.degrees(frames.wrap_angle(yaw - berth.yaw_rad))))
            # one polygon per step from one array (the same vertices as hull_polygon's), their
            # distances in one vectorised query (the same as HarbourMap.clearance per hull, tested)
            hulls = shapely.polygons(np.array([hull_points(px, py, a, self.vessel.length_m, self.vessel.beam_m)
                                               for px, py, a in tr.truth]))
            rep.min_hull_clearance_m = float(ObstacleIndex(self.scenario.harbour).distances(hulls).min())
        if tr.command:
            cmd = np.array([frames.frd_to_flu(u) for u in tr.command])
            rep.max_thrust = [float(v) for v in np.max(np.abs(cmd), axis=0)]
            bounds = np.array([float(v) for v in self.vessel.thrusters.max_force])
            rep.saturated_share = [float(v) for v in np.mean(np.abs(cmd) >= 0.999 * bounds, axis=0)]
        rep.max_slack = self.mpc.max_slack
        rep.mpc_hard_infeasible_steps = self.mpc.hard_infeasible
        rep.mpc_hard_iteration_limit_steps = self.mpc.hard_iteration_limit
        rep.mpc_soft_resolves = self.mpc.hard_infeasible + self.mpc.hard_iteration_limit
        rep.mpc_slack_steps = {g: int(self.mpc.slack_counts[g]) for g in self.controller.slack_groups}
        rep.waypoint_switches = self.guidance.switcher.switches
        rejected = {f"guidance {k}": v for k, v in self.guidance.rejected.items()}
        rejected.update({f"navigation {k}": v for k, v in self.navigation.rejected.items()})
        rejected.update({f"mpc {k}": v for k, v in self.mpc.rejected.items()})
        rejected.update({f"plant {k.value}": v for k, v in self.plant.gate.rejected.items()})
        rep.rejected_messages = rejected
        out = asdict(rep)
        out["outcome"] = outcome
        return out


def run_direct(scenario: str | Path, overrides: Mapping | None = None, *,
               bag_dir: Path | None = None) -> DirectResult:
    """Run one scenario in one process (TEAM contract 2); see the module docstring.

    BLAS runs on one thread for the run (restored after): the matrices are small, and
    OpenBLAS's default thread per core only spins, most of all with a sweep worker on each
    core (building the QP took ~150 ms instead of ~2 ms on two cores).  Same bits (tested).
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _run_direct(scenario, overrides, bag_dir=bag_dir)


def _run_direct(scenario: str | Path, overrides: Mapping | None, *, bag_dir: Path | None) -> DirectResult:
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ship_gnc_direct_") as tmp:
        path, extra = merged_scenario_file(scenario, overrides, Path(tmp))
        try:
            params = stack_parameters(path, extra=extra)
        except ConfigError as exc:
            if path == resolve_scenario_file(str(scenario)):
                raise
            # name the user's file, not the merged copy
            raise ConfigError(f"{resolve_scenario_file(str(scenario))} (with overrides)", exc.key,
                              exc.problem) from None
        params = replace(params, scenario_file=resolve_scenario_file(str(scenario)))
        sim = DirectSimulator(params, bag_dir)  # while the merged scenario exists: the bag takes its text
    sim.run()
    outcome, code = sim.outcome()
    wall = time.perf_counter() - started
    if bag_dir is not None:
        from ship_gnc_bag.report import RUN_INFO, build_report

        info = sim.run_info(outcome)
        (Path(bag_dir).parent / RUN_INFO).write_text(yaml.safe_dump(info, sort_keys=False))
        rep, _ = build_report(Path(bag_dir), info)
        report = {**asdict(rep), "outcome": outcome}
    else:
        report = sim.series_report(outcome)
    return DirectResult(outcome, code, report, sim.sim_s, wall, sim.trace)


class _DirectBag:
    """The recorder's bag, fed directly: the messages each node would publish, serialised."""

    def __init__(self, directory: Path, sim: DirectSimulator) -> None:
        from ship_gnc_bag.bag_format import BagWriter
        from ship_gnc_common.run_files import read_run_files
        from ship_gnc_common.stack_config import resolve_vessel_file

        self.sim = sim
        self.transforms: BagTransforms | None = None
        scenario = sim.params.mission.scenario
        # the files as planned from (a merged scenario is a temporary file: read it now)
        self.run_files = read_run_files(scenario.source, scenario.map_path, resolve_vessel_file(scenario.vessel),
                                        scenario.harbour.text)
        self.writer = BagWriter(directory)
        self._path_msg = None  # the predicted path's message, reused as the MPC node reuses its own

    def start(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: F401 - types resolved by name below

        from ship_gnc_bag.bag_format import QosProfile
        from ship_gnc_common.topics import STATE_QOS_DEPTH

        state = QosProfile(depth=STATE_QOS_DEPTH)
        latched = QosProfile(depth=1, durability="transient_local")
        topics = {
            "/clock": ("rosgraph_msgs/msg/Clock", QosProfile(depth=1)),
            "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", state),
            "/ship/pose": ("geometry_msgs/msg/PoseStamped", state),
            "/ship/twist": ("geometry_msgs/msg/TwistStamped", state),
            "/ship/thrust": ("geometry_msgs/msg/WrenchStamped", state),
            "/ship/ground_truth": ("nav_msgs/msg/Odometry", state),
            "/ship/thrust_cmd": ("geometry_msgs/msg/WrenchStamped", state),
            "/guidance/reference": ("geometry_msgs/msg/PoseStamped", state),
            "/guidance/speed_limit": ("geometry_msgs/msg/TwistStamped", state),
            "/guidance/route": ("nav_msgs/msg/Path", latched),
            "/guidance/markers": ("visualization_msgs/msg/MarkerArray", latched),
            "/guidance/mission_state": ("diagnostic_msgs/msg/DiagnosticArray", latched),
            "/guidance/run_files": ("std_msgs/msg/String", latched),
            "/navigation/state": ("std_msgs/msg/Float64MultiArray", state),
            "/navigation/odom": ("nav_msgs/msg/Odometry", state),
            "/mpc/predicted_path": ("nav_msgs/msg/Path", QosProfile(depth=1)),
            "/guidance/corridor": ("geometry_msgs/msg/PolygonStamped", state),
            "/mpc/thrust_need": ("geometry_msgs/msg/WrenchStamped", state),
        }
        for name, (type_name, qos) in topics.items():
            self.writer.add_topic(name, type_name, [qos])
        self.transforms = BagTransforms(self.writer)  # /tf from /navigation/odom, as the recorder derives it
        self._run_files()
        self._route_and_markers()
        self.mission_state(self.sim.guidance.mission_state)

    def _write(self, topic: str, msg, t_ns: int) -> None:
        from rclpy.serialization import serialize_message

        self.writer.write(topic, serialize_message(msg), t_ns)

    def _run_files(self) -> None:
        """The scenario, map and vessel files, as guidance publishes them and the recorder attaches them."""
        from std_msgs.msg import String

        from ship_gnc_common.run_files import run_files_text

        self._write("/guidance/run_files", String(data=run_files_text(self.run_files)), 0)
        for f in self.run_files:
            self.writer.attach(f"{f.role}/{f.name}", f.media_type, f.text.encode(), 0)

    def _route_and_markers(self) -> None:
        from ship_gnc_common import ros_conversions as conv
        from ship_guidance.guidance_node import waypoint_eta
        from ship_guidance.markers import map_and_route_markers
        from ship_guidance.switcher import tolerance_schedule

        mission = self.sim.params.mission
        wps = mission.route.waypoints
        etas = np.array([waypoint_eta(w.x_m, w.y_m, w.yaw_rad) for w in wps])
        frame = self.sim.map_frame
        self._write("/guidance/route", conv.path_to_msg(etas, 0, frame), 0)
        cfg = mission.settings
        tolerances = [*tolerance_schedule(cfg.position_tolerances_m, len(wps) - 1), cfg.docking.position_m]
        self._write("/guidance/markers", map_and_route_markers(mission.scenario.harbour, mission.route, tolerances,
                                                                frame), 0)

    def measurement(self, t: int, m) -> None:
        from rosgraph_msgs.msg import Clock

        from ship_gnc_common import ros_conversions as conv

        sim = self.sim
        self._write("/clock", Clock(clock=conv.ns_to_stamp(t)), t)
        self._write("/ship/pose", conv.pose_to_msg(m.eta, t, sim.map_frame), t)
        self._write("/ship/twist", conv.twist_to_msg(m.nu, t, sim.base_frame), t)
        self._write("/ship/thrust", conv.wrench_to_msg(m.tau, t, sim.base_frame), t)
        self._write("/ship/ground_truth", conv.odometry_to_msg(m.eta_true, m.nu_true, t, sim.map_frame,
                                                               sim.base_frame), t)

    def reference(self, ref) -> None:
        from ship_gnc_common import ros_conversions as conv
        from ship_guidance.guidance_node import speed_limit_msg

        self._write("/guidance/reference", conv.pose_to_msg(ref.eta_ref, ref.stamp_ns, self.sim.map_frame),
                    ref.stamp_ns)
        self._write("/guidance/speed_limit", speed_limit_msg(ref.speed_limit_mps, ref.stamp_ns, self.sim.base_frame),
                    ref.stamp_ns)

    def navigation(self, out) -> None:
        from ship_gnc_common import ros_conversions as conv

        sim = self.sim
        self._write("/navigation/state", conv.nav_state_to_msg(out.nav), out.stamp_ns)
        odom = conv.odometry_to_msg(out.eta, out.nu, out.stamp_ns, sim.map_frame, sim.base_frame)
        self._write("/navigation/odom", odom, out.stamp_ns)
        self.transforms.odometry(odom, out.stamp_ns)

    def command(self, answer, origin_ned: np.ndarray) -> None:
        from nav_msgs.msg import Path as PathMsg

        from ship_gnc_common import ros_conversions as conv
        from ship_mpc.mpc_node import predicted_poses_ned

        sim = self.sim
        self._write("/ship/thrust_cmd", conv.wrench_to_msg(answer.u, answer.stamp_ns, sim.base_frame), answer.stamp_ns)
        if answer.step is not None:
            predicted = sim.controller.predicted_eta(answer.step)
            if predicted.size:
                poses = predicted_poses_ned(origin_ned, predicted)
                if np.all(np.isfinite(poses)):
                    if self._path_msg is None:
                        self._path_msg = PathMsg()
                    step_ns = round(sim.controller.settings.sample_time_s * 1e9)  # pose j at t_k + (j + 1) Ts
                    self._write("/mpc/predicted_path", conv.timed_path_to_msg(self._path_msg, poses, answer.stamp_ns,
                                                                              step_ns, sim.map_frame, 1),
                                answer.stamp_ns)

    def corridor(self, corridor: Stamped) -> None:
        from ship_gnc_common import ros_conversions as conv

        self._write("/guidance/corridor", conv.polygon_to_msg(corridor.value, corridor.stamp_ns, self.sim.map_frame),
                    corridor.stamp_ns)

    def thrust_need(self, need_frd: np.ndarray, stamp_ns: int) -> None:
        from ship_gnc_common import ros_conversions as conv

        self._write("/mpc/thrust_need", conv.wrench_to_msg(need_frd, stamp_ns, self.sim.base_frame), stamp_ns)

    def mission_state(self, state: MissionState) -> None:
        from ship_guidance.guidance_node import mission_state_msg

        self._write("/guidance/mission_state", mission_state_msg(state), state.stamp_ns)

    def diagnostics(self, t: int) -> None:
        from diagnostic_msgs.msg import DiagnosticStatus

        from ship_gnc_common import ros_conversions as conv

        sim = self.sim
        stamp = conv.ns_to_stamp(t)
        guidance = sim.guidance.diagnostics()
        self._write("/diagnostics", conv.diagnostics_msg("guidance: waypoints", DiagnosticStatus.OK,
                                                         sim.guidance.mission_state.state, "ship_guidance",
                                                         guidance, stamp), t)
        self._write("/diagnostics", conv.diagnostics_msg("navigation: state generator", DiagnosticStatus.OK, "ok",
                                                         "ship_navigation", sim.navigation.diagnostics(), stamp), t)
        self._write("/diagnostics", conv.diagnostics_msg("mpc: controller", DiagnosticStatus.OK, "ok", "ship_mpc",
                                                         sim.mpc.diagnostics(), stamp), t)
        message, values = sim.plant.diagnostics()
        self._write("/diagnostics", conv.diagnostics_msg("plant: thrust commands", DiagnosticStatus.OK, message,
                                                         "ship_plant", values, stamp), t)

    def finish(self) -> None:
        self.diagnostics(self.sim.plant.sim_ns)
        self.writer.close()
