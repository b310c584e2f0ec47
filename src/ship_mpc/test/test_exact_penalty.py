"""Penalties exact by construction (issue 17): the hard problem is solved first, so a slack comes
back only on a step whose hard problem has no solution - checked against quadprog on a noisy
closed loop whose speed limit drops below the ship's speed (some steps infeasible, most not)."""

from __future__ import annotations

import numpy as np

from ship_gnc_model.dynamics import ShipModel
from ship_gnc_sim.experiments import controller_settings
from ship_mpc.controller import MpcController, StepLimits
from ship_mpc.qp_backends import hard_box_upper, solve_exact
from ship_navigation.state_generator import StateGenerator, reference_in_vessel_frame
from ship_plant.simulator import PlantSimulator


def test_a_slack_only_where_the_hard_problem_is_infeasible_on_a_noisy_run(ferry):
    settings = controller_settings(ferry, prediction="parallel", reference_mode="setpoint")
    mpc = MpcController(ferry, settings)
    qp, hard_box = mpc.qp, hard_box_upper(mpc.qp)
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.zeros(9))
    gen, rng = StateGenerator(), np.random.default_rng(11)
    target = np.array([3000.0, 0.0, 0.0])
    weights = mpc.f_const.copy()
    feasible = infeasible = 0
    for k in range(90):
        m = sim.measure()
        eta = m.eta + rng.normal(size=3) * [0.5, 0.5, 0.002]  # measurement noise
        nu = m.nu + rng.normal(size=3) * [0.02, 0.02, 0.0002]
        state = gen.update(k, eta, nu, m.tau)
        ref = reference_in_vessel_frame(target, eta)
        limit = (3.0, 0.5) if k < 40 else (0.8, 0.3)  # the limit drops below the ship's speed at step 40
        limits = StepLimits(None, None, limit)
        u_prev = mpc.u_prev.copy()
        step = mpc.step(state, ref, limits)
        assert step.status == "optimal"
        # the QP this step solved: the observer's increments, this step's rows
        seen = state.copy()
        seen[:9] = step.x0[:9]
        mpc_u, mpc.u_prev = mpc.u_prev, u_prev
        upper, _ = mpc._row_bounds(state, step.x0, limits)
        mpc.u_prev = mpc_u
        f = mpc._f_of_state @ seen + mpc._f_of_ref @ ref + mpc.f_const
        try:
            solve_exact(qp, f, upper, box_upper=hard_box)
            hard_ok = True
        except ValueError:
            hard_ok = False
        slack = max(step.slacks.values())
        if hard_ok:
            feasible += 1
            assert slack == 0.0 and not step.hard_infeasible, (k, slack)
        else:
            infeasible += 1
            assert step.hard_infeasible
        sim.advance(step.u, settings.sample_time_s)
    assert np.array_equal(mpc.f_const, weights)  # no ratchet
    # riding the limit, a noisy speed reading above it makes the first step's rows infeasible often:
    # both kinds of step occur (measured: 6 feasible, 84 infeasible)
    assert feasible >= 5 and infeasible >= 5, (feasible, infeasible)


def test_an_iteration_limit_stop_is_its_own_cause_never_an_infeasible_one(ferry):
    """A DAQP stop at its iteration limit says nothing about feasibility: the step reports it
    as such (not as infeasible: the block counts the two apart, mpc_step.py), and a soft
    re-solve that stops there too still leaves the cause on the step it falls back on."""
    import dataclasses

    # the check refuses iter_limit below 3 N (settings.py): the stop is forced here past it, as a
    # hard instance could still reach any limit
    valid = controller_settings(ferry, prediction="parallel", reference_mode="setpoint")
    limited = dataclasses.replace(valid, solver_settings={**valid.solver_settings, "daqp.iter_limit": 1.0})
    mpc = MpcController(ferry, limited)
    gen = StateGenerator()
    state = gen.update(0, np.zeros(3), np.array([2.0, 0.0, 0.0]), np.zeros(3))
    # a speed limit below the ship's speed and a far target: rows and bounds active, more than one iteration
    step = mpc.step(state, np.array([3000.0, 500.0, 0.5]), StepLimits(None, None, (0.5, 0.2)))
    assert step.hard_iteration_limit and not step.hard_infeasible, (step.status, step.solver_status)
    assert step.status in ("shifted", "zero")  # the soft re-solve stopped at the limit as well
    assert "-4" in step.solver_status
    # the same step with the default limit is solved: the stop was the limit's, not the problem's
    full = MpcController(ferry, controller_settings(ferry, prediction="parallel", reference_mode="setpoint"))
    again = full.step(state, np.array([3000.0, 500.0, 0.5]), StepLimits(None, None, (0.5, 0.2)))
    assert again.status == "optimal" and not again.hard_iteration_limit
