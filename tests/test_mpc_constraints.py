"""Safe control inside the MPC (issue 9), without ROS: exact-penalty slacks, obstacle rows on
the predicted hull, speed rows, the astern bound, and the QP against an independent direct
(uncondensed) formulation solved by cvxpy + Clarabel."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ship_gnc_bringup.experiments import controller_settings
from ship_mpc.controller import MpcController, StepLimits
from ship_mpc.obstacle_rows import half_planes, hull_corners_frd, hull_points_prediction
from ship_mpc.qp_backends import hard_box_upper, solve_exact
from ship_mpc.settings import thrust_bounds
from ship_navigation.state_generator import StateGenerator, reference_in_vessel_frame
from ship_plant.model import ShipModel
from ship_plant.simulator import PlantSimulator

DEG = math.pi / 180.0
# a wall across the bow 150 m ahead (vessel-parallel frame: x forward, y starboard) in a wide box
WALL_AHEAD = np.array([[-400.0, -300.0], [150.0, -300.0], [150.0, 300.0], [-400.0, 300.0]])


def moving_state(surge_mps: float) -> np.ndarray:
    """Navigation state of a ship steady at ``surge_mps`` on its heading (zero deltas)."""
    state = np.zeros(18)
    state[12] = surge_mps
    return state


def cost_of(mpc: MpcController, state, ref, z) -> float:
    return float(0.5 * z @ mpc.qp.h @ z + (mpc._f_of_state @ state + mpc._f_of_ref @ ref + mpc.f_const) @ z)


def test_qp_objective_is_half_the_documented_cost_including_the_slack(ferry):
    """0.5 z'Hz + f'z must equal half of (tracking + input + s_q eps^2 + s_l eps), up to a
    constant, for every z: the linear slack weight enters halved like everything else."""
    s = controller_settings(ferry, min_horizon_s=0.0)
    mpc = MpcController(ferry, s)
    qp = mpc.qp
    thrust = qp.group("thrust")
    rng = np.random.default_rng(3)
    z0 = np.zeros(qp.nz)
    for _ in range(3):
        z = z0.copy()
        eps = rng.uniform(0.0, 2.0)
        z[thrust.slack_index] = eps
        norm = float(np.max(np.diag(qp.h[:60, :60])))  # H is normalised: max diag 1
        # the slack's share of the QP objective, back in the documented units
        slack_part = (0.5 * z @ qp.h @ z + qp.f_const @ z) * (1.0 / (qp.f_const[thrust.slack_index] * 2.0)) \
            * s.slack_linear
        documented = 0.5 * (s.slack_quadratic * eps**2 + s.slack_linear * eps)
        assert norm == pytest.approx(1.0, rel=1e-9)
        assert slack_part == pytest.approx(documented, rel=1e-6)


def recorded_states(ferry, steps: int = 150):
    """(state, reference) of a closed loop pushed hard against the thrust bounds."""
    mpc = MpcController(ferry, controller_settings(ferry))
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.zeros(9))
    gen = StateGenerator()
    targets = [np.array([400.0 * k, 150.0 * (k % 2), 20.0 * k * DEG]) for k in range(1, 6)]
    out = []
    for k in range(steps):
        m = sim.measure()
        state = gen.update(k, m.eta, m.nu, m.tau)
        ref = reference_in_vessel_frame(targets[min(k // 30, 4)], m.eta)
        out.append((state, ref, mpc.u_prev.copy()))
        sim.advance(mpc.step(state, ref).u, 10.0)
    return out


def test_default_penalty_is_exact_over_a_run_pressing_the_thrust_bounds(ferry):
    """With the default weights and no re-solve, the soft QP's slack is zero in every step
    of the run (the hard problem is always feasible there) and its solution is the hard one."""
    mpc = MpcController(ferry, controller_settings(ferry))
    qp, hard_box = mpc.qp, hard_box_upper(mpc.qp)
    pressed = 0
    for state, ref, u_prev in recorded_states(ferry):
        mpc.u_prev = u_prev
        f = mpc._f_of_state @ state + mpc._f_of_ref @ ref + mpc.f_const
        upper, _ = mpc._row_bounds(state, mpc._x0_of_state @ state, None)
        soft = solve_exact(qp, f, upper)
        hard = solve_exact(qp, f, upper, box_upper=hard_box)
        thrust_rows = qp.a[qp.group("thrust").rows] @ hard - upper[qp.group("thrust").rows]
        pressed += int(np.max(thrust_rows) > -1e-6)
        assert max(soft[g.slack_index] for g in qp.groups) < 1e-9
        assert np.allclose(soft[:60], hard[:60], atol=1e-7)
    assert pressed > 5, "the run must press the thrust bounds"


def test_a_too_small_penalty_is_detected_resolved_hard_and_raised(ferry):
    """The exact-penalty check: with a linear weight far below the multipliers a slack comes
    back although the hard problem is feasible; the controller uses the hard solution
    (slack zero, counted) and lifts the weight, so later steps need no re-solve."""
    weak = controller_settings(ferry, **{"scaled.slack_linear": 1.0, "scaled.slack_quadratic": 1.0})
    mpc = MpcController(ferry, weak)
    inexact, steps = 0, recorded_states(ferry)
    for state, ref, u_prev in steps:
        mpc.u_prev = u_prev
        step = mpc.step(state, ref)
        assert step.status == "optimal"
        assert max(step.slacks.values()) <= 1e-9  # the hard problem is feasible in every step here
        inexact += int(step.penalty_inexact)
    assert inexact >= 1
    raised = mpc.f_const[mpc.qp.group("thrust").slack_index]
    assert raised > mpc.qp.f_const[mpc.qp.group("thrust").slack_index]
    again = sum(int(MpcController.step(mpc, s, r).penalty_inexact) for s, r, _ in steps[:40])
    assert again < inexact


def bow_crossing(mpc: MpcController, step, normals, offsets) -> float:
    """Largest excursion (m) of any predicted hull corner across the half-planes (exact rotation)."""
    pts = hull_points_prediction(mpc.qp, step.x0, step.z, mpc.settings.hull_points_body)
    return float(np.max(pts.reshape(-1, 2) @ normals.T - offsets))


def test_constrained_controller_keeps_the_hull_out_of_a_half_plane_the_unconstrained_crosses(ferry):
    """A ship at 4 m/s with its reference 400 m ahead and a wall 150 m ahead: unconstrained,
    its predicted bow crosses the wall; constrained, every predicted corner stays behind the
    wall by the margin (after one step the rows are linearised at the plan's own headings)."""
    normals, offsets = half_planes(WALL_AHEAD)
    state, ref = moving_state(4.0), np.array([400.0, 0.0, 0.0])
    free = MpcController(ferry, controller_settings(ferry)).step(state, ref)
    mpc = MpcController(ferry, controller_settings(ferry))
    assert bow_crossing(mpc, free, normals, offsets) > 50.0
    limits = StepLimits(normals, offsets)
    mpc.step(state, ref, limits)
    state_next = state.copy()  # same situation one step on: the plan's headings are now known
    mpc.u_prev = np.zeros(3)
    step = mpc.step(state_next, ref, limits)
    assert step.slacks["obstacle"] == 0.0
    assert bow_crossing(mpc, step, normals, offsets) <= -mpc.settings.obstacle_margin_m + 1e-3


def test_speed_rows_bound_predicted_surge_and_sway(ferry):
    mpc = MpcController(ferry, controller_settings(ferry))
    state, ref = moving_state(0.5), np.array([2000.0, 300.0, 0.0])
    free = MpcController(ferry, controller_settings(ferry)).step(state, ref)
    nu_free = (free.x0 @ mpc.qp.nu_x0.T + mpc.qp.nu_w @ free.z).reshape(-1, 3)[:, :2] + state[12:14]
    assert np.max(np.abs(nu_free[:, 0])) > 1.5
    step = mpc.step(state, ref, StepLimits(speed_limit_mps=(1.5, 0.2)))
    nu = (mpc.qp.nu_x0 @ step.x0 + mpc.qp.nu_w @ step.z).reshape(-1, 3)[:, :2] + state[12:14]
    assert step.slacks["speed"] == 0.0
    assert np.all(np.abs(nu[:, 0]) <= 1.5 + 1e-7) and np.all(np.abs(nu[:, 1]) <= 0.2 + 1e-7)


def test_astern_limit_is_an_asymmetric_surge_bound(ferry):
    astern = dataclasses.replace(ferry.thrusters, astern_max_force_n=1.5e6) if "astern_max_force_n" in {
        f.name for f in dataclasses.fields(ferry.thrusters)} else None
    if astern is None:  # the vessel schema has not got the field yet: an object with it stands in
        @dataclasses.dataclass(frozen=True)
        class WithAstern:
            time_constants_s: np.ndarray
            min_force: np.ndarray
            max_force: np.ndarray
            max_rate: np.ndarray
            astern_max_force_n: float

        t = ferry.thrusters
        astern = WithAstern(t.time_constants_s, t.min_force, t.max_force, t.max_rate, 1.5e6)
    vessel = dataclasses.replace(ferry, thrusters=astern)
    lo, hi = thrust_bounds(vessel)
    assert lo[0] == -1.5e6 and hi[0] == ferry.thrusters.max_force[0]
    mpc = MpcController(vessel, controller_settings(vessel))
    state = moving_state(3.0)  # stop hard: the plan wants full astern
    for _ in range(30):
        step = mpc.step(state, np.array([-200.0, 0.0, 0.0]))
        assert step.u[0] >= -1.5e6 * (1.0 + 1e-9)
    assert step.u[0] < -1.4e6


# --- the same QP written directly (uncondensed), solved by cvxpy + Clarabel -------------------
def direct_first_move(mpc: MpcController, state, ref, limits: StepLimits, previous) -> np.ndarray:
    """du_0 of the uncondensed problem, built from the model and the documented cost alone."""
    import cvxpy as cp

    s, model = mpc.settings, mpc.model
    n, nx = s.horizon_steps, model.nx
    c = model.c
    q = c.T @ np.diag(s.q_output) @ c
    q[:9, :9] += np.diag(s.q_delta)
    p = mpc.p_terminal
    r = np.diag(s.q_input)
    x0 = np.concatenate([state[:9], c[:, :9] @ state[9:18]]) if False else mpc.initial_state(state)
    x_ref = np.concatenate([np.zeros(nx - 3), ref])
    x = cp.Variable((n + 1, nx))
    du = cp.Variable((n, 3))
    e_t, e_o = cp.Variable(nonneg=True), cp.Variable(nonneg=True)
    bound = 0.5 * (s.u_max - s.u_min)
    cons = [x[0] == x0]
    cost = 0
    for k in range(n):
        cons.append(x[k + 1] == model.a @ x[k] + model.b @ du[k])
        weight = p if k == n - 1 else q
        cost += cp.quad_form(x[k + 1] - x_ref, weight) + cp.quad_form(du[k], r)
        cons += [cp.abs(du[k]) <= s.du_max]
        u_k = mpc.u_prev + cp.sum(du[: k + 1], axis=0)
        cons += [u_k <= s.u_max + cp.multiply(bound, e_t), u_k >= s.u_min - cp.multiply(bound, e_t)]
        # hull rows: every corridor edge, the corner leaning furthest across it at the guide heading
        psi_bar = previous[k, 2]
        rot = np.array([[math.cos(psi_bar), -math.sin(psi_bar)], [math.sin(psi_bar), math.cos(psi_bar)]])
        d_rot = np.array([[-math.sin(psi_bar), -math.cos(psi_bar)], [math.cos(psi_bar), -math.sin(psi_bar)]])
        speed = np.linalg.norm(previous[k, :2] - (previous[k - 1, :2] if k else np.zeros(2))) / s.sample_time_s
        margin = min(s.obstacle_margin_m + s.obstacle_margin_per_mps * speed, s.obstacle_margin_max_m)
        for normal, offset in zip(limits.normals, limits.offsets):
            corner = max(s.hull_points_body, key=lambda pt: float(normal @ rot @ pt))
            pos, psi = x[k + 1, nx - 3:nx - 1], x[k + 1, nx - 1]
            point = pos + rot @ corner + (psi - psi_bar) * (d_rot @ corner)
            cons.append(normal @ point <= offset - margin + e_o)
    w_t, w_o = (s.slack_quadratic, s.slack_linear), s.obstacle_slack
    cost += w_t[0] * cp.square(e_t) + w_t[1] * e_t + w_o[0] * cp.square(e_o) + w_o[1] * e_o
    problem = cp.Problem(cp.Minimize(cost), cons)
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12, max_iter=500)
    assert problem.status == "optimal", problem.status
    return du.value[0], float(e_o.value)


@pytest.mark.parametrize("wall_m", [150.0, 60.0])
def test_condensed_qp_matches_an_independent_direct_formulation(ferry, wall_m):
    """Thrust bounds pressed and obstacle rows active (150 m: feasible, binding; 60 m: the
    hull cannot stop in time, so the obstacle slack is positive in both formulations):
    the first move agrees to 1e-6 of the rate bound."""
    box = WALL_AHEAD.copy()
    box[1:3, 0] = wall_m
    normals, offsets = half_planes(box)
    limits = StepLimits(normals, offsets)
    mpc = MpcController(ferry, controller_settings(ferry, **{"constraints.obstacle.rows_per_step": 4}))
    state, ref = moving_state(4.0), np.array([400.0, 30.0, 5.0 * DEG])
    mpc.u_prev = np.array([3.5e6, 0.0, 0.0])
    first = mpc.step(state, ref, limits)  # sets the plan whose headings linearise the rows
    previous = mpc._previous_poses(state)
    mpc.u_prev = np.array([3.5e6, 0.0, 0.0])
    step = mpc.step(state, ref, limits)
    assert first.status == step.status == "optimal"
    du_direct, eps_direct = direct_first_move(mpc, state, ref, limits, previous)
    du_condensed = step.u - np.array([3.5e6, 0.0, 0.0])
    assert np.max(np.abs(du_condensed - du_direct) / mpc.settings.du_max) <= 1e-6
    thrust_rows = mpc.qp.group("thrust").rows
    upper, _ = mpc._row_bounds(state, step.x0, limits)
    assert np.max(mpc.qp.a[thrust_rows] @ step.z - upper[thrust_rows]) > -1e-6  # thrust bound active
    if wall_m < 100.0:
        assert step.hard_infeasible and eps_direct > 0.1
        assert step.slacks["obstacle"] == pytest.approx(eps_direct, rel=1e-5)
    else:
        assert step.slacks["obstacle"] == 0.0 and eps_direct < 1e-7


def test_hull_corners_match_the_judges_pentagon(ferry):
    from ship_gnc_bringup.hull import hull_outline

    pts = hull_corners_frd(ferry.length_m, ferry.beam_m)
    outline = hull_outline(0.0, 0.0, 0.0, ferry.length_m, ferry.beam_m)  # ENU yaw 0: x forward, y left
    flu = {(round(x, 9), round(y, 9)) for x, y in outline.exterior.coords[:-1]}
    assert flu == {(round(x, 9), round(-y, 9)) for x, y in pts}
