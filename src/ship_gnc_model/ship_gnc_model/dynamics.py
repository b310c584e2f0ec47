"""3-DOF nonlinear ship model with thruster dynamics (thesis 2.27-2.33), NED/FRD: written once.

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

**One source.** :func:`state_rates` is the right-hand side, a function of plain floats
(the 3x3 products written out element by element: on three numbers numpy's call overhead
costs more than the arithmetic), and :func:`rk4_steps` integrates it.  Both are marked
:func:`ship_gnc_common.compiled.jitable`: called from Python they are these Python functions
(the estimator, the plant's fallback and varying-current paths, the tests), and
:func:`compiled_rk4_steps` is ``numba.njit(rk4_steps)``, which compiles the same two functions
(no fast-math: IEEE operations in the written order, libm's sin, cos and atan2, so the same
bits as the Python path, tested).  Nothing else writes these equations: the MPC's linear
model (:mod:`ship_gnc_model.linear`), the thrust need's damping balance and the estimator's
process model all come from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from ship_gnc_common.compiled import compiled_or_none, jitable
from ship_gnc_model.vessel import Vessel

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

    def floats(self) -> tuple[float, float, float, float, float, float, float, float]:
        """``(c_N, c_E, b_X, b_Y, b_N, w_N, w_E, rho)``: the arguments :func:`state_rates` takes
        (formed once per environment: the plant reuses one for every step of a constant one)."""
        found = self.__dict__.get("_floats")
        if found is None:
            (cn, ce), (b0, b1, b2), (wn, we) = self.current_ned_mps, self.bias_ned, self.wind_ned_mps
            found = (float(cn), float(ce), float(b0), float(b1), float(b2), float(wn), float(we),
                     float(self.air_density_kg_m3))
            object.__setattr__(self, "_floats", found)  # a cache, not a field: frozen stays frozen
        return found


@dataclass(frozen=True)
class ModelOptions:
    """Switches of the model's terms; the defaults are the full model."""

    coriolis: bool = True
    quadratic_damping: bool = True
    thruster_rate_limit: bool = False


def model_constants(vessel: Vessel, options: ModelOptions) -> tuple[float, ...]:
    """The vessel's constants in the order :func:`state_rates` unpacks them (Python floats).

    D (9, row-major), d (3; zeros without quadratic damping), M_A's first two columns
    (6: the current's ``M_A nu_c_dot`` needs no third), M^-1 (9), 1/T (3), the Coriolis
    terms ``m, m x_g, X_u_dot, Y_v_dot, Y_r_dot`` (5: C_RB of thesis 2.29, C_A of Fossen
    6.3 for a ship symmetric port/starboard), the thrust rate limits (3) and the windage
    ``c_x, A_F, c_y, A_L, c_n, L`` (6: :func:`wind_load`'s last arguments).
    """
    m_inv = np.linalg.inv(vessel.mass_matrix)
    m_rb, m_a = vessel.rigid_body_mass_matrix, vessel.added_mass_matrix
    dq = vessel.quadratic_damping if options.quadratic_damping else np.zeros(3)
    th, w = vessel.thrusters, vessel.windage
    values = [*vessel.damping_matrix.ravel(), *dq, m_a[0, 0], m_a[0, 1], m_a[1, 0], m_a[1, 1], m_a[2, 0],
              m_a[2, 1], *m_inv.ravel(), *(1.0 / th.time_constants_s), m_rb[0, 0], m_rb[1, 2], m_a[0, 0],
              m_a[1, 1], m_a[1, 2], *th.max_rate, w.cx, w.frontal_area_m2, w.cy, w.lateral_area_m2, w.cn,
              vessel.length_m]
    return tuple(float(v) for v in values)


CONSTANTS_SIZE = 9 + 3 + 6 + 9 + 3 + 5 + 3 + 6


@jitable
def damping_terms(u_r, v_r, r, d0, d1, d2, d3, d4, d5, d6, d7, d8, dq0, dq1, dq2):
    """The hull's damping at the velocity through the water ``(u_r, v_r, r)``: the linear
    ``D nu_r`` (``d0..d8``: D row-major) and the quadratic ``d(nu_r)`` (``dq``), 3 + 3 floats."""
    return (d0 * u_r + d1 * v_r + d2 * r, d3 * u_r + d4 * v_r + d5 * r, d6 * u_r + d7 * v_r + d8 * r,
            dq0 * abs(u_r) * u_r, dq1 * abs(v_r) * v_r, dq2 * abs(r) * r)


@jitable
def wind_load(c, s, u, v, wn, we, rho, w_cx, w_af, w_cy, w_al, w_cn, length):
    """Fossen's (2021, sec. 10.1) wind model with constant coefficients, FRD (N, N, N*m).

    ``X = -q c_x cos(g) A_F``, ``Y = q c_y sin(g) A_L``, ``N = q c_n sin(2g) A_L L`` with
    ``q = rho_a V_rw^2 / 2`` and angle of attack ``g = -atan2(v_rw, u_rw)``; ``c, s``: cos and
    sin of the heading, ``wn, we``: the air's velocity (NED, where it blows toward)."""
    u_rw = u - (c * wn + s * we)
    v_rw = v - (-s * wn + c * we)
    q = 0.5 * rho * (u_rw * u_rw + v_rw * v_rw)
    gamma = -math.atan2(v_rw, u_rw)
    return (q * (-w_cx * math.cos(gamma) * w_af), q * (w_cy * math.sin(gamma) * w_al),
            q * (w_cn * math.sin(2.0 * gamma) * w_al * length))


@jitable
def state_rates(psi, u, v, r, t_x, t_y, t_n, cmd_x, cmd_y, cmd_n, cn, ce, b0, b1, b2, wn, we, rho, k,
                coriolis, rate_limit):
    """``x_dot`` (9 floats; the position rates first) for an already saturated command.

    ``psi .. t_n``: the state less its position (which no force depends on); ``cmd_*``: the
    saturated thrust command (FRD, N and N*m); ``cn .. rho``: :meth:`Environment.floats`;
    ``k``: :func:`model_constants`; ``coriolis``, ``rate_limit``: :class:`ModelOptions`.
    """
    (d0, d1, d2, d3, d4, d5, d6, d7, d8, dq0, dq1, dq2, a0, a1, a3, a4, a6, a7,
     mi0, mi1, mi2, mi3, mi4, mi5, mi6, mi7, mi8, it0, it1, it2, m, mxg, a11, a22, a23,
     rl0, rl1, rl2, w_cx, w_af, w_cy, w_al, w_cn, length) = k
    c, s = math.cos(psi), math.sin(psi)
    u_c, v_c = c * cn + s * ce, -s * cn + c * ce  # the current in body axes, R(psi)^T c
    u_r, v_r = u - u_c, v - v_c

    # Forces in FRD: thrust + R(psi)^T b - D nu_r - d(nu_r) + wind - C(nu) + M_A nu_c_dot
    l_x, l_y, l_n, q_x, q_y, q_n = damping_terms(u_r, v_r, r, d0, d1, d2, d3, d4, d5, d6, d7, d8, dq0, dq1, dq2)
    f_x = t_x + c * b0 + s * b1 - l_x
    f_y = t_y - s * b0 + c * b1 - l_y
    f_n = t_n + b2 - l_n
    f_x -= q_x
    f_y -= q_y
    f_n -= q_n
    if wn != 0.0 or we != 0.0:
        w_x, w_y, w_n = wind_load(c, s, u, v, wn, we, rho, w_cx, w_af, w_cy, w_al, w_cn, length)
        f_x, f_y, f_n = f_x + w_x, f_y + w_y, f_n + w_n
    if coriolis:
        # C_RB(nu) nu (thesis 2.29) and C_A(nu_r) nu_r (Fossen 2021, 6.3), both skew-symmetric
        f_x -= -(m * v + mxg * r) * r - (a22 * v_r + a23 * r) * r
        f_y -= m * u * r + a11 * u_r * r
        f_n -= (m * v + mxg * r) * u - m * u * v + (a22 * v_r + a23 * r) * u_r - a11 * u_r * v_r
    # M_A nu_c_dot, with nu_c_dot = [r v_c, -r u_c, 0] for a current constant in NED
    ncx, ncy = r * v_c, -r * u_c
    f_x += a0 * ncx + a1 * ncy
    f_y += a3 * ncx + a4 * ncy
    f_n += a6 * ncx + a7 * ncy

    tdx = (cmd_x - t_x) * it0  # (2.31)
    tdy = (cmd_y - t_y) * it1
    tdn = (cmd_n - t_n) * it2
    if rate_limit:
        tdx = min(max(tdx, -rl0), rl0)
        tdy = min(max(tdy, -rl1), rl1)
        tdn = min(max(tdn, -rl2), rl2)
    return (c * u - s * v, s * u + c * v, r,
            mi0 * f_x + mi1 * f_y + mi2 * f_n, mi3 * f_x + mi4 * f_y + mi5 * f_n, mi6 * f_x + mi7 * f_y + mi8 * f_n,
            tdx, tdy, tdn)


@jitable
def rk4_steps(x, cmd, h, steps, cn, ce, b0, b1, b2, wn, we, rho, k, coriolis, rate_limit):
    """``steps`` classical RK4 sub-steps of ``h`` seconds of :func:`state_rates` under a held
    command ``cmd`` (3, saturated) and a constant environment; ``x`` (9): the state.

    Returns the new state as a 9-tuple.  The state lives in nine local floats and each
    stage is written out (``x + h/2 k1`` ... ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)``, as
    :func:`ship_gnc_common.integrators.rk4_step` does it): no lists between the stages."""
    x0, x1, x2, x3, x4, x5, x6, x7, x8 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]
    cx, cy, cz = cmd[0], cmd[1], cmd[2]
    half = 0.5 * h
    sixth = h / 6.0
    for _ in range(steps):
        k1 = state_rates(x2, x3, x4, x5, x6, x7, x8, cx, cy, cz, cn, ce, b0, b1, b2, wn, we, rho, k, coriolis,
                         rate_limit)
        k2 = state_rates(x2 + half * k1[2], x3 + half * k1[3], x4 + half * k1[4], x5 + half * k1[5],
                         x6 + half * k1[6], x7 + half * k1[7], x8 + half * k1[8], cx, cy, cz, cn, ce, b0, b1, b2,
                         wn, we, rho, k, coriolis, rate_limit)
        k3 = state_rates(x2 + half * k2[2], x3 + half * k2[3], x4 + half * k2[4], x5 + half * k2[5],
                         x6 + half * k2[6], x7 + half * k2[7], x8 + half * k2[8], cx, cy, cz, cn, ce, b0, b1, b2,
                         wn, we, rho, k, coriolis, rate_limit)
        k4 = state_rates(x2 + h * k3[2], x3 + h * k3[3], x4 + h * k3[4], x5 + h * k3[5],
                         x6 + h * k3[6], x7 + h * k3[7], x8 + h * k3[8], cx, cy, cz, cn, ce, b0, b1, b2,
                         wn, we, rho, k, coriolis, rate_limit)
        x0 = x0 + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        x1 = x1 + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        x2 = x2 + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        x3 = x3 + sixth * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        x4 = x4 + sixth * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        x5 = x5 + sixth * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        x6 = x6 + sixth * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        x7 = x7 + sixth * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
        x8 = x8 + sixth * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8])
    return (x0, x1, x2, x3, x4, x5, x6, x7, x8)


@cache
def compiled_rk4():
    """``numba.njit(rk4_steps)`` (cached on disk beside this file), or None without numba."""
    return compiled_or_none(rk4_steps)


def warm_compiled_rk4() -> bool:
    """Load (or compile) :func:`compiled_rk4` for the argument types :meth:`ShipModel.rk4`
    passes, by one zero step; False without numba."""
    kernel = compiled_rk4()
    if kernel is None:
        return False
    kernel((0.0,) * STATE_SIZE, (0.0,) * 3, 0.1, 1, *Environment().floats(), (0.0,) * CONSTANTS_SIZE, True, False)
    return True


class ShipModel:
    """The model of one vessel: its constants once, and the equations of this module on them."""

    def __init__(self, vessel: Vessel, options: ModelOptions | None = None) -> None:
        self.vessel = vessel
        self.options = options or ModelOptions()
        self.constants = model_constants(vessel, self.options)
        th = vessel.thrusters
        self._u_low, self._u_high = th.min_force, th.max_force
        self._u_low_l = np.asarray(self._u_low, dtype=float).tolist()  # saturate_floats' limits
        self._u_high_l = np.asarray(self._u_high, dtype=float).tolist()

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

    def derivative(self, x: np.ndarray, tau_cmd_sat: np.ndarray, env: Environment) -> np.ndarray:
        """``x_dot`` for an already saturated command ``tau_cmd_sat`` (FRD, N and N*m)."""
        return np.array(self.derivative_fast([float(v) for v in x], [float(v) for v in tau_cmd_sat], env))

    def derivative_fast(self, x: list[float], tau_cmd_sat: list[float], env: Environment) -> list[float]:
        """:meth:`derivative` on plain floats: :func:`state_rates`."""
        o = self.options
        return list(state_rates(x[2], x[3], x[4], x[5], x[6], x[7], x[8], tau_cmd_sat[0], tau_cmd_sat[1],
                                tau_cmd_sat[2], *env.floats(), self.constants, o.coriolis, o.thruster_rate_limit))

    def rk4(self, x: list[float], command: list[float], h: float, steps: int, env: Environment,
            compiled: bool = False) -> list[float]:
        """``steps`` RK4 sub-steps of ``h`` (s) under a held, saturated ``command`` and a
        constant ``env``: :func:`rk4_steps`, compiled by numba when ``compiled`` and numba is
        installed (the same bits either way)."""
        o = self.options
        kernel = compiled_rk4() if compiled else None
        if kernel is None:
            return list(rk4_steps(x, command, h, steps, *env.floats(), self.constants, o.coriolis,
                                  o.thruster_rate_limit))
        return list(kernel(tuple(map(float, x)), tuple(map(float, command)), float(h), int(steps), *env.floats(),
                           self.constants, o.coriolis, o.thruster_rate_limit))

    def wind_force(self, psi: float, nu: np.ndarray, env: Environment) -> np.ndarray:
        """:func:`wind_load` on a ship at heading ``psi`` with velocity ``nu`` (FRD, N and N*m)."""
        wn, we = float(env.wind_ned_mps[0]), float(env.wind_ned_mps[1])
        if wn == 0.0 and we == 0.0:
            return np.zeros(3)
        k = self.constants
        return np.array(wind_load(math.cos(psi), math.sin(psi), float(nu[0]), float(nu[1]), wn, we,
                                  float(env.air_density_kg_m3), *k[-6:]))

    def kinetic_energy(self, x: np.ndarray) -> float:
        """0.5 nu^T M nu in joules: non-increasing with zero thrust and no current or wind."""
        nu = x[3:6]
        return 0.5 * float(nu @ self.vessel.mass_matrix @ nu)


def damping_force(vessel: Vessel, nu_r: np.ndarray) -> np.ndarray:
    """``D nu_r + d(nu_r)``: the hull's linear and quadratic damping (:func:`damping_terms`) at
    the velocity through the water ``nu_r`` (FRD, N and N*m), the balance the thrust need solves."""
    u_r, v_r, r = (float(v) for v in np.asarray(nu_r, dtype=float))
    l_x, l_y, l_n, q_x, q_y, q_n = damping_terms(u_r, v_r, r, *_damping_constants(vessel))
    return np.array([l_x + q_x, l_y + q_y, l_n + q_n])


def holding_thrust(model: ShipModel, psi: float, env: Environment) -> np.ndarray:
    """The thrust (FRD, N and N*m) that holds the ship still (``nu = 0``) at heading ``psi``
    (rad, NED) in ``env``: the balance of (2.28) at rest, every force there cancelled - the
    current's damping and its Munk moment (``C_A(nu_r) nu_r`` with ``nu_r = -nu_c``), the wind
    at that heading and the bias.  :func:`state_rates` with zero thrust gives ``M nu_dot``
    of those forces; the thrust is its negative (the same equations, not re-derived)."""
    o = model.options
    rates = state_rates(float(psi), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *env.floats(), model.constants,
                        o.coriolis, False)
    return -model.vessel.mass_matrix @ np.array(rates[3:6], dtype=float)


def damping_jacobian(vessel: Vessel, nu_r: np.ndarray) -> np.ndarray:
    """d(D nu_r + d(nu_r)) / d nu_r = ``D + diag(2 d |nu_r|)`` (3x3)."""
    return vessel.damping_matrix + np.diag(2.0 * vessel.quadratic_damping * np.abs(np.asarray(nu_r, dtype=float)))


def relative_velocity(vessel: Vessel, force: np.ndarray, newton_steps: int = 8) -> np.ndarray:
    """The velocity through the water whose damping (:func:`damping_force`) is ``force``:
    Newton's method from the linear solution ``D^-1 force``."""
    nu_r = np.linalg.solve(vessel.damping_matrix, force)
    for _ in range(newton_steps):
        nu_r = nu_r - np.linalg.solve(damping_jacobian(vessel, nu_r), damping_force(vessel, nu_r) - force)
    return nu_r


def _damping_constants(vessel: Vessel) -> tuple[float, ...]:
    """D (row-major) and d as :func:`damping_terms` takes them (cached per vessel object)."""
    found = _DAMPING_CACHE.get(id(vessel))
    if found is None or found[0] is not vessel:
        found = (vessel, tuple(float(v) for v in (*vessel.damping_matrix.ravel(), *vessel.quadratic_damping)))
        _DAMPING_CACHE[id(vessel)] = found
    return found[1]


_DAMPING_CACHE: dict[int, tuple[Vessel, tuple[float, ...]]] = {}
