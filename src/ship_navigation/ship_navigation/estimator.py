"""Extended Kalman filter on the ship model with a slowly varying bias and current. No ROS.

State ``s = [N, E, psi, u, v, r, b_N, b_E, b_psi, c_N, c_E]``: pose (NED), body velocity
(FRD over ground), the thesis's bias ``b`` of (2.30), which stands for wind and model error,
and the current ``c`` (NED, m/s), both random walks.  Process model: the one vessel model,
:class:`ship_gnc_model.dynamics.ShipModel` (thesis 2.27-2.30 with Coriolis and quadratic
damping, no wind: ``b`` takes its place) with the current in the relative velocity, the bias
added as ``R(psi)^T b``, and ``b_dot = w_b``, ``c_dot = w_c``.  The filter's vessel may differ
from the plant's: ``model_damping_scale`` and ``model_added_mass_scale`` scale its damping
and added mass (:func:`ship_gnc_model.vessel.scaled_vessel`; 1 and 1: the plant's own model).

Why a current and not only a force: the force of a current on a hull turns with the
heading (the damping is anisotropic, the Munk moment grows with the drift angle), so in a
turn an earth-fixed force stops explaining it, and a filter that trusts its model drifts
off by metres (7 m after a 125 degree turn in 0.5 m/s, next to the quay).  Where the
ship does not turn, force and current explain the same drift and the filter splits it as
their covariances say; a turn tells them apart.

Measurements it cannot believe are not fused (the filter must never lock itself out):

* **innovation gate**: a measurement whose innovation lies more than
  ``innovation_gate_sigma`` standard deviations (Mahalanobis distance under ``P + R``) from
  the prediction is not fused; the step is answered with the prediction (counted ``gated``).
  One accepted twist of 26 m/s at -0.76 rad/s on a ferry sailing at 3 m/s (every value
  within the ship's physical bounds) drove the filter to NaN for good, and navigation stayed
  silent for the rest of the run (the input fuzzer, CI);
  A correction that is not finite, or whose innovation covariance is singular, is not fused
  either (counted the same);
* **restart**: after ``gate_restart_steps`` measurements in a row not fused (a real jump, or
  a filter that went wrong), and at once whenever the prediction is not finite, the filter
  starts again from the measurement (counted ``restarts``), as on its first one.

The measured thrust ``tau`` is the input, taken linear between the two samples.  Pose and
velocity are measured (``H = [I_6, 0]``).  Prediction integrates the mean with RK4 over
``integration_dt_s`` sub-steps and the covariance over the same sub-steps with one Jacobian,
taken at the start of the interval (:mod:`ship_navigation.process_model`: both on the vessel
model's one right-hand side, compiled by numba for the direct simulator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_gnc_common.frames import wrap_angle
from ship_gnc_common.param_specs import MAX_SUBSTEPS
from ship_gnc_model.dynamics import Environment, ShipModel
from ship_gnc_model.vessel import Vessel, scaled_vessel
from ship_navigation.process_model import STATES, compiled_process_model, jacobian, predict_mean


@dataclass(frozen=True)
class EstimatorSettings:
    """Noise model of the filter (standard deviations, SI)."""

    integration_dt_s: float
    position_sigma_m: float
    heading_sigma_rad: float
    velocity_sigma_mps: float
    yaw_rate_sigma_radps: float
    acceleration_sigma_mps2: float
    yaw_acceleration_sigma_radps2: float
    bias_force_sigma: float  # N / sqrt(s)
    bias_moment_sigma: float  # N*m / sqrt(s)
    initial_bias_sigma_n: float
    initial_bias_moment_sigma_nm: float
    current_sigma: float = 1e-3  # m/s / sqrt(s): random walk of the current
    initial_current_sigma_mps: float = 1.0
    model_damping_scale: float = 1.0  # the filter's D and d = this x the vessel's (model mismatch)
    model_added_mass_scale: float = 1.0  # the filter's M_A = this x the vessel's
    innovation_gate_sigma: float = 100.0  # a measurement this many sigmas off the prediction is not fused
    gate_restart_steps: int = 3  # gated measurements in a row after which the filter starts again from one


class ShipEkf:
    """The filter; :meth:`update` once per measurement, returning the estimate."""

    def __init__(self, vessel: Vessel, settings: EstimatorSettings, compiled: bool = False) -> None:
        self.settings = s = settings
        self.model_vessel = scaled_vessel(vessel, s.model_damping_scale, s.model_added_mass_scale)
        self._model = ShipModel(self.model_vessel)
        self._rho = Environment().air_density_kg_m3  # no wind in the filter's model: unused by the rates
        self._eye = np.eye(STATES)
        self._eye.flags.writeable = False
        # the process model compiled by numba when asked and installed (the same bits, tested)
        kernels = compiled_process_model() if compiled else None
        self._mean, self._jac = kernels if kernels is not None else (predict_mean, jacobian)
        self._r = np.diag(np.array([s.position_sigma_m, s.position_sigma_m, s.heading_sigma_rad,
                                    s.velocity_sigma_mps, s.velocity_sigma_mps, s.yaw_rate_sigma_radps]) ** 2)
        # continuous white-noise intensities: accelerations on nu, random walk on b
        self._q = np.diag(np.concatenate([
            np.zeros(3),
            [s.acceleration_sigma_mps2**2, s.acceleration_sigma_mps2**2, s.yaw_acceleration_sigma_radps2**2],
            [s.bias_force_sigma**2, s.bias_force_sigma**2, s.bias_moment_sigma**2],
            [s.current_sigma**2, s.current_sigma**2]]))
        self.x: np.ndarray | None = None
        self.p: np.ndarray | None = None
        self._tau_prev: np.ndarray | None = None
        self._time_ns: int | None = None
        self.gated = 0  # measurements not fused (beyond the innovation gate)
        self.restarts = 0  # starts from a measurement after the first one
        self.largest_fused_sigma = 0.0  # the largest innovation (Mahalanobis distance) fused
        self._gated_in_a_row = 0

    def _jacobian(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``d s_dot / d s`` at ``x`` under the thrust ``tau`` (:func:`process_model.jacobian`)."""
        o = self._model.options
        return self._jac(tuple(x.tolist()), tuple(tau.tolist()), self._rho, self._model.constants, o.coriolis,
                         o.thruster_rate_limit)

    def update(self, stamp_ns: int, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fuse one measurement; returns the estimated ``(eta, nu)``."""
        z = np.concatenate([eta, nu])
        tau = np.asarray(tau, dtype=float)
        if self.x is None:
            self._start(z)
        elif not self._predict((stamp_ns - self._time_ns) / 1e9, self._tau_prev, tau):
            self._restart(z)
        elif self._correct(z):
            self._gated_in_a_row = 0
        else:
            self.gated += 1
            self._gated_in_a_row += 1
            if self._gated_in_a_row >= self.settings.gate_restart_steps:
                self._restart(z)
        self._time_ns, self._tau_prev = stamp_ns, tau.copy()
        return self.x[0:3].copy(), self.x[3:6].copy()

    def _start(self, z: np.ndarray) -> None:
        """The state from the measurement ``z`` (bias and current zero), its covariance the
        measurement noise and the initial uncertainties."""
        s = self.settings
        self.x = np.concatenate([z, np.zeros(STATES - 6)])
        self.p = np.diag(np.concatenate([np.diag(self._r),
                                         [s.initial_bias_sigma_n**2, s.initial_bias_sigma_n**2,
                                          s.initial_bias_moment_sigma_nm**2],
                                         [s.initial_current_sigma_mps**2] * 2]))
        self._gated_in_a_row = 0

    def _restart(self, z: np.ndarray) -> None:
        self.restarts += 1
        self._start(z)

    @property
    def bias(self) -> np.ndarray:
        """Estimated earth-fixed bias ``b`` [N, N, N*m]."""
        return np.zeros(3) if self.x is None else self.x[6:9].copy()

    @property
    def current(self) -> np.ndarray:
        """Estimated current ``c`` [north, east] (m/s, the direction it sets toward)."""
        return np.zeros(2) if self.x is None else self.x[9:11].copy()

    def _predict(self, duration_s: float, tau0: np.ndarray, tau1: np.ndarray) -> bool:
        """Propagate mean and covariance over ``duration_s``; False (nothing changed) when
        the result is not finite."""
        if duration_s <= 0.0:
            return True
        # at most MAX_SUBSTEPS (a long gap between measurements is predicted in longer sub-steps,
        # never in 10^8 of them: a hostile or wrong stamp must not stall the node)
        steps = min(max(1, math.ceil(duration_s / self.settings.integration_dt_s - 1e-9)), MAX_SUBSTEPS)
        h = duration_s / steps
        x, p = self.x, self.p
        # one Jacobian per prediction, at the start with the mid-interval thrust: the covariance
        # needs the linearisation, not its every sub-step (the mean still takes RK4 sub-steps);
        # 12 model evaluations a step instead of 12 per sub-step
        f_jac = self._jacobian(x, 0.5 * (tau0 + tau1))
        phi = self._eye + f_jac * h + 0.5 * (f_jac @ f_jac) * h * h
        phi_t = phi.T
        q_h = self._q * h
        for _ in range(steps):
            p = phi @ p @ phi_t + q_h
        o = self._model.options
        x = np.array(self._mean(tuple(x.tolist()), tuple(tau0.tolist()), tuple(tau1.tolist()), h, steps, self._rho,
                                self._model.constants, o.coriolis, o.thruster_rate_limit))
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
            return False
        x[2] = wrap_angle(float(x[2]))
        self.x, self.p = x, 0.5 * (p + p.T)
        return True

    def _correct(self, z: np.ndarray) -> bool:
        """Fuse ``z``; False (nothing changed) when it lies beyond the innovation gate or the
        correction is not finite."""
        innovation = z - self.x[:6]
        innovation[2] = wrap_angle(float(innovation[2]))
        s_mat = self.p[:6, :6] + self._r
        try:
            gain = np.linalg.solve(s_mat, self.p[:6, :]).T  # P H^T S^-1
            distance = math.sqrt(max(float(innovation @ np.linalg.solve(s_mat, innovation)), 0.0))
        except np.linalg.LinAlgError:
            return False
        if not distance <= self.settings.innovation_gate_sigma:  # NaN too
            return False
        x = self.x + gain @ innovation
        x[2] = wrap_angle(float(x[2]))
        i_kh = self._eye.copy()
        i_kh[:, :6] -= gain
        # Joseph form keeps P symmetric positive definite
        p = i_kh @ self.p @ i_kh.T + gain @ self._r @ gain.T
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
            return False
        self.x, self.p = x, p
        self.largest_fused_sigma = max(self.largest_fused_sigma, distance)
        return True
