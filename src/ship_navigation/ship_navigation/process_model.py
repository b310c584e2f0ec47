"""The EKF's process model on the one vessel model: mean prediction and Jacobian. No ROS.

Both are functions of plain floats built on :func:`ship_gnc_model.dynamics.state_rates` and
:func:`ship_gnc_model.dynamics.rk4_steps` (the equations of motion are written only there),
marked :func:`ship_gnc_common.compiled.jitable`: called from Python they are these Python
functions (the navigation node), and :func:`compiled_process_model` compiles the same two
with numba (the direct simulator), which gives the same bits (no fast-math, tested).

The filter's state ``s = [N, E, psi, u, v, r, b_N, b_E, b_psi, c_N, c_E]``: the vessel
model's first six states; the bias ``b`` and current ``c`` enter it as its environment
(``R(psi)^T b`` and ``nu_r = nu - R(psi)^T c``) and are random walks (rate 0).  The thrust is
the measured one, held within each sub-step, so the model's thrust lag has nothing to do:
its thrust states are the held thrust (``(tau - tau) / T = 0``).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ship_gnc_common.compiled import compiled_or_none, jitable
from ship_gnc_model.dynamics import CONSTANTS_SIZE, rk4_steps, state_rates

STATES = 11  # pose 3, velocity 3, bias 3, current 2


@jitable
def predict_mean(x, tau0, tau1, h, steps, rho, k, coriolis, rate_limit):
    """The mean ``x`` (11 floats) after ``steps`` RK4 sub-steps of ``h`` seconds, the thrust
    linear from ``tau0`` to ``tau1`` (3 floats each) and held at each sub-step's middle.

    Each sub-step is one :func:`rk4_steps` step of the vessel model with the bias and current
    as its environment; the bias and current do not move (``+ 0.0``: the random walk's zero
    rate added as an RK4 of all 11 states adds it).  Returns 11 floats."""
    x0, x1, x2, x3, x4, x5 = x[0], x[1], x[2], x[3], x[4], x[5]
    b0, b1, b2, c0, c1 = x[6], x[7], x[8], x[9], x[10]
    for j in range(steps):
        frac = (j + 0.5) / steps
        tx = tau0[0] + (tau1[0] - tau0[0]) * frac
        ty = tau0[1] + (tau1[1] - tau0[1]) * frac
        tn = tau0[2] + (tau1[2] - tau0[2]) * frac
        y = rk4_steps((x0, x1, x2, x3, x4, x5, tx, ty, tn), (tx, ty, tn), h, 1, c0, c1, b0, b1, b2, 0.0, 0.0, rho,
                      k, coriolis, rate_limit)
        x0, x1, x2, x3, x4, x5 = y[0], y[1], y[2], y[3], y[4], y[5]
        b0, b1, b2, c0, c1 = b0 + 0.0, b1 + 0.0, b2 + 0.0, c0 + 0.0, c1 + 0.0
    return (x0, x1, x2, x3, x4, x5, b0, b1, b2, c0, c1)


@jitable
def _motion_rates(s, tx, ty, tn, rho, k, coriolis, rate_limit):
    """The first six rates of the filter's state ``s`` (indexable, 11) under the thrust ``t*``."""
    r = state_rates(s[2], s[3], s[4], s[5], tx, ty, tn, tx, ty, tn, s[9], s[10], s[6], s[7], s[8], 0.0, 0.0, rho,
                    k, coriolis, rate_limit)
    return r[0], r[1], r[2], r[3], r[4], r[5]


@jitable
def jacobian(x, tau, rho, k, coriolis, rate_limit):
    """``d s_dot / d s`` (11 x 11) at ``x`` (11 floats) and thrust ``tau`` (3 floats), by forward
    differences: column ``i`` steps ``x_i`` by ``1e-6 max(1, |x_i|)``.  The bias and current
    rows are zero (random walks)."""
    tx, ty, tn = tau[0], tau[1], tau[2]
    base = _motion_rates(x, tx, ty, tn, rho, k, coriolis, rate_limit)
    jac = np.zeros((11, 11))
    xp = [x[j] for j in range(11)]
    for i in range(11):
        a = abs(x[i])
        step = 1e-6 * (a if a > 1.0 else 1.0)  # max(1.0, a) as Python picks it
        xp[i] = x[i] + step
        rates = _motion_rates(xp, tx, ty, tn, rho, k, coriolis, rate_limit)
        xp[i] = x[i]
        for j in range(6):
            jac[j, i] = (rates[j] - base[j]) / step
    return jac


@cache
def compiled_process_model():
    """``(predict_mean, jacobian)`` compiled by numba (cached on disk), or None without numba."""
    mean, jac = compiled_or_none(predict_mean), compiled_or_none(jacobian)
    return None if mean is None or jac is None else (mean, jac)


def warm_compiled_process_model() -> bool:
    """Load (or compile) :func:`compiled_process_model` for the argument types the filter
    passes, by one zero prediction; False without numba."""
    kernels = compiled_process_model()
    if kernels is None:
        return False
    zero, k = (0.0,) * STATES, (0.0,) * CONSTANTS_SIZE
    kernels[0](zero, (0.0,) * 3, (0.0,) * 3, 1.0, 1, 1.226, k, True, False)
    kernels[1](zero, (0.0,) * 3, 1.226, k, True, False)
    return True
