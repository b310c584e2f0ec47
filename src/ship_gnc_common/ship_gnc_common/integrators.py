"""Fixed-step explicit Runge-Kutta integration."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Derivative = Callable[[np.ndarray], np.ndarray]


def rk4_step(f: Derivative, x: np.ndarray, dt: float) -> np.ndarray:
    """One classical 4th-order Runge-Kutta step of ``x_dot = f(x)`` over ``dt`` seconds.

    The local error is O(dt^5), the global error O(dt^4); a test checks the order.
    """
    k1 = f(x)
    k2 = f(x + (0.5 * dt) * k1)
    k3 = f(x + (0.5 * dt) * k2)
    k4 = f(x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate(f: Derivative, x0: np.ndarray, duration: float, dt: float) -> np.ndarray:
    """Integrate ``duration`` seconds in steps of at most ``dt``, the last one shortened.

    The number of steps is ``ceil(duration / dt)`` (with a tolerance for the rounding of
    ``duration / dt``), so a duration that is a whole multiple of ``dt`` takes exactly
    that many equal steps.
    """
    if dt <= 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    if duration < 0.0:
        raise ValueError(f"duration must be >= 0, got {duration}")
    steps = max(int(np.ceil(duration / dt - 1e-9)), 0)
    x = np.asarray(x0, dtype=float)
    if steps == 0:
        return x.copy()
    h = duration / steps
    for _ in range(steps):
        x = rk4_step(f, x, h)
    return x


FloatDerivative = Callable[[list[float]], list[float]]


def rk4_step_floats(f: FloatDerivative, x: list[float], dt: float) -> list[float]:
    """:func:`rk4_step` on lists of floats: the same arithmetic without array overhead."""
    half = 0.5 * dt
    k1 = f(x)
    k2 = f([xi + half * ki for xi, ki in zip(x, k1)])
    k3 = f([xi + half * ki for xi, ki in zip(x, k2)])
    k4 = f([xi + dt * ki for xi, ki in zip(x, k3)])
    sixth = dt / 6.0
    return [xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
