"""The MPC without ROS: model, QP, backends against an exact solver, stability, fallbacks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.dynamics import ShipModel
from ship_gnc_sim.closed_loop import converged, fixed_reference_loop, simulate
from ship_gnc_sim.experiments import STEP_REFERENCE, controller_settings
from ship_mpc.controller import MpcController
from ship_mpc.linear_model import integral_action, thruster_model
from ship_mpc.qp_backends import solve_exact
from ship_mpc.settings import mpc_settings
from ship_navigation.state_generator import StateGenerator
from ship_plant.disturbances import DisturbanceSettings
from ship_plant.simulator import PlantSimulator

DEG = math.pi / 180.0
FAR_REFERENCE = np.array([400.0, 300.0, 120.0 * DEG])  # far enough to press on the bounds


def test_condensed_qp_has_60_inputs_and_a_slack_per_soft_group_for_n_20(ferry):
    mpc = MpcController(ferry, controller_settings(ferry))
    assert mpc.qp.nz == 63 and mpc.settings.horizon_steps == 20
    assert [g.name for g in mpc.qp.groups] == ["thrust", "speed", "obstacle"]
    bare = MpcController(ferry, controller_settings(ferry, **{"constraints.speed.enabled": False,
                                                             "constraints.obstacle.enabled": False}))
    assert bare.qp.nz == 61


def test_thruster_model_is_the_plants_linear_part(ferry):
    """ZOH of (2.37) (made consistent) equals the plant without Coriolis and quadratic damping."""
    from ship_gnc_model.dynamics import ModelOptions

    model = thruster_model(ferry, 10.0)
    x0 = np.array([0, 0, 0, 0.5, 0.1, 0.002, 1e6, 2e5, 3e7])
    u = np.array([2e6, -3e5, 1e8])
    sim = PlantSimulator(ShipModel(ferry, ModelOptions(coriolis=False, quadratic_damping=False)), 0.01, x0)
    sim.advance(u, 10.0)
    predicted = model.a @ x0 + model.b @ u
    # heading stays small, so R(psi) ~ I and the vessel-parallel model holds to first order
    assert np.allclose(predicted[3:], sim.x[3:], rtol=2e-3, atol=1e-6)


def test_integral_action_predicts_constant_disturbance_free(ferry):
    """Velocity form (3.16): a constant disturbance drops out of the prediction of dx."""
    base = thruster_model(ferry, 10.0)
    aug = integral_action(base)
    rng = np.random.default_rng(0)
    w = rng.normal(size=9) * 1e-2  # constant disturbance
    x_prev, u_prev = rng.normal(size=9), rng.normal(size=3) * 1e5
    x = base.a @ x_prev + base.b @ u_prev + w
    du = rng.normal(size=3) * 1e4
    x_next = base.a @ x + base.b @ (u_prev + du) + w
    aug_next = aug.a @ np.concatenate([x - x_prev, x]) + aug.b @ du
    assert np.allclose(aug_next, np.concatenate([x_next - x, x_next]), atol=1e-9)


def test_unconstrained_mpc_with_riccati_terminal_is_the_lqr_gain(ferry):
    """With the DARE terminal cost, the first move of the unconstrained QP is -K x (LQR)."""
    mpc = MpcController(ferry, controller_settings(ferry))
    a, b = mpc.model.a, mpc.model.b
    c = mpc.model.c
    q = c.T @ np.diag(mpc.settings.q_output) @ c
    q[:9, :9] += np.diag(mpc.settings.q_delta)
    r = np.diag(mpc.settings.q_input)
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    k_lqr = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    gain = mpc.unconstrained_gain()  # z = gain @ [x0; r; 1]
    first_move = (mpc.qp.v_scale[:3, None] * gain[:3, : mpc.model.nx])
    assert np.allclose(first_move, -k_lqr, rtol=1e-6, atol=1e-9 * np.max(np.abs(k_lqr)))


def recorded_qps(ferry, solver):
    """Every QP of a whole closed-loop step run under the thesis's bias (the one closed loop).

    Returns the controller and, per step, (f, row upper bounds, first move of the backend).
    """
    # the parallel prediction with a set-point: the QP built once, which linear_term rebuilds here
    settings = controller_settings(ferry, solver=solver, prediction="parallel", reference_mode="setpoint")
    loop = fixed_reference_loop(ferry, settings, FAR_REFERENCE,
                                disturbances=DisturbanceSettings(bias_ned=np.array([1e6, 1e5, 1e5])))
    mpc = loop.mpc.controller
    out = []
    for _ in range(120):
        u_before = mpc.u_prev.copy()
        rec = loop.respond(loop.measure())
        (answer, nav_out), = rec.answers
        assert answer.step is not None and answer.step.status == "optimal", answer
        state, ref = nav_out.nav.state, nav_out.nav.reference_b
        # the QP's own initial state: the increments as the controller's observer estimated them
        f = mpc.qp.linear_term(answer.step.x0, mpc.reference_vector(state, ref))
        out.append((f, mpc.qp.row_upper(u_before), answer.u - u_before))
        loop.finish_step()
    return mpc, out


@pytest.mark.slow
@pytest.mark.parametrize(("solver", "tolerance"), [("daqp", 1e-6), ("osqp", 1e-2)])
def test_backend_first_move_matches_exact_solver_over_a_run(ferry, solver, tolerance):
    """First move vs quadprog at every step of a run, as a share of the rate bound.

    Tolerances: DAQP 1e-6, OSQP (condensed, eps 1e-7, polishing) 1e-2 (measured 4e-3 worst); `make bench`
    prints the measured worst cases.
    """
    mpc, steps = recorded_qps(ferry, solver)
    worst, active = 0.0, 0
    for f, upper, move in steps:
        exact = solve_exact(mpc.qp, f, upper)
        active += int(np.any(np.abs(exact[:-1]) > 1.0 - 1e-6))
        worst = max(worst, float(np.max(np.abs(move / mpc.qp.v_scale[:3] - exact[:3]))))
    assert active > 5, "the run must press against the rate bounds"
    assert worst < tolerance


@pytest.mark.slow
@pytest.mark.parametrize("ts", [1.0, 10.0])
def test_riccati_terminal_cost_is_stable_at_both_sample_times(ferry, ts):
    settings = controller_settings(ferry, sample_time_s=ts, min_horizon_s=0.0)
    assert settings.horizon_steps == 20
    run = simulate(ferry, settings, STEP_REFERENCE, 2000.0)
    assert converged(run, STEP_REFERENCE, 0.5, 0.5 * DEG)


@pytest.mark.slow
def test_without_terminal_cost_20_steps_of_1_s_do_not_settle(ferry):
    """The failure the Riccati terminal cost fixes (20 s horizon, no terminal weight): a property
    of the horizon's length, shown on the thesis's vessel-parallel prediction (the turning one
    never settles either, at three QPs a step for 2000 steps: a minute of the suite)."""
    settings = controller_settings(ferry, sample_time_s=1.0, min_horizon_s=0.0, terminal_cost="weight",
                                   prediction="parallel")
    run = simulate(ferry, settings, STEP_REFERENCE, 2000.0)
    assert not converged(run, STEP_REFERENCE, 0.5, 0.5 * DEG)


@pytest.mark.slow
def test_plain_mpc_leaves_a_static_error_and_integral_action_removes_it(ferry):
    plain = simulate(ferry, controller_settings(ferry, formulation="plain"), STEP_REFERENCE, 2000.0)
    final = plain.array("eta")[-1] - STEP_REFERENCE
    assert math.hypot(final[0], final[1]) > 1.0
    ia = simulate(ferry, controller_settings(ferry), STEP_REFERENCE, 2000.0)
    assert converged(ia, STEP_REFERENCE, 0.5, 0.5 * DEG)


@pytest.mark.slow
def test_thesis_bias_is_rejected(ferry):
    run = simulate(ferry, controller_settings(ferry), STEP_REFERENCE, 3000.0,
                   disturbances=DisturbanceSettings(bias_ned=np.array([1e6, 1e5, 1e5])))
    assert converged(run, STEP_REFERENCE, 0.5, 0.5 * DEG)
    # the integral action found the thrust that balances b: R(psi)^T b at the final heading
    psi = run.array("eta")[-1, 2]
    c, s = math.cos(psi), math.sin(psi)
    balance = -np.array([c * 1e6 + s * 1e5, -s * 1e6 + c * 1e5, 1e5])
    assert np.allclose(run.array("tau")[-1], balance, rtol=1e-3, atol=1e2)


def test_command_never_leaves_the_thrust_bounds_by_more_than_the_slack(ferry):
    run = simulate(ferry, controller_settings(ferry), STEP_REFERENCE, 1000.0)
    cmd, slack = run.array("tau_cmd"), run.array("slack")
    bound = ferry.thrusters.max_force
    assert np.all(np.abs(cmd) <= bound * (1.0 + slack[:, None]) + 1e-6 * bound)


def test_failed_solves_shift_the_plan_then_command_zero(ferry):
    mpc = MpcController(ferry, controller_settings(ferry))
    gen = StateGenerator()
    state = gen.update(0, np.zeros(3), np.zeros(3), np.zeros(3))
    good = mpc.step(state, np.array([50.0, 0.0, 0.0]))
    assert good.status == "optimal" and good.u[0] > 0

    class Failing:
        name = "failing"

        def solve(self, f, upper, obstacle_rows=None, hard=False):
            from ship_mpc.qp_backends import QpSolution
            return QpSolution(np.full(mpc.qp.nz, np.nan), False, "forced failure", 0, 0.0)

        def set_inputs_hessian(self, h_inputs):
            pass

    mpc.backend = Failing()
    first = mpc.step(state, np.array([50.0, 0.0, 0.0]))
    second = mpc.step(state, np.array([50.0, 0.0, 0.0]))
    third = mpc.step(state, np.array([50.0, 0.0, 0.0]))
    assert first.status == second.status == "shifted" and third.status == "zero"
    assert np.all(np.isfinite(first.u)) and np.array_equal(third.u, np.zeros(3))


def test_non_finite_state_never_yields_non_finite_thrust(ferry):
    mpc = MpcController(ferry, controller_settings(ferry))
    state = np.zeros(18)
    state[3] = math.nan
    out = mpc.step(state, np.zeros(3))
    assert np.all(np.isfinite(out.u)) and out.status == "zero"


@pytest.mark.parametrize(("key", "value", "needle"), [
    ("horizon_steps", 0, "horizon_steps"),
    ("sample_time_s", 0.0, "sample_time_s"),
    ("scaled.position_per_m", -1.0, "weights"),
    ("input_rate_max_per_s", [1.0, -1.0, 1.0], "input_rate_max_per_s"),
    ("solver", "cplex", "solver"),
    ("weights_preset", "magic", "weights_preset"),
])
def test_bad_mpc_parameters_are_named(ferry, key, value, needle):
    params = node_defaults("mpc")
    params["min_horizon_s"] = 0.0
    params[key] = value
    with pytest.raises(ConfigError) as info:
        mpc_settings(params, ferry, "params")
    assert needle in info.value.key


def test_bad_thrust_bounds_are_refused(ferry):
    import dataclasses

    bad = dataclasses.replace(ferry, thrusters=dataclasses.replace(
        ferry.thrusters, min_force=ferry.thrusters.max_force, max_force=ferry.thrusters.min_force))
    with pytest.raises(ConfigError, match="min must be below max"):
        mpc_settings(node_defaults("mpc"), bad, "params")


@pytest.mark.parametrize("overrides", [{}, {"weights_preset": "thesis"}, {"formulation": "plain"}])
def test_folded_linear_term_equals_the_methods_it_replaces(ferry, overrides):
    """step() builds f from two constant maps; they must equal initial_state/reference_vector
    followed by the QP's own linear_term for every output set and formulation."""
    mpc = MpcController(ferry, controller_settings(ferry, **overrides))
    rng = np.random.default_rng(1)
    for _ in range(5):
        state, ref = rng.normal(size=18) * 100.0, rng.normal(size=3) * 50.0
        expected = mpc.qp.linear_term(mpc.initial_state(state), mpc.reference_vector(state, ref))
        folded = mpc._f_of_state @ state + mpc._f_of_ref @ ref + mpc.qp.f_const
        assert np.allclose(folded, expected, rtol=1e-12, atol=1e-9 * np.max(np.abs(expected)))
        assert np.array_equal(mpc._x0_of_state @ state, mpc.initial_state(state))


def test_batched_zero_order_hold_matches_scipy(ferry):
    """linear_model.zero_order_hold_batch (batched Taylor expm) against scipy's expm per pair."""
    from ship_gnc_model.linear import thruster_matrices
    from ship_mpc.linear_model import zero_order_hold, zero_order_hold_batch

    a, b = thruster_matrices(ferry)
    rng = np.random.default_rng(2)
    stack_a = np.stack([a + np.pad(rng.normal(size=(3, 3)) * 0.05, ((3, 3), (3, 3))) for _ in range(4)])
    stack_b = np.repeat(b[None], 4, axis=0)
    for ts in (0.5, 10.0, 40.0):
        ad, bd = zero_order_hold_batch(stack_a, stack_b, ts)
        for k in range(4):
            want_a, want_b = zero_order_hold(stack_a[k], stack_b[k], ts)
            assert np.allclose(ad[k], want_a, rtol=1e-10, atol=1e-12 * np.abs(want_a).max())
            assert np.allclose(bd[k], want_b, rtol=1e-10, atol=1e-12 * np.abs(want_b).max())
