"""Safe control inside the MPC (issue 9), without ROS: exact-penalty slacks, obstacle rows on
the predicted hull, speed rows, the astern bound, and the QP against an independent direct
(uncondensed) formulation solved by cvxpy + Clarabel."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ship_gnc_model.dynamics import ShipModel
from ship_gnc_sim.experiments import controller_settings
from ship_mpc.controller import MpcController, StepLimits
from ship_mpc.obstacle_rows import half_planes, hull_points_prediction
from ship_mpc.qp_backends import hard_box_upper, solve_exact
from ship_mpc.settings import thrust_bounds
from ship_navigation.state_generator import StateGenerator, reference_in_vessel_frame
from ship_plant.simulator import PlantSimulator

DEG = math.pi / 180.0


def lti_settings(vessel, **overrides):
    """The stack's settings on the thesis's vessel-parallel prediction with a set-point: the QP
    built once, which these tests compare with independent formulations (the turning
    prediction's own tests: src/ship_mpc/test/test_mpc_turning.py)."""
    return controller_settings(vessel, **{"prediction": "parallel", "reference_mode": "setpoint", **overrides})
# a wall across the bow 450 m ahead (vessel-parallel frame: x forward, y starboard) in a wide box
WALL_AHEAD = np.array([[-400.0, -300.0], [450.0, -300.0], [450.0, 300.0], [-400.0, 300.0]])


def moving_state(ferry, surge_mps: float, ts_s: float = 10.0) -> np.ndarray:
    """Navigation state of a ship steady at ``surge_mps`` on its heading: it sailed
    ``surge_mps * Ts`` in the last step, with the thrust that balances its damping."""
    from ship_gnc_model.dynamics import damping_force

    state = np.zeros(18)
    state[0] = surge_mps * ts_s
    state[12] = surge_mps
    state[15:18] = damping_force(ferry, np.array([surge_mps, 0.0, 0.0]))
    return state


def documented_cost(mpc: MpcController, w: np.ndarray, eps: float) -> float:
    """The module docstring's cost at x0 = 0, r = 0, written from the settings alone."""
    s, qp = mpc.settings, mpc.qp
    n, nx = s.horizon_steps, mpc.model.nx
    q = mpc.model.c.T @ np.diag(s.q_output) @ mpc.model.c
    q[:9, :9] += np.diag(s.q_delta)
    v = qp.v_scale * w
    x = (qp.gamma @ v).reshape(n, nx)
    tracking = sum(x[k] @ (mpc.p_terminal if k == n - 1 else q) @ x[k] for k in range(n))
    inputs = sum(v[3 * k:3 * k + 3] @ np.diag(s.q_input) @ v[3 * k:3 * k + 3] for k in range(n))
    return float(tracking + inputs + s.slack_quadratic * eps**2 + s.slack_linear * eps)


def test_qp_objective_is_half_the_documented_cost_including_the_slack(ferry):
    """0.5 z'Hz + f'z is the documented cost times one constant for every z, the slack's
    linear term included (it was doubled against the docstring before issue 9)."""
    mpc = MpcController(ferry, lti_settings(ferry))
    qp = mpc.qp
    thrust = qp.group("thrust").slack_index
    rng = np.random.default_rng(3)
    ratios = []
    for _ in range(4):
        z = np.zeros(qp.nz)
        z[:60] = rng.uniform(-1.0, 1.0, 60)
        z[thrust] = rng.uniform(0.0, 1e-3)
        ratios.append((0.5 * z @ qp.h @ z + qp.f_const @ z) / documented_cost(mpc, z[:60], z[thrust]))
        z[:60] = 0.0  # the slack alone: linear and quadratic parts in the same proportion
        ratios.append((0.5 * z @ qp.h @ z + qp.f_const @ z) / documented_cost(mpc, z[:60], z[thrust]))
    assert np.allclose(ratios, ratios[0], rtol=1e-6)


def recorded_states(ferry, steps: int = 150):
    """(state, reference) of a closed loop pushed hard against the thrust bounds."""
    mpc = MpcController(ferry, lti_settings(ferry))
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


@pytest.mark.slow
def test_default_penalty_is_exact_over_a_run_pressing_the_thrust_bounds(ferry):
    """With the default weights and no re-solve, the soft QP's slack is zero in every step
    of the run (the hard problem is always feasible there) and its solution is the hard one."""
    mpc = MpcController(ferry, lti_settings(ferry))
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


@pytest.mark.slow
def test_a_too_small_penalty_never_shows_while_the_hard_problem_is_feasible(ferry):
    """Exact by construction (issue 17): the hard problem is solved first, so even a linear
    weight far below the multipliers never lets a slack through on a feasible step, and the
    weights stay as configured (no ratchet across steps)."""
    weak = lti_settings(ferry, **{"scaled.slack_linear": 1.0, "scaled.slack_quadratic": 1.0})
    mpc = MpcController(ferry, weak)
    weights = mpc.f_const.copy()
    for state, ref, u_prev in recorded_states(ferry):
        mpc.u_prev = u_prev
        step = mpc.step(state, ref)
        assert step.status == "optimal"
        assert max(step.slacks.values()) <= 1e-9  # the hard problem is feasible in every step here
        assert not step.hard_infeasible and not step.hard_iteration_limit
    assert np.array_equal(mpc.f_const, weights)


def bow_crossing(mpc: MpcController, step, normals, offsets) -> float:
    """Largest excursion (m) of any predicted hull corner across the half-planes (exact rotation)."""
    pts = hull_points_prediction(mpc.qp, step.x0, step.z, mpc.settings.hull_points_body)
    return float(np.max(pts.reshape(-1, 2) @ normals.T - offsets))


def test_constrained_controller_keeps_the_hull_out_of_a_half_plane_the_unconstrained_crosses(ferry):
    """A ship at 4 m/s with its reference 900 m ahead and a wall 450 m ahead: unconstrained,
    its predicted bow crosses the wall; constrained, every predicted corner stays behind the
    wall by the margin (after one step the rows are linearised at the plan's own headings)."""
    normals, offsets = half_planes(WALL_AHEAD)
    state, ref = moving_state(ferry, 4.0), np.array([900.0, 0.0, 0.0])
    free = MpcController(ferry, lti_settings(ferry)).step(state, ref)
    mpc = MpcController(ferry, lti_settings(ferry))
    assert bow_crossing(mpc, free, normals, offsets) > 50.0
    limits = StepLimits(normals, offsets)
    mpc.step(state, ref, limits)
    state_next = state.copy()  # same situation one step on: the plan's headings are now known
    mpc.u_prev = np.zeros(3)
    step = mpc.step(state_next, ref, limits)
    assert step.slacks["obstacle"] == 0.0
    assert bow_crossing(mpc, step, normals, offsets) <= -mpc.settings.obstacle_margin_m + 1e-3


def test_speed_rows_bound_predicted_surge_and_sway(ferry):
    mpc = MpcController(ferry, lti_settings(ferry))
    state, ref = moving_state(ferry, 0.5), np.array([2000.0, 300.0, 0.0])
    free = MpcController(ferry, lti_settings(ferry)).step(state, ref)
    nu_free = (free.x0 @ mpc.qp.nu_x0.T + mpc.qp.nu_w @ free.z).reshape(-1, 3)[:, :2] + state[12:14]
    assert np.max(np.abs(nu_free[:, 0])) > 1.5
    step = mpc.step(state, ref, StepLimits(speed_limit_mps=(1.5, 0.2)))
    nu = (mpc.qp.nu_x0 @ step.x0 + mpc.qp.nu_w @ step.z).reshape(-1, 3)[:, :2] + state[12:14]
    assert step.slacks["speed"] <= 1e-9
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
    state = moving_state(ferry, 3.0)  # stop hard: the plan wants full astern
    for _ in range(30):
        step = mpc.step(state, np.array([-200.0, 0.0, 0.0]))
        assert step.u[0] >= -1.5e6 * (1.0 + 1e-9)
    assert step.u[0] < -1.4e6


REGULARISATION = 1e-10  # relative, on every variable: the unweighted states make G singular otherwise


# --- the same QP written directly (uncondensed, states as variables), solved by quadprog ------
def direct_first_move(mpc: MpcController, state, ref, limits: StepLimits, previous, u_prev):
    """du_0 and the obstacle slack of the uncondensed problem, built from the model, the
    documented cost and the rows' definitions alone (no matrix of the condensed QP).

    Variables ``[x_1..x_N, w_0..w_{N-1}, eps_thrust, eps_obstacle]`` with ``du = du_max * w``;
    the dynamics are equality constraints; quadprog (Goldfarb-Idnani, exact active set).
    """
    import quadprog
    import scipy.linalg

    s, model = mpc.settings, mpc.model
    n, nx, nu = s.horizon_steps, model.nx, 3
    q = model.c.T @ np.diag(s.q_output) @ model.c
    q[:9, :9] += np.diag(s.q_delta)
    x0, x_ref = mpc.initial_state(state), np.concatenate([np.zeros(nx - 3), ref])
    d = np.diag(s.du_max)
    ix = lambda k: slice(k * nx, (k + 1) * nx)  # noqa: E731 - x_{k+1}
    iw = lambda k: slice(n * nx + k * nu, n * nx + (k + 1) * nu)  # noqa: E731
    nvar = n * nx + n * nu + 2
    et, eo = nvar - 2, nvar - 1
    # cost: sum (x - x_ref)' W (x - x_ref) + w' D R D w + s_q eps^2 + s_l eps  (quadprog: 0.5 z'Gz - a'z)
    blocks = [mpc.p_terminal if k == n - 1 else q for k in range(n)] + [d @ np.diag(s.q_input) @ d] * n
    g = scipy.linalg.block_diag(*blocks, np.diag([s.slack_quadratic, s.obstacle_slack[0]]))
    lin = np.zeros(nvar)
    for k in range(n):
        lin[ix(k)] = -(blocks[k] + blocks[k].T) @ x_ref
    lin[et], lin[eo] = s.slack_linear, s.obstacle_slack[1]
    g = g + g.T  # 2 W
    eq_rows, eq_rhs, ge_rows, ge_rhs = [], [], [], []
    for k in range(n):  # x_{k+1} = A x_k + B D w_k
        row = np.zeros((nx, nvar))
        row[:, ix(k)] = np.eye(nx)
        row[:, iw(k)] = -model.b @ d
        rhs = model.a @ x0 if k == 0 else np.zeros(nx)
        if k:
            row[:, ix(k - 1)] = -model.a
        eq_rows.append(row)
        eq_rhs.append(rhs)
    bound = 0.5 * (s.u_max - s.u_min)
    for k in range(n):
        for j in range(nu):
            e = np.zeros(nvar)
            e[iw(k).start + j] = 1.0
            ge_rows += [e, -e]  # |w| <= 1
            ge_rhs += [-1.0, -1.0]
            # u_k = u_prev + sum_{i<=k} du_i within the bounds, softened by eps_thrust * bound
            cum = np.zeros(nvar)
            for i in range(k + 1):
                cum[iw(i).start + j] = s.du_max[j] / bound[j]
            upper_row, lower_row = -cum, cum.copy()  # as ">= rhs" rows, thrust in shares of the bound
            upper_row[et] = lower_row[et] = 1.0
            ge_rows += [upper_row, lower_row]
            ge_rhs += [(u_prev[j] - s.u_max[j]) / bound[j], (s.u_min[j] - u_prev[j]) / bound[j]]
    for k in range(n):  # hull rows: the corner leaning furthest across each edge at the guide heading
        psi_bar = previous[k, 2]
        c, sn = math.cos(psi_bar), math.sin(psi_bar)
        rot, d_rot = np.array([[c, -sn], [sn, c]]), np.array([[-sn, -c], [c, -sn]])
        speed = np.linalg.norm(previous[k, :2] - (previous[k - 1, :2] if k else np.zeros(2))) / s.sample_time_s
        margin = min(s.obstacle_margin_m + s.obstacle_margin_per_mps * speed, s.obstacle_margin_max_m)
        for normal, offset in zip(limits.normals, limits.offsets):
            # the two corners leaning furthest across the edge at the guide heading, every edge
            for corner in sorted(s.hull_points_body, key=lambda pt: -float(normal @ rot @ pt))[:2]:
                lean = normal @ (d_rot @ corner)
                row = np.zeros(nvar)  # n'(pos + R c + (psi - psi_bar) R' c) <= offset - margin + eps
                row[ix(k).start + nx - 3:ix(k).start + nx - 1] = normal
                row[ix(k).start + nx - 1] = lean
                row[eo] = -1.0
                ge_rows.append(-row)
                ge_rhs.append(-(offset - margin - normal @ rot @ corner + psi_bar * lean))
    for slack in (et, eo):
        ge_rows.append(np.eye(nvar)[slack])
        ge_rhs.append(0.0)
    a_eq, b_eq = np.vstack(eq_rows), np.concatenate(eq_rhs)
    cmat = np.vstack([a_eq, *ge_rows])
    bvec = np.concatenate([b_eq, ge_rhs])
    # variables scaled to unit curvature where they are weighted (z = S y), the cost to unit size:
    # the weights span many decades and quadprog factorises G itself
    diag = np.diag(g)
    scale_v = np.where(diag > 0.0, 1.0 / np.sqrt(np.where(diag > 0.0, diag, 1.0)), 1.0)
    g_s = scale_v[:, None] * g * scale_v[None, :]
    g_s = 0.5 * (g_s + g_s.T) + REGULARISATION * np.eye(nvar)
    sol = quadprog.solve_qp(g_s, -lin * scale_v, (cmat * scale_v[None, :]).T, bvec, meq=len(b_eq))[0] * scale_v
    return s.du_max * sol[iw(0)], float(sol[eo])


@pytest.mark.slow
@pytest.mark.parametrize("wall_m", [200.0, 110.0])
def test_condensed_qp_matches_an_independent_direct_formulation(ferry, wall_m):
    """Thrust bounds pressed and obstacle rows active, the ship at 4 m/s toward a wall (200 m:
    feasible, the rows bind and brake it; 110 m: it cannot stop in time, so the obstacle slack
    is positive in both formulations): the first move agrees to 1e-6 of the rate bound.  The
    obstacle slack weighs 1e6 per m here, an exact penalty from the start (the default starts
    lower and is raised by the controller's check, which the direct formulation does not do)."""
    box = WALL_AHEAD.copy()
    box[1:3, 0] = wall_m
    normals, offsets = half_planes(box)
    limits = StepLimits(normals, offsets)
    mpc = MpcController(ferry, lti_settings(ferry, **{"constraints.obstacle.slack_linear_per_m": 1e6,
                                                             "constraints.obstacle.slack_quadratic_per_m2": 1e4}))
    state, ref = moving_state(ferry, 4.0), np.array([900.0, 30.0, 5.0 * DEG])
    u_prev = np.array([3.5e6, 0.0, 0.0])
    mpc.u_prev = u_prev.copy()
    first = mpc.step(state, ref, limits)  # sets the plan whose headings linearise the rows
    previous = mpc._previous_poses(state)
    mpc.u_prev = u_prev.copy()
    upper, a_obstacle = mpc._row_bounds(state, mpc._x0_of_state @ state, limits)
    upper, a_obstacle = upper.copy(), a_obstacle.copy()
    step = mpc.step(state, ref, limits)
    assert first.status == step.status == "optimal"
    du_direct, eps_direct = direct_first_move(mpc, state, ref, limits, previous, u_prev)
    assert np.max(np.abs((step.u - u_prev) - du_direct) / mpc.settings.du_max) <= 1e-6
    groups = {g.name: g for g in mpc.qp.groups}
    thrust_rows, obstacle_rows = groups["thrust"].rows, groups["obstacle"].rows
    assert np.max(mpc.qp.a[thrust_rows] @ step.z - upper[thrust_rows]) > -1e-6  # a thrust bound active
    assert np.max(a_obstacle @ step.z - upper[obstacle_rows]) > -1e-6  # an obstacle row active
    if wall_m < 150.0:
        assert step.hard_infeasible and eps_direct > 1.0
        assert step.slacks["obstacle"] == pytest.approx(eps_direct, rel=1e-6)
    else:
        assert step.slacks["obstacle"] == 0.0 and abs(eps_direct) < 1e-7


def test_hull_corners_match_the_judges_pentagon(ferry):
    from ship_gnc_model.hull import HullShape, hull_polygon

    pts = HullShape(ferry.length_m, ferry.beam_m).outline_frd
    outline = hull_polygon(0.0, 0.0, 0.0, ferry.length_m, ferry.beam_m)  # ENU yaw 0: x forward, y left
    flu = {(round(x, 9), round(y, 9)) for x, y in outline.exterior.coords[:-1]}
    assert flu == {(round(x, 9), round(-y, 9)) for x, y in pts}
