"""3-DOF nonlinear ship model with thruster dynamics (thesis 2.27-2.33), NED/FRD.

State ``x = [N, E, psi, u, v, r, tau_X, tau_Y, tau_N]`` (m, m, rad, m/s, m/s, rad/s,
N, N, N*m): position and heading in NED, body velocity in FRD, and the actual
thruster force, which lags the command (2.31).

Kinetics, thesis (2.28) with the relative velocity ``nu_r = nu - nu_c``
(Fossen 2021, sec. 10.3, irrotational current constant in NED)::

    M_RB nu_dot + M_A nu_r_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D nu_r + d(nu_r)
        = tau + tau_wind + R(psi)^T b

with ``d(nu_r) = [X_|u|u |u_r| u_r, Y_|v|v |v_r| v_r, N_|r|r |r| r]`` the quadratic
damping that bounds the top speed, and ``b`` the thesis's constant earth-fixed bias (2.30).
Because ``nu_c`` is constant in NED, its body-frame derivative is ``[r v_c, -r u_c, 0]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_gnc_common.vessel import Vessel

STATE_SIZE = 9


@dataclass(frozen=True)
class Environment:
    """Disturbances held constant over one integration step (NED, SI).

    Plain float tuples, because the integrator's hot path reads them element by element.
    """

    current_ned_mps: tuple[float, float] = (0.0, 0.0)
    wind_ned_mps: tuple[float, float] = (0.0, 0.0)  # velocity of the air (where it blows toward)
    air_density_kg_m3: float = 1.226
    bias_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)  # b of thesis 2.30: N, N, N*m


@dataclass(frozen=True)
class ModelOptions:
    """Switches of the model's terms; the defaults are the full model."""

    coriolis: bool = True
    quadratic_damping: bool = True
    thruster_rate_limit: bool = False


class ShipModel:
    """Right-hand side ``x_dot = f(x, tau_cmd, env)`` of the plant, set up once per vessel."""

    def __init__(self, vessel: Vessel, options: ModelOptions | None = None) -> None:
        self.vessel = vessel
        self.options = options or ModelOptions()
        self._m_inv = np.linalg.inv(vessel.mass_matrix)
        self._m_rb = vessel.rigid_body_mass_matrix
        self._m_a = vessel.added_mass_matrix
        self._d = vessel.damping_matrix
        self._dq = vessel.quadratic_damping if self.options.quadratic_damping else np.zeros(3)
        th = vessel.thrusters
        self._inv_t = 1.0 / th.time_constants_s
        self._u_low, self._u_high, self._rate = th.min_force, th.max_force, th.max_rate
        self._u_low_l = np.asarray(self._u_low, dtype=float).tolist()  # saturate_floats' limits
        self._u_high_l = np.asarray(self._u_high, dtype=float).tolist()
        # Flat float copies for derivative_fast (3x3 matrices row-major as 9-lists).
        self._dl = [float(v) for v in self._d.ravel()]
        self._dql = [float(v) for v in self._dq]
        self._mal = [float(v) for v in self._m_a.ravel()]
        self._m_inv_l = [float(v) for v in self._m_inv.ravel()]
        self._inv_tl = [float(v) for v in self._inv_t]
        self._rate_l = [float(v) for v in self._rate]
        self._cor = (float(self._m_rb[0, 0]), float(self._m_rb[1, 2]), float(self._m_a[0, 0]),
                     float(self._m_a[1, 1]), float(self._m_a[1, 2]))

    def saturate(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Command saturation sat(u_low, u, u_high) of thesis (2.33)."""
        return np.clip(tau_cmd, self._u_low, self._u_high)

    def saturate_floats(self, tau_cmd: list[float]) -> list[float]:
        """:meth:`saturate` of three finite Python floats, as np.clip picks for floats
        (``x > low ? x : low``, then ``< high``): three numbers cost less without numpy."""
        out = []
        for v, lo, hi in zip(tau_cmd, self._u_low_l, self._u_high_l):
            v = v if v > lo else lo
            out.append(v if v < hi else hi)
        return out

    def wind_force(self, psi: float, nu: np.ndarray, env: Environment) -> np.ndarray:
        """Fossen's (2021, sec. 10.1) wind model with constant coefficients, FRD body frame.

        ``X = -q c_x cos(g) A_F``, ``Y = q c_y sin(g) A_L``, ``N = q c_n sin(2g) A_L L``
        with ``q = rho_a V_rw^2 / 2`` and angle of attack ``g = -atan2(v_rw, u_rw)``.
        """
        wx, wy = float(env.wind_ned_mps[0]), float(env.wind_ned_mps[1])
        if wx == 0.0 and wy == 0.0:
            return np.zeros(3)
        c, s = math.cos(psi), math.sin(psi)
        u_rw = nu[0] - (c * wx + s * wy)
        v_rw = nu[1] - (-s * wx + c * wy)
        q = 0.5 * env.air_density_kg_m3 * (u_rw * u_rw + v_rw * v_rw)
        gamma = -math.atan2(v_rw, u_rw)
        w = self.vessel.windage
        return q * np.array([
            -w.cx * math.cos(gamma) * w.frontal_area_m2,
            w.cy * math.sin(gamma) * w.lateral_area_m2,
            w.cn * math.sin(2.0 * gamma) * w.lateral_area_m2 * self.vessel.length_m,
        ])

    def derivative(self, x: np.ndarray, tau_cmd_sat: np.ndarray, env: Environment) -> np.ndarray:
        """``x_dot`` for an already saturated command ``tau_cmd_sat`` (FRD, N and N*m)."""
        return np.array(self.derivative_fast([float(v) for v in x], [float(v) for v in tau_cmd_sat], env))

    def derivative_fast(self, x: list[float], tau_cmd_sat: list[float], env: Environment) -> list[float]:
        """:meth:`derivative` on plain floats, the integrator's hot path.

        Small numpy arrays cost more in call overhead than the arithmetic they do, so the
        3x3 products are written out element by element (row-major flat copies).
        """
        _, _, psi, u, v, r, t_x, t_y, t_n = x
        c, s = math.cos(psi), math.sin(psi)
        cn, ce = env.current_ned_mps[0], env.current_ned_mps[1]
        u_c, v_c = c * cn + s * ce, -s * cn + c * ce
        u_r, v_r = u - u_c, v - v_c
        b = env.bias_ned

        # Forces in FRD: thrust + R(psi)^T b - D nu_r - d(nu_r) - C(nu) + M_A nu_c_dot + wind
        d = self._dl
        f_x = t_x + c * b[0] + s * b[1] - (d[0] * u_r + d[1] * v_r + d[2] * r)
        f_y = t_y - s * b[0] + c * b[1] - (d[3] * u_r + d[4] * v_r + d[5] * r)
        f_n = t_n + b[2] - (d[6] * u_r + d[7] * v_r + d[8] * r)
        dq0, dq1, dq2 = self._dql
        f_x -= dq0 * abs(u_r) * u_r
        f_y -= dq1 * abs(v_r) * v_r
        f_n -= dq2 * abs(r) * r
        if env.wind_ned_mps[0] != 0.0 or env.wind_ned_mps[1] != 0.0:
            w = self.wind_force(psi, np.array([u, v, r]), env)
            f_x, f_y, f_n = f_x + w[0], f_y + w[1], f_n + w[2]
        if self.options.coriolis:
            m, mxg, a11, a22, a23 = self._cor
            # C_RB(nu) nu (thesis 2.29) and C_A(nu_r) nu_r (Fossen 2021, 6.3), both skew-symmetric
            f_x -= -(m * v + mxg * r) * r - (a22 * v_r + a23 * r) * r
            f_y -= m * u * r + a11 * u_r * r
            f_n -= (m * v + mxg * r) * u - m * u * v + (a22 * v_r + a23 * r) * u_r - a11 * u_r * v_r
        # M_A nu_c_dot, with nu_c_dot = [r v_c, -r u_c, 0] for a current constant in NED
        a = self._mal
        ncx, ncy = r * v_c, -r * u_c
        f_x += a[0] * ncx + a[1] * ncy
        f_y += a[3] * ncx + a[4] * ncy
        f_n += a[6] * ncx + a[7] * ncy

        mi = self._m_inv_l
        nu_dot_x = mi[0] * f_x + mi[1] * f_y + mi[2] * f_n
        nu_dot_y = mi[3] * f_x + mi[4] * f_y + mi[5] * f_n
        nu_dot_n = mi[6] * f_x + mi[7] * f_y + mi[8] * f_n

        it = self._inv_tl
        tdx = (tau_cmd_sat[0] - t_x) * it[0]  # (2.31)
        tdy = (tau_cmd_sat[1] - t_y) * it[1]
        tdn = (tau_cmd_sat[2] - t_n) * it[2]
        if self.options.thruster_rate_limit:
            rl = self._rate_l
            tdx = min(max(tdx, -rl[0]), rl[0])
            tdy = min(max(tdy, -rl[1]), rl[1])
            tdn = min(max(tdn, -rl[2]), rl[2])
        return [c * u - s * v, s * u + c * v, r, nu_dot_x, nu_dot_y, nu_dot_n, tdx, tdy, tdn]

    def kinetic_energy(self, x: np.ndarray) -> float:
        """0.5 nu^T M nu in joules: non-increasing with zero thrust and no current or wind."""
        nu = x[3:6]
        return 0.5 * float(nu @ self.vessel.mass_matrix @ nu)
