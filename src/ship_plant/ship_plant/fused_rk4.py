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
"""

from __future__ import annotations

import math
from collections.abc import Callable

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
