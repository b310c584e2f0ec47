"""The control loop in one process, without ROS: plant -> navigation -> MPC -> plant.

The same pure blocks the nodes wrap (PlantSimulator, ShipEkf, StateGenerator,
MpcController), stepped at the control period.  Used for parameter studies that need
many runs (the bias bisection), for benchmarks, and as the reference the multi-process
graph must reproduce.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common.vessel import Vessel
from ship_mpc.controller import MpcController, MpcSettings
from ship_navigation.estimator import EstimatorSettings, ShipEkf
from ship_navigation.state_generator import StateGenerator, reference_in_vessel_frame
from ship_plant.disturbances import DisturbanceSettings, NoiseSettings
from ship_plant.model import ModelOptions, ShipModel
from ship_plant.simulator import PlantSimulator

NS = 1_000_000_000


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
    ts = settings.sample_time_s
    sim = PlantSimulator(ShipModel(vessel, model_options), min(dt_s, ts), np.zeros(9) if x0 is None else x0,
                         disturbances, noise, seed)
    mpc = MpcController(vessel, settings)
    generator = StateGenerator()
    ekf = ShipEkf(vessel, estimator) if estimator is not None else None
    run = ClosedLoopRun()
    started = False
    for k in range(int(round(duration_s / ts))):
        m = sim.measure()
        stamp = k * round(ts * NS)
        eta, nu = (ekf.update(stamp, m.eta, m.nu, m.tau) if ekf else (m.eta, m.nu))
        state = generator.update(stamp, eta, nu, m.tau)
        if not started:
            mpc.reset(m.tau)
            started = True
        step = mpc.step(state, reference_in_vessel_frame(reference_ned, eta))
        run.times_s.append(sim.time_s)
        run.eta.append(m.eta_true)
        run.nu.append(m.nu_true)
        run.tau.append(m.tau)
        run.tau_cmd.append(step.u)
        run.solve_times_s.append(step.solve_time_s)
        run.statuses.append(step.status)
        run.slack.append(step.slack)
        sim.advance(step.u, ts)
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
