"""The control loop in one process, written once: plant -> (guidance) -> navigation -> MPC -> plant.

:class:`ControlLoop` wires the step objects the nodes wrap (:class:`PlantBlock`,
:class:`GuidanceBlock`, :class:`NavigationBlock`, :class:`MpcBlock`) in the order one
lockstep step of the graph takes, with every value crossing the conversions it crosses on
the wire (:func:`wire_pose`, :func:`wire_body`).  The direct simulator
(:mod:`ship_gnc_sim.direct`) runs whole missions with it; :func:`simulate` runs it
towards a fixed reference (no guidance) for the thesis's control experiments, parameter
studies and benchmarks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ship_gnc_common import frames
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_common.stamps import NS_PER_S, TIME_MAX_NS, all_finite
from ship_gnc_model.dynamics import ModelOptions, ShipModel
from ship_gnc_model.vessel import Vessel
from ship_guidance.guidance_step import GuidanceBlock, MissionState, PoseInput, ReferenceOutput, TwistInput
from ship_mpc.controller import MpcController, MpcSettings
from ship_mpc.mpc_step import MpcAnswer, MpcBlock, Stamped
from ship_navigation.estimator import EstimatorSettings, ShipEkf
from ship_navigation.navigation_step import NavigationBlock, NavigationOutput, StampedInput, thrust_bound
from ship_navigation.settings import navigation_settings
from ship_plant.disturbances import DisturbanceSettings, NoiseSettings
from ship_plant.plant_step import CommandInput, PlantBlock, PlantOutput
from ship_plant.settings import plant_settings

NS = NS_PER_S


# --- the wire: what a value becomes on its way through a message ----------------------------
def wire_pose(eta: np.ndarray) -> np.ndarray:
    """``eta`` (NED) after ``pose_to_msg`` and ``pose_from_msg``: ENU, yaw via a quaternion."""
    x, y, yaw = frames.pose_ned_to_enu(eta)
    qx, qy, qz, qw = frames.yaw_to_quaternion_xyzw(yaw)
    if not all(map(math.isfinite, (x, y, qx, qy, qz, qw))):  # as pose_from_msg refuses it
        return np.full(3, math.nan)
    return frames.pose_enu_to_ned(x, y, frames.quaternion_xyzw_to_yaw(qx, qy, qz, qw))


def wire_path(etas: np.ndarray) -> np.ndarray:
    """Finite poses ``[N, E, psi]`` (n, 3) after a nav_msgs/Path: :func:`wire_pose` per pose, in
    its arithmetic (north and east only swap places, exact; the heading goes through a quaternion)."""
    psi = [frames.enu_yaw_to_ned_heading(frames.quaternion_xyzw_to_yaw(
        *frames.yaw_to_quaternion_xyzw(frames.ned_heading_to_enu_yaw(p)))) for p in etas[:, 2].tolist()]
    return np.column_stack([etas[:, 0], etas[:, 1], psi])


def wire_body(vec_frd: np.ndarray) -> np.ndarray:
    """A body vector (FRD) after a Twist/Wrench message (FLU, float64 fields) and back:
    ``flu_to_frd(frd_to_flu(v))``.  The reflection negates two components twice, and IEEE
    negation is exact (it flips the sign bit only), so the round trip is the vector as three
    float64 numbers, built here in one step (src/ship_gnc_sim/test/test_fast_geometry_exact.py checks it)."""
    x, y, z = vec_frd.tolist() if isinstance(vec_frd, np.ndarray) else vec_frd
    return np.array([float(x), float(y), float(z)])


@dataclass
class StepRecord:
    """Everything the blocks answered to one plant measurement."""

    reference: ReferenceOutput | None = None
    navigation: list[NavigationOutput] = field(default_factory=list)
    answers: list[tuple[MpcAnswer, NavigationOutput]] = field(default_factory=list)
    mission_change: MissionState | None = None  # docked (from the twist of this step)
    abort_change: MissionState | None = None  # holding / aborted (from the MPC's last thrust need)


class ControlLoop:
    """The blocks of one graph, stepped in the graph's lockstep order."""

    def __init__(self, plant: PlantBlock, navigation: NavigationBlock, mpc: MpcBlock,
                 guidance: GuidanceBlock | None = None, map_frame: str = "map", base_frame: str = "base_link",
                 berth_psi_ned: float | None = None) -> None:
        self.plant, self.navigation, self.mpc, self.guidance = plant, navigation, mpc, guidance
        self.map_frame, self.base_frame = map_frame, base_frame
        self.berth_psi_ned = berth_psi_ned  # for the thrust need (the MPC node reads it from guidance/route)
        self.corridor: Stamped | None = None  # guidance/corridor as the MPC node last received it
        self._speed_limit: Stamped | None = None  # guidance/speed_limit likewise (each offered to the MPC)
        self._reference_path: Stamped | None = None  # guidance/reference_path likewise
        self._corridor_sent: np.ndarray | None = None  # the last corridor array decoded, and its decoding
        self._corridor_wired = np.zeros((0, 2))
        self._need_sent_ns: int | None = None  # the stamp of the last mpc/thrust_need handed to guidance

    def measure(self) -> PlantOutput:
        """The plant's measurement of the due step (raises PlantDiverged when not finite)."""
        return self.plant.measure()

    def respond(self, out: PlantOutput) -> StepRecord:
        """Guidance, navigation and MPC answer the measurement; the command goes to the plant."""
        t, m = out.stamp_ns, out.measurement
        eta_w, nu_w, tau_w = wire_pose(m.eta), wire_body(m.nu), wire_body(m.tau)
        rec = StepRecord()
        need = self.mpc.last_need
        # mpc/thrust_need of the last step, as the node publishes it: once per new need (guidance
        # checks each once; a need kept from long ago must not be checked again further on)
        if self.guidance is not None and need is not None and self.mpc.last_need_stamp_ns != self._need_sent_ns \
                and all_finite(need.need):
            self._need_sent_ns = self.mpc.last_need_stamp_ns
            rec.abort_change = self.guidance.step_thrust_need(wire_body(need.need), self.mpc.last_need_stamp_ns)
        nav = self.navigation
        outputs = [nav.on_pose(StampedInput(t, self.map_frame, eta_w), t),
                   nav.on_twist(StampedInput(t, self.base_frame, nu_w), t),
                   nav.on_thrust(StampedInput(t, self.base_frame, tau_w), t)]
        if self.guidance is not None:
            rec.reference = self.guidance.step_pose(PoseInput(t, self.map_frame, eta_w), t)
            if rec.reference is not None and not rec.reference.repeat:
                self._take_guidance_outputs(t, rec.reference)
            if rec.reference is not None:
                outputs.append(nav.on_reference(StampedInput(t, self.map_frame, wire_pose(rec.reference.eta_ref)), t))
        for nav_out in outputs:
            if nav_out is None:
                continue
            rec.navigation.append(nav_out)
            answer = self.mpc.step(self.mpc.inputs(nav_out.nav, self.berth_psi_ned), t)
            if answer is None:
                continue
            rec.answers.append((answer, nav_out))
            self.plant.offer_command(CommandInput(answer.stamp_ns, self.base_frame, wire_body(answer.u)))
        if self.guidance is not None:
            rec.mission_change = self.guidance.step_twist(TwistInput(t, self.base_frame, nu_w))
        return rec

    def _take_guidance_outputs(self, t: int, ref: ReferenceOutput) -> None:
        """guidance/corridor and guidance/speed_limit of step ``t`` as the MPC node receives them."""
        safety = self.guidance.safety
        if safety is not None and safety.settings.corridor_enabled:  # Point32 on the wire: float32
            self.corridor = Stamped(t, self._wire_corridor(self.guidance.last_corridor))
            self.mpc.offer("corridor", self.corridor, t)
        self._speed_limit = Stamped(t, np.array(ref.speed_limit_mps, dtype=float))
        self.mpc.offer("speed_limit", self._speed_limit, t)
        # guidance/reference_path reaches the MPC node only when it follows a trajectory (it
        # subscribes then): each pose through a PoseStamped, its time from its own stamp
        path = self.guidance.reference_path() if self.mpc.controller.settings.reference_mode == "trajectory" else None
        if path is not None:
            times = [j * ref.path_step_ns / NS for j in range(len(path))]
            self._reference_path = Stamped(t, np.column_stack([times, wire_path(path)]))
            self.mpc.offer("reference_path", self._reference_path, t)

    def _wire_corridor(self, corridor: np.ndarray | None) -> np.ndarray:
        """The corridor's vertices as the MPC node decodes them (float32 points), read-only; a
        reused corridor (the same read-only array guidance answered before) has the same values,
        so its decoded copy is kept rather than converted on every step."""
        if corridor is not None and corridor is self._corridor_sent and not corridor.flags.writeable:
            return self._corridor_wired
        vertices = corridor if corridor is not None else np.zeros((0, 2))
        wired = vertices.astype(np.float32).astype(float)
        wired.flags.writeable = False
        self._corridor_sent, self._corridor_wired = corridor, wired
        return wired

    def finish_step(self) -> None:
        """Integrate the step with the command the plant accepted (or holds)."""
        self.plant.finish_step()


def fixed_reference_loop(vessel: Vessel, settings: MpcSettings, reference_ned: np.ndarray, *,
                         x0: np.ndarray | None = None, disturbances: DisturbanceSettings | None = None,
                         noise: NoiseSettings | None = None, estimator: EstimatorSettings | None = None,
                         model_options: ModelOptions | None = None, dt_s: float = 0.1,
                         seed: int = 0) -> ControlLoop:
    """Plant, navigation (fixed reference) and MPC blocks as the graph's nodes would build them
    from config/ship_gnc.yaml with these values in place of the defaults."""
    ts = settings.sample_time_s
    x0 = np.zeros(9) if x0 is None else np.asarray(x0, dtype=float)
    plant_cfg = replace(plant_settings(node_defaults("plant"), "closed loop"), step_period_s=ts,
                        integration_dt_s=min(dt_s, ts), start_eta=x0[:3].copy(),
                        model=model_options or ModelOptions(), disturbances=disturbances or DisturbanceSettings(),
                        noise=noise or NoiseSettings(), seed=seed, command_timeout_s=1e9)
    plant = PlantBlock(plant_cfg, ShipModel(vessel, model_options), x0=x0)
    nav_cfg = navigation_settings(node_defaults("navigation"), "closed loop")
    nav_cfg = replace(nav_cfg, reference_mode="fixed", fixed_reference_ned=np.asarray(reference_ned, dtype=float),
                      estimator_enabled=estimator is not None, estimator=estimator or nav_cfg.estimator)
    ekf = ShipEkf(vessel, estimator) if estimator is not None else None
    navigation = NavigationBlock(nav_cfg, ekf, TIME_MAX_NS,
                                 thrust_bound(vessel.thrusters.min_force, vessel.thrusters.max_force))
    mpc = MpcBlock(MpcController(vessel, settings), TIME_MAX_NS, TIME_MAX_NS)
    return ControlLoop(plant, navigation, mpc, None, plant_cfg.map_frame, plant_cfg.base_frame)


@dataclass
class ClosedLoopRun:
    """Time series of one run, sampled at the control period (SI, NED/FRD)."""

    times_s: list[float] = field(default_factory=list)
    eta: list[np.ndarray] = field(default_factory=list)  # true pose
    nu: list[np.ndarray] = field(default_factory=list)  # true velocity
    tau_cmd: list[np.ndarray] = field(default_factory=list)
    tau: list[np.ndarray] = field(default_factory=list)  # actual thrust
    solve_times_s: list[float] = field(default_factory=list)
    statuses: list[str] = field(default_factory=list)
    slack: list[float] = field(default_factory=list)

    def array(self, name: str) -> np.ndarray:
        """One series as an array."""
        return np.array(getattr(self, name))


def simulate(vessel: Vessel, settings: MpcSettings, reference_ned: np.ndarray, duration_s: float, *,
             x0: np.ndarray | None = None, disturbances: DisturbanceSettings | None = None,
             noise: NoiseSettings | None = None, estimator: EstimatorSettings | None = None,
             model_options: ModelOptions | None = None, dt_s: float = 0.1, seed: int = 0) -> ClosedLoopRun:
    """Run the loop for ``duration_s`` towards a fixed reference pose ``[N, E, psi]``."""
    loop = fixed_reference_loop(vessel, settings, reference_ned, x0=x0, disturbances=disturbances, noise=noise,
                                estimator=estimator, model_options=model_options, dt_s=dt_s, seed=seed)
    run = ClosedLoopRun()
    for _ in range(int(round(duration_s / settings.sample_time_s))):
        out = loop.measure()
        rec = loop.respond(out)
        m = out.measurement
        run.times_s.append(out.stamp_ns / NS)
        run.eta.append(m.eta_true)
        run.nu.append(m.nu_true)
        run.tau.append(m.tau)
        answer = rec.answers[-1][0] if rec.answers else None
        step = answer.step if answer is not None else None
        run.tau_cmd.append(answer.u if answer is not None else np.zeros(3))
        run.solve_times_s.append(step.solve_time_s if step is not None else 0.0)
        run.statuses.append(step.status if step is not None else (answer.rejected or "none") if answer else "none")
        run.slack.append(step.slack if step is not None else 0.0)
        loop.finish_step()
    return run


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of one DOF."""

    overshoot_pct: float  # beyond the reference, as a share of the step
    rise_time_s: float  # from 10 % to 90 % of the step (nan if never reached)
    final_error: float  # reference minus final value (m or rad)


def step_metrics(times_s: np.ndarray, series: np.ndarray, start: float, target: float) -> StepMetrics:
    """Overshoot, 10-90 % rise time and final error of a step from ``start`` to ``target``."""
    step = target - start
    progress = (series - start) / step
    over = max(0.0, float(np.max(progress)) - 1.0) * 100.0
    t10 = np.nonzero(progress >= 0.1)[0]
    t90 = np.nonzero(progress >= 0.9)[0]
    rise = float(times_s[t90[0]] - times_s[t10[0]]) if t10.size and t90.size else math.nan
    return StepMetrics(over, rise, float(target - series[-1]))


def converged(run: ClosedLoopRun, reference_ned: np.ndarray, position_m: float, heading_rad: float) -> bool:
    """Final pose within the tolerances and nothing non-finite on the way."""
    eta = run.array("eta")
    if not np.all(np.isfinite(eta)):
        return False
    err = eta[-1] - reference_ned
    heading = abs(math.remainder(float(err[2]), 2.0 * math.pi))
    return bool(math.hypot(err[0], err[1]) < position_m and heading < heading_rad)
