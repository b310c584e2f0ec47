"""The one model against independent checks: the equations of motion as Fossen's matrices
(numpy, written here from the textbook form, not from the model's scalar code), the
linearisation against eig(M^-1 D), the energy balance, and the compiled path against the
Python path of the same function."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ship_gnc_model.dynamics import (
    Environment,
    ModelOptions,
    ShipModel,
    compiled_rk4,
    damping_force,
    relative_velocity,
)
from ship_gnc_model.linear import jacobian, plain_matrices, thruster_matrices, velocity_jacobians, velocity_matrices
from ship_gnc_model.vessel import load_vessel, scaled_vessel

VESSELS = Path(__file__).resolve().parents[3] / "config" / "vessels"
FERRY = load_vessel(VESSELS / "ropax_ferry.yaml")
SUPPLY = load_vessel(VESSELS / "supply_vessel.yaml")


def fossen_rates(vessel, x, tau_cmd, env: Environment, options: ModelOptions | None = None) -> np.ndarray:
    """Thesis (2.27-2.31) in matrix form (Fossen 2021, 6.3, 10.1, 10.3): an independent writing."""
    options = options or ModelOptions()
    psi, nu, tau = x[2], np.asarray(x[3:6]), np.asarray(x[6:9])
    rot = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0], [0.0, 0.0, 1.0]])
    nu_c = rot.T @ np.array([*env.current_ned_mps, 0.0])
    nu_r = nu - nu_c
    m_rb, m_a = vessel.rigid_body_mass_matrix, vessel.added_mass_matrix
    m, mxg = m_rb[0, 0], m_rb[1, 2]
    u, v, r = nu
    c_rb = np.array([[0.0, 0.0, -(m * v + mxg * r)], [0.0, 0.0, m * u], [m * v + mxg * r, -m * u, 0.0]])
    a11, a22, a23 = m_a[0, 0], m_a[1, 1], m_a[1, 2]
    ya = a22 * nu_r[1] + a23 * nu_r[2]
    c_a = np.array([[0.0, 0.0, -ya], [0.0, 0.0, a11 * nu_r[0]], [ya, -a11 * nu_r[0], 0.0]])
    dq = vessel.quadratic_damping if options.quadratic_damping else np.zeros(3)
    force = tau + rot.T @ np.asarray(env.bias_ned) - vessel.damping_matrix @ nu_r - dq * np.abs(nu_r) * nu_r
    if options.coriolis:
        force = force - c_rb @ nu - c_a @ nu_r
    wind = np.asarray(env.wind_ned_mps)
    if np.any(wind != 0.0):
        rel = nu[:2] - (rot.T @ np.array([*wind, 0.0]))[:2]
        q = 0.5 * env.air_density_kg_m3 * float(rel @ rel)
        g = -math.atan2(rel[1], rel[0])
        w = vessel.windage
        force = force + q * np.array([-w.cx * math.cos(g) * w.frontal_area_m2, w.cy * math.sin(g) * w.lateral_area_m2,
                                      w.cn * math.sin(2 * g) * w.lateral_area_m2 * vessel.length_m])
    nu_c_dot = np.array([r * nu_c[1], -r * nu_c[0], 0.0])  # a current constant in NED, seen from the body
    nu_dot = np.linalg.solve(vessel.mass_matrix, force + m_a @ nu_c_dot)
    tau_dot = (np.asarray(tau_cmd) - tau) / vessel.thrusters.time_constants_s
    if options.thruster_rate_limit:
        tau_dot = np.clip(tau_dot, -vessel.thrusters.max_rate, vessel.thrusters.max_rate)
    return np.concatenate([rot @ nu, nu_dot, tau_dot])


speeds = st.floats(-8.0, 8.0)
states = st.tuples(st.floats(-math.pi, math.pi), speeds, st.floats(-3.0, 3.0), st.floats(-0.05, 0.05),
                   st.floats(-2e6, 2e6), st.floats(-1e6, 1e6), st.floats(-1e8, 1e8))
environments = st.builds(lambda c, w, b: Environment(current_ned_mps=c, wind_ned_mps=w, bias_ned=b),
                         st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
                         st.one_of(st.just((0.0, 0.0)), st.tuples(st.floats(-25, 25), st.floats(-25, 25))),
                         st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.floats(-1e8, 1e8)))
options = st.builds(ModelOptions, st.booleans(), st.booleans(), st.booleans())


@pytest.mark.parametrize("vessel", [FERRY, SUPPLY], ids=["ferry", "supply"])
@settings(max_examples=200, deadline=None)
@given(state=states, env=environments, opts=options, cmd=st.tuples(st.floats(-2e6, 2e6), st.floats(-1e6, 1e6),
                                                                    st.floats(-1e8, 1e8)))
def test_the_equations_of_motion_are_fossens_matrices(vessel, state, env, opts, cmd):
    model = ShipModel(vessel, opts)
    x = np.array([10.0, -5.0, *state[:4], *state[4:]])
    got = model.derivative(x, np.array(cmd), env)
    want = fossen_rates(vessel, x, cmd, env, opts)
    scale = np.abs(want) + np.array([1e-9] * 3 + [1e-12] * 3 + [1e-3] * 3)
    assert np.all(np.abs(got - want) <= 1e-8 * scale + 1e-9 * np.max(np.abs(want))), (got, want)


@pytest.mark.parametrize("vessel", [FERRY, SUPPLY], ids=["ferry", "supply"])
def test_the_batched_velocity_jacobians_are_the_jacobians_velocity_block(vessel):
    """velocity_jacobians (state_rates on arrays, what the MPC's along-plan model uses) equals
    jacobian()'s d nu_dot / d nu point by point, under way and turning (Coriolis, |nu| nu)."""
    rng = np.random.default_rng(11)
    nu = rng.normal(size=(6, 3)) * [2.0, 0.5, 0.01]
    nu[0] = 0.0
    model = ShipModel(vessel)
    batch = velocity_jacobians(model, nu)
    for point, got in zip(nu, batch):
        a, _ = jacobian(model, np.concatenate([np.zeros(3), point, np.zeros(3)]), np.zeros(3))
        assert np.allclose(got, a[3:6, 3:6], rtol=1e-9, atol=1e-12 * np.max(np.abs(a[3:6, 3:6])))
    assert np.abs(batch[1] - batch[0]).max() > 0.0  # the velocity matters: not the LTI block everywhere


@pytest.mark.parametrize("vessel", [FERRY, SUPPLY], ids=["ferry", "supply"])
def test_the_linearisation_about_rest_is_minus_m_inverse_d_and_its_modes_the_vessels_time_constants(vessel):
    a_thr, b_thr = thruster_matrices(vessel)
    # the jacobian's kinematic rows at psi = 0 are the vessel-parallel frame's eta_p_dot = nu;
    # without the quadratic damping the model is linear about rest (central differences exact
    # to rounding), with it |v| v adds its O(step) error to the difference quotients
    for quadratic, rtol in ((False, 1e-7), (True, 1e-4)):
        a, b = jacobian(ShipModel(vessel, ModelOptions(quadratic_damping=quadratic)), np.zeros(9), np.zeros(3))
        for rows in (slice(0, 3), slice(3, 6), slice(6, 9)):
            for cols in (slice(0, 3), slice(3, 6), slice(6, 9)):
                block = a_thr[rows, cols]
                assert np.allclose(a[rows, cols], block, rtol=rtol, atol=rtol * np.max(np.abs(block))), (rows, cols)
        assert np.allclose(b, b_thr, rtol=1e-7, atol=1e-12)
    m_inv, a_nu = velocity_matrices(vessel)
    assert np.allclose(m_inv @ vessel.mass_matrix, np.eye(3), atol=1e-12)
    modes = np.sort(np.abs(np.linalg.eigvals(a_nu).real))[::-1]
    independent = np.sort(np.abs(np.linalg.eigvals(np.linalg.solve(vessel.mass_matrix, vessel.damping_matrix))))
    assert np.allclose(modes, independent[::-1], rtol=1e-9)
    assert np.all(np.linalg.eigvals(a_nu).real < 0.0)  # damped: every linear mode decays
    assert np.allclose(np.sort(1.0 / modes), vessel.linear_time_constants_s, rtol=1e-9)
    a_plain, b_plain = plain_matrices(vessel)
    assert np.array_equal(a_plain, a_thr[:6, :6]) and np.array_equal(b_plain[3:], m_inv)


@settings(max_examples=200, deadline=None)
@given(nu=st.tuples(speeds, st.floats(-3.0, 3.0), st.floats(-0.05, 0.05)), psi=st.floats(-math.pi, math.pi))
def test_with_no_thrust_current_or_wind_the_hull_only_loses_energy_and_coriolis_does_no_work(nu, psi):
    model = ShipModel(FERRY)
    x = np.array([0.0, 0.0, psi, *nu, 0.0, 0.0, 0.0])
    nu_dot = model.derivative(x, np.zeros(3), Environment())[3:6]
    power = float(np.asarray(nu) @ FERRY.mass_matrix @ nu_dot)  # dE/dt of E = nu' M nu / 2
    dissipated = float(np.asarray(nu) @ damping_force(FERRY, np.asarray(nu)))
    assert dissipated >= 0.0
    assert power == pytest.approx(-dissipated, rel=1e-9, abs=1e-6)


@settings(max_examples=100, deadline=None)
@given(nu_r=st.tuples(speeds, st.floats(-3.0, 3.0), st.floats(-0.05, 0.05)))
def test_the_damping_balance_inverts(nu_r):
    nu_r = np.asarray(nu_r)
    force = damping_force(FERRY, nu_r)
    assert np.allclose(force, FERRY.damping_matrix @ nu_r + FERRY.quadratic_damping * np.abs(nu_r) * nu_r,
                       rtol=1e-12, atol=1e-6)
    assert np.allclose(relative_velocity(FERRY, force), nu_r, rtol=1e-7, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(state=states, env=environments, opts=options, cmd=st.tuples(st.floats(-2e6, 2e6), st.floats(-1e6, 1e6),
                                                                    st.floats(-1e8, 1e8)),
       steps=st.integers(1, 30), h=st.floats(0.01, 0.5))
def test_the_compiled_integrator_is_the_python_one_to_the_bit(state, env, opts, cmd, steps, h):
    assert compiled_rk4() is not None, "numba (pinned in requirements.txt) must compile the RK4"
    model = ShipModel(FERRY, opts)
    x = [3.0, -7.0, *state[:4], *state[4:]]
    python = model.rk4(x, list(cmd), h, steps, env, compiled=False)
    compiled = model.rk4(x, list(cmd), h, steps, env, compiled=True)
    assert python == compiled


def test_rk4_converges_at_fourth_order_on_the_model():
    """Independent of the integrator's code: halving h cuts the error ~16 times."""
    model = ShipModel(FERRY)
    x0 = [0.0, 0.0, 0.3, 6.0, 0.5, 0.01, 5e5, 1e5, 1e7]
    cmd, env = [1e6, -2e5, 3e7], Environment(current_ned_mps=(0.4, -0.3))
    ref = np.array(model.rk4(x0, cmd, 0.01, 2000, env))
    errors = [np.abs(np.array(model.rk4(x0, cmd, h, round(20.0 / h), env)) - ref)[3:6].max() for h in (2.0, 1.0)]
    assert 10.0 < errors[0] / errors[1] < 22.0


def test_a_scaled_vessel_scales_damping_and_added_mass_only():
    same = scaled_vessel(FERRY, damping=1.0, added_mass=1.0)
    assert same is FERRY
    other = scaled_vessel(FERRY, damping=1.5, added_mass=0.8)
    assert np.array_equal(other.damping_matrix, 1.5 * FERRY.damping_matrix)
    assert np.array_equal(other.quadratic_damping, 1.5 * FERRY.quadratic_damping)
    assert np.allclose(other.added_mass_matrix, 0.8 * FERRY.added_mass_matrix)
    assert np.array_equal(other.rigid_body_mass_matrix, FERRY.rigid_body_mass_matrix)
    assert np.allclose(other.mass_matrix, FERRY.rigid_body_mass_matrix + 0.8 * FERRY.added_mass_matrix)
    # the model built on it coasts down faster (more damping): the decay rate scales with D/M
    slow = ShipModel(FERRY).derivative(np.array([0, 0, 0, 3.0, 0, 0, 0, 0, 0]), np.zeros(3), Environment())
    fast = ShipModel(other).derivative(np.array([0, 0, 0, 3.0, 0, 0, 0, 0, 0]), np.zeros(3), Environment())
    assert fast[3] < slow[3] < 0.0
    with pytest.raises(ValueError, match="damping"):
        scaled_vessel(FERRY, damping=0.0)
