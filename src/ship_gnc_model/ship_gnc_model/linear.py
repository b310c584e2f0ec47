"""The linearisations of :mod:`ship_gnc_model.dynamics` that the MPC predicts with. No ROS.

About rest in calm water (``nu = 0``, no current or wind) the Coriolis and quadratic damping
terms of thesis (2.28) have zero derivative, and in the vessel-parallel frame (thesis 2.34)
the kinematics are ``eta_p_dot = nu``; what is left is linear (thesis 2.36, 2.37)::

    eta_p_dot = nu,   M nu_dot = -D nu + tau,   tau_dot = A_thr (tau_cmd - tau)

with ``A_thr = diag(1 / T)`` the thruster lag (2.31).  :func:`velocity_matrices` gives
``M^-1`` and ``-M^-1 D`` from the vessel's one M and D; :func:`plain_matrices` and
:func:`thruster_matrices` the continuous (A, B) pairs the MPC discretises.
:func:`jacobian` linearises the full nonlinear model about any state (central
differences of :func:`ship_gnc_model.dynamics.state_rates`): the same equations, not
re-derived, for a prediction about the present velocity.
"""

from __future__ import annotations

import numpy as np

from ship_gnc_model.dynamics import STATE_SIZE, Environment, ShipModel, state_rates
from ship_gnc_model.vessel import Vessel


def velocity_matrices(vessel: Vessel) -> tuple[np.ndarray, np.ndarray]:
    """``(M^-1, -M^-1 D)``: the input and state matrices of ``nu_dot`` about rest (3x3 each)."""
    m_inv = np.linalg.inv(vessel.mass_matrix)
    return m_inv, -m_inv @ vessel.damping_matrix


def thruster_lag_matrix(vessel: Vessel) -> np.ndarray:
    """``A_thr = diag(1 / T)`` of (2.31), 1/s."""
    return np.diag(1.0 / vessel.thrusters.time_constants_s)


def plain_matrices(vessel: Vessel) -> tuple[np.ndarray, np.ndarray]:
    """Thesis (2.36), continuous: ``x = [eta_p, nu]`` (6), input ``tau`` (3)."""
    m_inv, a_nu = velocity_matrices(vessel)
    a = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 3)), a_nu]])
    b = np.vstack([np.zeros((3, 3)), m_inv])
    return a, b


def thruster_matrices(vessel: Vessel) -> tuple[np.ndarray, np.ndarray]:
    """Thesis (2.37) made consistent with (2.31), continuous: ``x = [eta_p, nu, tau]`` (9),
    input the thrust command (3): ``tau_dot = A_thr (u - tau)``."""
    m_inv, a_nu = velocity_matrices(vessel)
    a_thr = thruster_lag_matrix(vessel)
    z = np.zeros((3, 3))
    a = np.block([[z, np.eye(3), z], [z, a_nu, m_inv], [z, z, -a_thr]])
    b = np.vstack([z, z, a_thr])
    return a, b


def jacobian(model: ShipModel, x: np.ndarray, tau_cmd_sat: np.ndarray, env: Environment | None = None,
             relative_step: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """``(df/dx (9x9), df/dtau_cmd (9x3))`` of the full model at ``x`` by central differences
    (a step of ``relative_step`` times the value, at least that much in SI units)."""
    env = env or Environment()
    x = np.asarray(x, dtype=float)
    tau = np.asarray(tau_cmd_sat, dtype=float)

    def column(values: np.ndarray, i: int, of_state: bool) -> np.ndarray:
        step = relative_step * max(1.0, abs(float(values[i])))
        plus, minus = values.copy(), values.copy()
        plus[i] += step
        minus[i] -= step
        if of_state:
            fp, fm = model.derivative(plus, tau, env), model.derivative(minus, tau, env)
        else:
            fp, fm = model.derivative(x, plus, env), model.derivative(x, minus, env)
        return (fp - fm) / (plus[i] - minus[i])

    a = np.column_stack([column(x, i, True) for i in range(STATE_SIZE)])
    b = np.column_stack([column(tau, i, False) for i in range(3)])
    return a, b


def velocity_jacobians(model: ShipModel, nu: np.ndarray, env: Environment | None = None,
                       relative_step: float = 1e-6) -> np.ndarray:
    """``d nu_dot / d nu`` (K, 3, 3) of the full model at K body velocities ``nu`` (K, 3),
    heading 0 and zero thrust, by central differences of :func:`state_rates` evaluated on
    arrays (one call for every point and column: the same equations as :func:`jacobian`,
    whose velocity block it equals, tested).  Coriolis and quadratic damping enter here;
    the thrust's derivative is ``M^-1`` and the heading's is zero in calm water, so the MPC's
    prediction along a plan needs only this block (ship_mpc.rti_model)."""
    env = env or Environment()
    if env.wind_ned_mps != (0.0, 0.0):
        raise ValueError("velocity_jacobians evaluates the wind-free equations on arrays; use jacobian()")
    nu = np.atleast_2d(np.asarray(nu, dtype=float))
    k = nu.shape[0]
    steps = relative_step * np.maximum(1.0, np.abs(nu))  # (K, 3)
    points = np.repeat(nu[:, None, :], 6, axis=1)  # (K, 6, 3): +e_0, -e_0, +e_1, ...
    for j in range(3):
        points[:, 2 * j, j] += steps[:, j]
        points[:, 2 * j + 1, j] -= steps[:, j]
    u, v, r = (points[..., i].ravel() for i in range(3))
    zero = np.zeros_like(u)
    o = model.options
    rates = state_rates(0.0, u, v, r, zero, zero, zero, 0.0, 0.0, 0.0, *env.floats(), model.constants,
                        o.coriolis, False)
    nu_dot = np.stack([np.asarray(rates[i], dtype=float) * np.ones_like(u) for i in (3, 4, 5)], axis=-1)
    nu_dot = nu_dot.reshape(k, 6, 3)
    diff = (nu_dot[:, 0::2, :] - nu_dot[:, 1::2, :]) / (2.0 * steps[:, :, None])  # (K, column, row)
    return np.transpose(diff, (0, 2, 1))
