"""The plant as a discrete-time block: hold a command, integrate, measure (no ROS)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_gnc_common.frames import wrap_angle
from ship_gnc_common.stamps import all_finite
from ship_gnc_model.dynamics import STATE_SIZE, ShipModel
from ship_plant.disturbances import (
    DisturbanceProcess,
    DisturbanceSettings,
    MeasurementNoise,
    NoiseSettings,
)


@dataclass(frozen=True)
class Measurement:
    """What the plant publishes at one instant (NED/FRD, SI)."""

    time_s: float
    eta: np.ndarray  # measured [N, E, psi]
    nu: np.ndarray  # measured [u, v, r]
    tau: np.ndarray  # actual thruster force [X, Y, N] (thruster feedback, noise-free)
    eta_true: np.ndarray
    nu_true: np.ndarray


class PlantSimulator:
    """Integrates :class:`ShipModel` with RK4 at ``dt_s`` under zero-order-held commands.

    Random generators for the disturbance process and the measurement noise are
    spawned from one seed, so two simulators with the same seed and commands agree
    to the last bit.
    """

    def __init__(self, model: ShipModel, dt_s: float, x0: np.ndarray,
                 disturbances: DisturbanceSettings | None = None,
                 noise: NoiseSettings | None = None, seed: int = 0, compiled: bool = False) -> None:
        if dt_s <= 0.0:
            raise ValueError(f"integration step dt must be > 0 s, got {dt_s}")
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (STATE_SIZE,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial state must be {STATE_SIZE} finite numbers, got {x0}")
        self.model = model
        self.dt_s = dt_s
        self.compiled = compiled  # numba's RK4 where it applies (same results; compiling costs ~2 s once)
        self.x = x0.copy()
        self.x[2] = wrap_angle(float(self.x[2]))
        self.time_s = 0.0
        process_rng, noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        self._disturbances = DisturbanceProcess(disturbances or DisturbanceSettings(), process_rng)
        self._noise = MeasurementNoise(noise or NoiseSettings(), noise_rng)

    def advance(self, tau_cmd: np.ndarray, duration_s: float) -> None:
        """Hold ``tau_cmd`` (FRD, saturated here) for ``duration_s`` seconds of sim time."""
        tau_cmd = np.asarray(tau_cmd, dtype=float)
        if tau_cmd.shape != (3,) or not all_finite(tau_cmd):
            raise ValueError(f"thrust command must be 3 finite numbers, got {tau_cmd}")
        command = self.model.saturate_floats(tau_cmd.tolist())
        steps = max(math.ceil(duration_s / self.dt_s - 1e-9), 0)
        if steps == 0:
            return
        h = duration_s / steps
        x = self.x.tolist()  # float64: the same Python floats
        process = self._disturbances
        if process.settings.current_variation_sigma_mps > 0.0:  # the current changes every sub-step
            for _ in range(steps):
                x = self.model.rk4(x, command, h, 1, process.environment())
                process.advance(h)
        else:  # one environment for the whole hold: all sub-steps in one call (numba's, where compiled)
            x = self.model.rk4(x, command, h, steps, process.environment(), compiled=self.compiled)
        x[2] = wrap_angle(x[2])
        self.x = np.array(x)
        self.time_s += duration_s

    def measure(self) -> Measurement:
        """The measurement now (noise drawn once per call)."""
        eta, nu = self.x[0:3].copy(), self.x[3:6].copy()
        eta_m, nu_m = self._noise.apply(eta, nu)
        return Measurement(self.time_s, eta_m, nu_m, self.x[6:9].copy(), eta, nu)
