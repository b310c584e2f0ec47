"""The plant's hot path: RK4 sub-steps of :meth:`ShipModel.derivative_fast` fused into one
function of plain float locals.

``PlantSimulator.advance`` spends nearly all of a direct run in 100 RK4 sub-steps per
control step, four model evaluations each.  Between sub-steps the generic path builds
seven lists (the stage states and the result) and unpacks the state again in every
evaluation; here the state lives in nine local floats, each stage is written out and the
model's constants are bound once per ``advance``.  Every operation is the generic path's,
in the same order, so the result is the same to the last bit (a property test checks it
against ``rk4_step_floats(derivative_fast)``).  Wind and the thruster rate limit keep the
generic path (they are rare and their extra terms would double this file).

:func:`compiled_rk4_steps` is the same loop compiled by numba (no fast-math: IEEE
operations in the written order, libm's sin and cos, so again the same bits, tested) for a
constant environment; it is what lets the direct simulator run a docking in tens of
milliseconds.  Without numba installed, or with a varying current, the Python loop runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache

import numpy as np

from ship_gnc_common.compiled import compiled_or_none
from ship_plant.model import Environment, ShipModel


def fused_supported(model: ShipModel, env: Environment) -> bool:
    """True when :func:`fused_rk4_steps` computes exactly what the generic path does."""
    return (not model.options.thruster_rate_limit and env.wind_ned_mps[0] == 0.0
            and env.wind_ned_mps[1] == 0.0)


def fused_rk4_steps(model: ShipModel, x: list[float], command: list[float], h: float, steps: int,
                    environment: Callable[[], Environment], advance: Callable[[float], None],
                    varying: bool) -> list[float]:
    """``steps`` RK4 sub-steps of ``h`` under ``command``; ``environment()`` is read before
    and ``advance(h)`` called after each sub-step (only when ``varying``; a constant
    environment is read once)."""
    d0, d1, d2, d3, d4, d5, d6, d7, d8 = model._dl
    dq0, dq1, dq2 = model._dql
    a0, a1, _, a3, a4, _, a6, a7, _ = model._mal
    mi0, mi1, mi2, mi3, mi4, mi5, mi6, mi7, mi8 = model._m_inv_l
    it0, it1, it2 = model._inv_tl
    coriolis = model.options.coriolis
    m, mxg, a11, a22, a23 = model._cor
    cx, cy, cz = command
    cos, sin = math.cos, math.sin

    def f(psi: float, u: float, v: float, r: float, t_x: float, t_y: float, t_n: float,
          cn: float, ce: float, b0: float, b1: float, b2: float) -> tuple[float, ...]:
        c, s = cos(psi), sin(psi)
        u_c, v_c = c * cn + s * ce, -s * cn + c * ce
        u_r, v_r = u - u_c, v - v_c
        f_x = t_x + c * b0 + s * b1 - (d0 * u_r + d1 * v_r + d2 * r)
        f_y = t_y - s * b0 + c * b1 - (d3 * u_r + d4 * v_r + d5 * r)
        f_n = t_n + b2 - (d6 * u_r + d7 * v_r + d8 * r)
        f_x -= dq0 * abs(u_r) * u_r
        f_y -= dq1 * abs(v_r) * v_r
        f_n -= dq2 * abs(r) * r
        if coriolis:
            f_x -= -(m * v + mxg * r) * r - (a22 * v_r + a23 * r) * r
            f_y -= m * u * r + a11 * u_r * r
            f_n -= (m * v + mxg * r) * u - m * u * v + (a22 * v_r + a23 * r) * u_r - a11 * u_r * v_r
        ncx, ncy = r * v_c, -r * u_c
        f_x += a0 * ncx + a1 * ncy
        f_y += a3 * ncx + a4 * ncy
        f_n += a6 * ncx + a7 * ncy
        return (c * u - s * v, s * u + c * v, r,
                mi0 * f_x + mi1 * f_y + mi2 * f_n, mi3 * f_x + mi4 * f_y + mi5 * f_n,
                mi6 * f_x + mi7 * f_y + mi8 * f_n,
                (cx - t_x) * it0, (cy - t_y) * it1, (cz - t_n) * it2)

    x0, x1, x2, x3, x4, x5, x6, x7, x8 = x
    half, sixth = 0.5 * h, h / 6.0
    env = environment()
    for _ in range(steps):
        if varying:
            env = environment()
        cn, ce = env.current_ned_mps[0], env.current_ned_mps[1]
        b0, b1, b2 = env.bias_ned
        k1 = f(x2, x3, x4, x5, x6, x7, x8, cn, ce, b0, b1, b2)
        k2 = f(x2 + half * k1[2], x3 + half * k1[3], x4 + half * k1[4], x5 + half * k1[5], x6 + half * k1[6],
               x7 + half * k1[7], x8 + half * k1[8], cn, ce, b0, b1, b2)
        k3 = f(x2 + half * k2[2], x3 + half * k2[3], x4 + half * k2[4], x5 + half * k2[5], x6 + half * k2[6],
               x7 + half * k2[7], x8 + half * k2[8], cn, ce, b0, b1, b2)
        k4 = f(x2 + h * k3[2], x3 + h * k3[3], x4 + h * k3[4], x5 + h * k3[5], x6 + h * k3[6],
               x7 + h * k3[7], x8 + h * k3[8], cn, ce, b0, b1, b2)
        x0 = x0 + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        x1 = x1 + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        x2 = x2 + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        x3 = x3 + sixth * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        x4 = x4 + sixth * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        x5 = x5 + sixth * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        x6 = x6 + sixth * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        x7 = x7 + sixth * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
        x8 = x8 + sixth * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8])
        if varying:
            advance(h)
    return [x0, x1, x2, x3, x4, x5, x6, x7, x8]


def _constants(model: ShipModel) -> np.ndarray:
    """The model's constants in the order :func:`_kernel` reads them."""
    mal = model._mal
    return np.array([*model._dl, *model._dql, mal[0], mal[1], mal[3], mal[4], mal[6], mal[7], *model._m_inv_l,
                     *model._inv_tl, *model._cor], dtype=float)


def _kernel(x, cmd, h, steps, k, cn, ce, b0, b1, b2, coriolis):  # pragma: no cover - compiled by numba
    """:func:`fused_rk4_steps` for a constant environment, in numba's subset of Python."""
    d0, d1, d2, d3, d4, d5, d6, d7, d8 = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8]
    dq0, dq1, dq2 = k[9], k[10], k[11]
    a0, a1, a3, a4, a6, a7 = k[12], k[13], k[14], k[15], k[16], k[17]
    mi0, mi1, mi2, mi3, mi4, mi5, mi6, mi7, mi8 = k[18], k[19], k[20], k[21], k[22], k[23], k[24], k[25], k[26]
    it0, it1, it2 = k[27], k[28], k[29]
    m, mxg, a11, a22, a23 = k[30], k[31], k[32], k[33], k[34]
    cx, cy, cz = cmd[0], cmd[1], cmd[2]
    x0, x1, x2, x3, x4, x5, x6, x7, x8 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]
    half = 0.5 * h
    sixth = h / 6.0
    kk = np.empty((4, 9))
    for _ in range(steps):
        for stage in range(4):
            if stage == 0:
                psi, u, v, r, t_x, t_y, t_n = x2, x3, x4, x5, x6, x7, x8
            else:
                w = h if stage == 3 else half
                p = kk[stage - 1]
                psi, u, v, r = x2 + w * p[2], x3 + w * p[3], x4 + w * p[4], x5 + w * p[5]
                t_x, t_y, t_n = x6 + w * p[6], x7 + w * p[7], x8 + w * p[8]
            c, s = math.cos(psi), math.sin(psi)
            u_c, v_c = c * cn + s * ce, -s * cn + c * ce
            u_r, v_r = u - u_c, v - v_c
            f_x = t_x + c * b0 + s * b1 - (d0 * u_r + d1 * v_r + d2 * r)
            f_y = t_y - s * b0 + c * b1 - (d3 * u_r + d4 * v_r + d5 * r)
            f_n = t_n + b2 - (d6 * u_r + d7 * v_r + d8 * r)
            f_x -= dq0 * abs(u_r) * u_r
            f_y -= dq1 * abs(v_r) * v_r
            f_n -= dq2 * abs(r) * r
            if coriolis:
                f_x -= -(m * v + mxg * r) * r - (a22 * v_r + a23 * r) * r
                f_y -= m * u * r + a11 * u_r * r
                f_n -= (m * v + mxg * r) * u - m * u * v + (a22 * v_r + a23 * r) * u_r - a11 * u_r * v_r
            ncx, ncy = r * v_c, -r * u_c
            f_x += a0 * ncx + a1 * ncy
            f_y += a3 * ncx + a4 * ncy
            f_n += a6 * ncx + a7 * ncy
            o = kk[stage]
            o[0], o[1], o[2] = c * u - s * v, s * u + c * v, r
            o[3] = mi0 * f_x + mi1 * f_y + mi2 * f_n
            o[4] = mi3 * f_x + mi4 * f_y + mi5 * f_n
            o[5] = mi6 * f_x + mi7 * f_y + mi8 * f_n
            o[6], o[7], o[8] = (cx - t_x) * it0, (cy - t_y) * it1, (cz - t_n) * it2
        k1, k2, k3, k4 = kk[0], kk[1], kk[2], kk[3]
        x0 = x0 + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        x1 = x1 + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        x2 = x2 + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        x3 = x3 + sixth * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        x4 = x4 + sixth * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        x5 = x5 + sixth * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        x6 = x6 + sixth * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        x7 = x7 + sixth * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
        x8 = x8 + sixth * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8])
    out = np.empty(9)
    out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], out[8] = x0, x1, x2, x3, x4, x5, x6, x7, x8
    return out


@cache
def compiled_kernel():
    """The numba-compiled :func:`_kernel` (cached on disk), or None without numba."""
    return compiled_or_none(_kernel)


def compiled_rk4_steps(model: ShipModel, x: list[float], command: list[float], h: float, steps: int,
                       env: Environment) -> list[float] | None:
    """:func:`fused_rk4_steps` under a constant ``env``, compiled; None when numba is missing."""
    kernel = compiled_kernel()
    if kernel is None:
        return None
    constants = getattr(model, "_fused_constants", None)
    if constants is None:
        constants = model._fused_constants = _constants(model)
    (cn, ce), (b0, b1, b2) = env.current_ned_mps, env.bias_ned
    out = kernel(np.array(x, dtype=float), np.array(command, dtype=float), float(h), int(steps), constants,
                 float(cn), float(ce), float(b0), float(b1), float(b2), bool(model.options.coriolis))
    return out.tolist()
