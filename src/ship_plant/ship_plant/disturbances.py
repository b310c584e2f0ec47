"""Disturbances of the plant: ocean current, wind, the thesis's bias b, measurement noise.

Everything is off by default.  Directions follow nautical convention (clockwise from
north): a current is given by where it sets *toward*, a wind by where it blows *from*.
Random processes draw from their own seeded generators, so runs repeat exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common.frames import wrap_angle
from ship_gnc_model.dynamics import Environment


@dataclass(frozen=True)
class DisturbanceSettings:
    """Environmental disturbances (SI units, NED)."""

    current_speed_mps: float = 0.0
    current_set_toward_rad: float = 0.0
    current_variation_sigma_mps: float = 0.0  # std of a 1st-order Gauss-Markov speed variation
    current_variation_time_constant_s: float = 600.0
    wind_speed_mps: float = 0.0
    wind_from_rad: float = 0.0
    air_density_kg_m3: float = 1.226
    bias_ned: np.ndarray = field(default_factory=lambda: np.zeros(3))  # b of thesis (2.30)


@dataclass(frozen=True)
class NoiseSettings:
    """Zero-mean Gaussian noise on the published measurements (standard deviations, SI)."""

    enabled: bool = False
    position_sigma_m: float = 0.0
    heading_sigma_rad: float = 0.0
    velocity_sigma_mps: float = 0.0
    yaw_rate_sigma_radps: float = 0.0


class DisturbanceProcess:
    """Produces the :class:`Environment` for each integration step.

    The current speed is ``V = V_mean + dV`` with ``dV`` a first-order Gauss-Markov
    process (Fossen 2021, sec. 10.3.1), discretised exactly over each step.
    """

    def __init__(self, settings: DisturbanceSettings, rng: np.random.Generator) -> None:
        self.settings = settings
        self._rng = rng
        self._delta_speed = 0.0
        s = settings
        toward = s.wind_from_rad + math.pi
        self._wind = (s.wind_speed_mps * math.cos(toward), s.wind_speed_mps * math.sin(toward))
        self._bias = tuple(float(v) for v in s.bias_ned)
        self._cached = self._make_environment()

    def environment(self) -> Environment:
        """The disturbances in force now."""
        return self._cached

    def _make_environment(self) -> Environment:
        s = self.settings
        speed = s.current_speed_mps + self._delta_speed
        current = (speed * math.cos(s.current_set_toward_rad), speed * math.sin(s.current_set_toward_rad))
        return Environment(current_ned_mps=current, wind_ned_mps=self._wind,
                           air_density_kg_m3=s.air_density_kg_m3, bias_ned=self._bias)

    def advance(self, dt: float) -> None:
        """Move the random processes on by ``dt`` seconds."""
        s = self.settings
        if s.current_variation_sigma_mps <= 0.0:
            return
        phi = math.exp(-dt / s.current_variation_time_constant_s)
        self._delta_speed = phi * self._delta_speed + s.current_variation_sigma_mps * math.sqrt(
            1.0 - phi * phi) * float(self._rng.standard_normal())
        self._cached = self._make_environment()


class MeasurementNoise:
    """Adds seeded Gaussian noise to pose ``eta`` and body velocity ``nu`` (NED/FRD)."""

    def __init__(self, settings: NoiseSettings, rng: np.random.Generator) -> None:
        self.settings = settings
        self._rng = rng
        s = settings
        self._sigma_eta = np.array([s.position_sigma_m, s.position_sigma_m, s.heading_sigma_rad])
        self._sigma_nu = np.array([s.velocity_sigma_mps, s.velocity_sigma_mps, s.yaw_rate_sigma_radps])

    def apply(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Noisy copies of ``eta`` and ``nu``; unchanged copies when noise is off."""
        if not self.settings.enabled:
            return eta.copy(), nu.copy()
        eta_m = eta + self._sigma_eta * self._rng.standard_normal(3)
        eta_m[2] = wrap_angle(float(eta_m[2]))
        nu_m = nu + self._sigma_nu * self._rng.standard_normal(3)
        return eta_m, nu_m
