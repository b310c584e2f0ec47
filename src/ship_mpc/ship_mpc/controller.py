"""Linear MPC with integral action (thesis 3.3) and the plain variant (thesis 4.2). No ROS.

One call per control step: :meth:`MpcController.step` takes the augmented state from the
navigation block (thesis 3.4.2, vessel-parallel frame) and the reference pose in the same
frame, solves the QP and returns ``u = u_prev + du_0`` (3.20) - or, for the plain form, the
first input.  Failures fall back to the previous solution shifted by one step, then, after
``max_failures`` in a row, to zero thrust.  The output is always finite.

Optional per-step limits (:class:`StepLimits`): a convex corridor of free water (half-planes
in the vessel-parallel frame) that the predicted hull corners must keep inside, and a speed
limit on predicted surge and sway; both soft with their own slack.

Exact by construction: the hard problem (every slack fixed at zero) is solved first, and
its solution is the step's whenever it has one, so a slack can only come back on a step whose
hard problem has none.  Only then (the solver proved it infeasible, or stopped at its
iteration limit: counted apart, feasibility unknown) is the soft problem solved; its slack
weights shape that compromise alone and never change (no ratchet across steps).  This is
the exact-penalty property without needing a weight above the multipliers: the soft
problem is only ever asked where no weight could have made its slack zero.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ship_gnc_model.vessel import MISMATCH_SCALE_RANGE, Vessel, scaled_vessel
from ship_mpc.condensed_qp import INACTIVE_ROW, QpData, build_qp
from ship_mpc.increment_observer import IncrementObserver
from ship_mpc.linear_model import DiscreteModel, integral_action, plain_model, thruster_model
from ship_mpc.qp_backends import QpBackend, QpSolution, make_backend
from ship_mpc.rti_model import AlongPlanModel, TurnedPrediction, TurningPrediction

FORMULATIONS = ("integral_action", "plain")
OBSTACLE_ROW_TOLERANCE_M = 1e-7  # a relaxed solution this close to every obstacle row satisfies them
TERMINAL_COSTS = ("riccati", "weight")
OUTPUT_SETS = ("pose", "full")  # integral action tracks y = eta (3) or, as the thesis, y = x (9)
OUTPUT_MATRICES = {"pose": np.hstack([np.eye(3), np.zeros((3, 6))]), "full": np.eye(9)}
PREDICTIONS = ("turning", "parallel")  # positions rotated with the planned headings (rti_model) | thesis
REFERENCE_MODES = ("trajectory", "setpoint")  # guidance's poses over the horizon | one pose held (thesis)


@dataclass(frozen=True)
class MpcSettings:
    """Everything that defines the controller, in SI (weights per SI unit squared)."""

    formulation: str  # integral_action | plain
    sample_time_s: float
    horizon_steps: int
    output_set: str  # integral action: pose (y = eta) | full (y = x, the thesis)
    q_output: np.ndarray  # stage weight diag on y (3 or 9 for integral action, 6 for plain)
    q_delta: np.ndarray  # integral action: stage weight diag on dx (9); ignored by plain
    q_terminal: np.ndarray  # terminal weight diag on y (used when terminal_cost == 'weight')
    terminal_cost: str  # riccati | weight
    q_input: np.ndarray  # weight diag on du (integral action) or u (plain)
    slack_quadratic: float  # on eps^2, eps a share of the thrust bound
    slack_linear: float  # on eps
    u_min: np.ndarray
    u_max: np.ndarray
    du_max: np.ndarray  # hard bound on du per step (integral action)
    solver: str
    solver_settings: dict[str, float] = field(default_factory=dict)
    max_failures: int = 3
    speed_rows: bool = False  # rows |u_k|, |v_k| <= speed limit over the horizon
    speed_slack: tuple[float, float] = (1.0e4, 1.0e9)  # (quadratic per (m/s)^2, linear per m/s)
    obstacle_rows_per_step: int = 0  # corridor half-planes kept per predicted step (0: none)
    obstacle_slack: tuple[float, float] = (1.0e4, 1.0e9)  # (quadratic per m^2, linear per m)
    obstacle_margin_m: float = 0.0  # hull corners keep this far inside the corridor at rest,
    obstacle_margin_per_mps: float = 0.0  # plus this per m/s of the planned speed,
    obstacle_margin_max_m: float = 0.0  # up to this
    obstacle_steps: int = 0  # predicted steps with obstacle rows (0: the whole horizon)
    hull_points_body: np.ndarray | None = None  # (P, 2) FRD points whose predictions the rows keep inside
    # a corridor is the ship's while no hull corner stands further outside it than this (m) plus
    # this many beams (corridor_check.py; constraints.corridor_hull_tolerance_*)
    corridor_hull_tolerance_m: float = 10.0
    corridor_hull_tolerance_beams: float = 1.0
    slack_tolerance: float = 1e-9  # a slack above this is a violation to be checked
    increment_gains: tuple[float, float, float] = (1.0, 1.0, 1.0)  # observer of dx (pose, velocity,
    # thrust increments; 1: measured, the thesis): see increment_observer
    prediction: str = "turning"  # turning (rti_model, integral action only; the default) | parallel (thesis 2.37)
    reference_mode: str = "trajectory"  # trajectory (reference_path, default) | setpoint (one pose: thesis)
    rti_max_iterations: int = 3  # turning: QPs per step at most, re-linearised about the last plan while
    rti_heading_tolerance_rad: float = math.radians(1.0)  # ... its headings leave the guide's by more, or
    rti_speed_tolerance_mps: float = 0.05  # ... its surge or sway leave the guide's by more
    model_damping_scale: float = 1.0  # the MPC model's D and d = this x the vessel's (model mismatch)
    model_added_mass_scale: float = 1.0  # the MPC model's M_A = this x the vessel's


@dataclass(frozen=True)
class StepLimits:
    """Per-step constraints from guidance, in the MPC's vessel-parallel frame (NED axes
    turned by the ship's heading, origin at the ship).

    ``normals`` (M, 2) unit outward normals and ``offsets`` (M,) of the corridor's
    half-planes ``n' p <= d`` (free water itself; the controller subtracts its margin);
    ``speed_limit_mps`` the largest |surge| and |sway| over the horizon.  None: no rows.
    """

    normals: np.ndarray | None = None
    offsets: np.ndarray | None = None
    speed_limit_mps: tuple[float, float] | None = None


@dataclass(frozen=True)
class MpcStep:
    """The result of one control step."""

    u: np.ndarray  # thrust command [X, Y, N], FRD, N and N*m
    status: str  # optimal | shifted | zero
    solver_status: str
    iterations: int
    solve_time_s: float
    slack: float  # share of the thrust bound by which the soft bounds were exceeded
    x0: np.ndarray | None = None  # the QP's initial state and solution, for predicted_eta()
    z: np.ndarray | None = None
    slacks: dict[str, float] = field(default_factory=dict)  # every soft group's slack
    hard_infeasible: bool = False  # the hard problem had no solution: the soft one answered
    hard_iteration_limit: bool = False  # the hard solve stopped at the iteration limit: the soft one answered
    prediction: TurnedPrediction | None = None  # the turned pose maps of this step (turning prediction)


def validate(settings: MpcSettings) -> list[tuple[str, str]]:
    """Problems as (parameter, message) pairs; empty when the settings are usable."""
    s = settings
    problems = []
    if s.formulation not in FORMULATIONS:
        problems.append(("formulation", f"must be one of {FORMULATIONS}"))
    if s.terminal_cost not in TERMINAL_COSTS:
        problems.append(("terminal_cost", f"must be one of {TERMINAL_COSTS}"))
    if s.output_set not in OUTPUT_SETS:
        problems.append(("output_set", f"must be one of {OUTPUT_SETS}"))
    elif s.formulation == "integral_action" and s.terminal_cost == "riccati" and s.output_set == "full":
        problems.append(("terminal_cost", "riccati needs output_set 'pose': with y = x the velocity-form "
                                          "model is not stabilisable (see linear_model.integral_action)"))
    ny = 6 if s.formulation == "plain" else (3 if s.output_set == "pose" else 9)
    for name, size in (("q_output", ny), ("q_terminal", ny), ("q_delta", 9)):
        if np.asarray(getattr(s, name)).shape != (size,):
            problems.append((name, f"needs {size} weights for this formulation and output set"))
    if s.horizon_steps < 1:
        problems.append(("horizon_steps", f"N must be >= 1, got {s.horizon_steps}"))
    if not s.sample_time_s > 0.0:
        problems.append(("sample_time_s", f"Ts must be > 0, got {s.sample_time_s}"))
    for name in ("q_output", "q_terminal", "q_input", "q_delta"):
        values = np.asarray(getattr(s, name), dtype=float)
        if not np.all(np.isfinite(values)) or np.any(values < 0.0):
            problems.append((name, "weights must be finite and >= 0 (positive semidefinite)"))
    for name in ("slack_quadratic", "slack_linear"):
        if not (math.isfinite(getattr(s, name)) and getattr(s, name) >= 0.0):
            problems.append((name, "must be finite and >= 0"))
    if np.any(np.asarray(s.u_min) >= np.asarray(s.u_max)):
        problems.append(("u_min", "thrust bounds: min must be below max"))
    if np.any(np.asarray(s.du_max) <= 0.0):
        problems.append(("du_max", "input-rate bounds must be > 0 (min < max)"))
    if s.prediction not in PREDICTIONS:
        problems.append(("prediction", f"must be one of {PREDICTIONS}"))
    elif s.prediction == "turning" and s.formulation != "integral_action":
        problems.append(("prediction", "turning needs formulation integral_action (the plain form has no "
                                       "velocity-form pose rows to turn); use parallel"))
    if s.reference_mode not in REFERENCE_MODES:
        problems.append(("reference_mode", f"must be one of {REFERENCE_MODES}"))
    elif s.reference_mode == "trajectory" and s.formulation != "integral_action":
        problems.append(("reference_mode", "trajectory needs formulation integral_action; use setpoint"))
    if not 1 <= s.rti_max_iterations <= 10:
        problems.append(("rti_max_iterations", "must be 1..10 (1: one linearisation per step)"))
    for name in ("rti_heading_tolerance_rad", "rti_speed_tolerance_mps"):
        if not (math.isfinite(getattr(s, name)) and getattr(s, name) > 0.0):
            problems.append((name, "must be finite and > 0"))
    lo, hi = MISMATCH_SCALE_RANGE
    for name in ("model_damping_scale", "model_added_mass_scale"):
        value = getattr(s, name)
        if not (math.isfinite(value) and lo <= value <= hi):
            problems.append((name, f"must lie in [{lo:g}, {hi:g}] (a factor on the vessel's), got {value!r}"))
    if s.max_failures < 1:
        problems.append(("max_failures", "must be >= 1"))
    for name in ("speed_slack", "obstacle_slack"):
        if not all(math.isfinite(w) and w >= 0.0 for w in getattr(s, name)):
            problems.append((name, "slack weights must be finite and >= 0"))
    if s.obstacle_rows_per_step < 0:
        problems.append(("obstacle_rows_per_step", "must be >= 0 (0: no obstacle rows)"))
    for name in ("obstacle_margin_m", "obstacle_margin_per_mps", "obstacle_margin_max_m"):
        if not (math.isfinite(getattr(s, name)) and getattr(s, name) >= 0.0):
            problems.append((name, "must be finite and >= 0"))
    if len(s.increment_gains) != 3 or not all(0.0 < g <= 1.0 for g in s.increment_gains):
        problems.append(("increment_gains", "three gains (pose, velocity, thrust) in (0, 1]"))
    if s.obstacle_rows_per_step > 0 and (s.hull_points_body is None or np.asarray(s.hull_points_body).ndim != 2):
        problems.append(("hull_points_body", "obstacle rows need the hull points (P x 2, FRD)"))
    return problems


class MpcController:
    """Builds the QP once from the vessel and settings; :meth:`step` per control period."""

    def __init__(self, vessel: Vessel, settings: MpcSettings) -> None:
        problems = validate(settings)
        if problems:
            raise ValueError("; ".join(f"{k}: {m}" for k, m in problems))
        self.settings = s = settings
        # the controller's model of the ship; the vessel itself unless a mismatch is asked for
        vessel = scaled_vessel(vessel, s.model_damping_scale, s.model_added_mass_scale)
        self.vessel = vessel
        self.rate_form = s.formulation == "integral_action"
        if self.rate_form:
            self.model: DiscreteModel = integral_action(
                thruster_model(vessel, s.sample_time_s, OUTPUT_MATRICES[s.output_set]))
        else:
            self.model = plain_model(vessel, s.sample_time_s)
        c = self.model.c
        q_y = np.diag(np.asarray(s.q_output, dtype=float))
        q_stage = c.T @ q_y @ c
        if self.rate_form:
            q_stage[:9, :9] += np.diag(np.asarray(s.q_delta, dtype=float))
        r_in = np.diag(np.asarray(s.q_input, dtype=float))
        if s.terminal_cost == "riccati":
            # Infinite-horizon cost-to-go of the unconstrained problem: makes short horizons
            # (e.g. N = 20 at Ts = 1 s) stable.
            p_terminal = scipy.linalg.solve_discrete_are(self.model.a, self.model.b, q_stage, r_in)
        else:
            p_terminal = c.T @ np.diag(np.asarray(s.q_terminal, dtype=float)) @ c
            if self.rate_form:
                p_terminal[:9, :9] += np.diag(np.asarray(s.q_delta, dtype=float))
        ny = c.shape[0]
        # state reference: integral action [dx = 0; y = r], plain x = r
        x_ref_map = np.vstack([np.zeros((self.model.nx - ny, ny)), np.eye(ny)]) if self.rate_form else np.eye(ny)
        v_bound = s.du_max if self.rate_form else 0.5 * (s.u_max - s.u_min)
        self.qp: QpData = build_qp(self.model, s.horizon_steps, q_stage, p_terminal, r_in, x_ref_map,
                                   rate_form=self.rate_form, v_bound=np.asarray(v_bound, dtype=float),
                                   u_min=np.asarray(s.u_min, dtype=float), u_max=np.asarray(s.u_max, dtype=float),
                                   slack_quadratic=s.slack_quadratic, slack_linear=s.slack_linear,
                                   soft=self.rate_form, speed_rows=s.speed_rows, speed_slack=s.speed_slack,
                                   obstacle_rows_per_step=s.obstacle_rows_per_step,
                                   obstacle_slack=s.obstacle_slack, pose_index=self.model.nx - ny,
                                   nu_index=3)
        self.p_terminal = p_terminal
        self.turning: TurningPrediction | None = None
        # last plan's headings, body displacements and body velocities (absolute), N + 1 each
        self._guide: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._turns = s.prediction == "turning"
        self._rti_max = max(1, int(s.rti_max_iterations))
        self.last_rti_iterations = 0  # QPs (real-time iterations) of the last step
        if self.rate_form and (self._turns or s.reference_mode == "trajectory"):
            # a trajectory on the parallel model: the same maps with a zero guide (the LTI prediction);
            # turning: velocities linearised along the plan as well (rti_model.AlongPlanModel)
            along = AlongPlanModel(vessel, s.sample_time_s, OUTPUT_MATRICES[s.output_set]) if self._turns else None
            self.turning = TurningPrediction(self.qp, q_stage, p_terminal, r_in, self.model.nx - ny, along)
            self._x_ref_map = x_ref_map
            self._pose_w_nz = np.zeros((self.qp.horizon, 3, self.qp.nz))
        self.backend: QpBackend = make_backend(s.solver, self.qp, s.solver_settings)
        self._fold_linear_term()
        self.f_const = self.qp.f_const.copy()  # the slacks' linear weights (constant)
        self.u_prev = np.zeros(3)
        self._plan: np.ndarray | None = None  # last accepted v sequence (N x 3)
        self._plan_eta: np.ndarray | None = None  # its predicted poses (N x 3), vessel-parallel
        self.failures = 0
        self.obstacle_rows = None
        if self.qp.obstacle_rows_per_step > 0:
            from ship_mpc.obstacle_rows import ObstacleRows
            self.obstacle_rows = ObstacleRows(self.qp, np.asarray(s.hull_points_body, dtype=float),
                                              s.obstacle_margin_m, s.obstacle_margin_per_mps,
                                              max(s.obstacle_margin_max_m, s.obstacle_margin_m), s.sample_time_s,
                                              s.obstacle_steps)
        self._upper = np.zeros(self.qp.a.shape[0])
        # the soft groups the step path asks for, looked up once (qp.group walks the tuple)
        self._speed_group, self._obstacle_group = self.qp.group("speed"), self.qp.group("obstacle")
        self._slack_names = [g.name for g in self.qp.groups]  # and the slacks' names and columns in z
        self._slack_index = np.array([g.slack_index for g in self.qp.groups], dtype=int)
        self._a_rows: np.ndarray | None = None
        self.increments = IncrementObserver(self.model.a[:9, :9], self.model.b[:9], *s.increment_gains) \
            if self.rate_form else None
        self._du_applied = np.zeros(3)  # u(k-1) - u(k-2): the command change the ship was given
        self._observer_model: tuple[np.ndarray, np.ndarray] | None = None  # (A, B) of the last step

    @property
    def slack_groups(self) -> tuple[str, ...]:
        """The soft groups laid out in the QP (thrust, speed, obstacle), in order."""
        return tuple(self._slack_names)

    def reset(self, u_prev: np.ndarray) -> None:
        """Start from the command ``u_prev`` (e.g. the measured thrust) with no plan."""
        self.u_prev = np.asarray(u_prev, dtype=float).copy()
        self._du_applied = np.zeros(3)
        if self.increments is not None:
            self.increments.reset()
        self._plan = None
        self._plan_eta = None
        self._guide = None
        self._observer_model = None
        self.failures = 0

    def reference_vector(self, state: np.ndarray, eta_ref_b: np.ndarray) -> np.ndarray:
        """Output reference ``r``: the pose reference; with y = x also zero velocity and the
        current thrust, so that a thrust weight only damps thrust changes and never pulls
        the steady state off the pose reference."""
        if self.rate_form and self.settings.output_set == "full":
            return np.concatenate([eta_ref_b, np.zeros(3), state[15:18]])
        if self.rate_form:
            return np.asarray(eta_ref_b, dtype=float)
        return np.concatenate([eta_ref_b, np.zeros(3)])

    def initial_state(self, state: np.ndarray) -> np.ndarray:
        """The QP's state from the navigation block's 18-element state ``[dx, x]``.

        Integral action: ``[dx, C x]``; plain: ``x = [eta_b, nu_b]`` (6).
        """
        state = np.asarray(state, dtype=float)
        if self.rate_form:
            return np.concatenate([state[:9], OUTPUT_MATRICES[self.settings.output_set] @ state[9:18]])
        return state[9:15]

    def step(self, state: np.ndarray, eta_ref_b: np.ndarray, limits: StepLimits | None = None,
             reference: np.ndarray | None = None) -> MpcStep:
        """One control step from the navigation block's 18-element state.

        ``reference``: the intended poses ``[x, y, psi]`` (N + 1, 3, vessel-parallel frame of
        this step, headings continuous) at ``t_k + j Ts``, j = 0..N (guidance/reference_path);
        None: ``eta_ref_b`` held over the horizon (the thesis's set-point)."""
        state = np.asarray(state, dtype=float)
        eta_ref_b = np.asarray(eta_ref_b, dtype=float)
        if state.shape != (18,) or eta_ref_b.shape != (3,):
            raise ValueError(f"expected the 18-element state and a 3-element reference, got shapes "
                             f"{state.shape} and {eta_ref_b.shape}")
        # a NaN or Inf anywhere makes the sum non-finite: one check instead of one per element
        if not math.isfinite(float(state.sum() + eta_ref_b.sum())):
            return self._fallback(self._x0_of_state @ state, "non-finite state or reference", 0, 0.0)
        measured = state
        if self.increments is not None and not self.increments.passthrough:
            state = state.copy()
            # the last step's model: the turning prediction's first step, linearised at its velocity
            state[:9] = self.increments.update(measured[:9], self._du_applied, self._observer_model)
        x0 = self._x0_of_state @ state
        if self._turns:
            # the turned model's displacements are the body's over a step; the state's is the
            # last step's in this step's axes, turned by half the step's heading change from it
            half = 0.5 * float(x0[2])
            c, s_ = math.cos(half), math.sin(half)
            x0[0], x0[1] = c * x0[0] - s_ * x0[1], s_ * x0[0] + c * x0[1]
        if self.turning is not None and reference is not None and (
                reference.shape != (self.qp.horizon + 1, 3) or not math.isfinite(float(reference.sum()))):
            return self._fallback(x0, "reference trajectory not (N + 1) x 3 finite poses", 0, 0.0)
        soft_groups = bool(self.qp.groups)
        guide = None
        iterations, solve_time = 0, 0.0
        # real-time iteration, repeated while the plan leaves its guide (turning prediction only):
        # the model is re-linearised about the plan just solved and the QP solved again
        for rti in range(self._rti_max if self._turns else 1):
            pred, used = None, None
            if self.turning is not None:
                pred, used = self._turned(state, x0, eta_ref_b, reference, guide)
                f = self.f_const.copy()
                f[:self.turning.nv] += pred.linear
                if self._turns:  # on the parallel model the Hessian is the QP's own (a zero guide)
                    self.backend.set_inputs_hessian(pred.hessian)
                if self.obstacle_rows is not None:
                    self._pose_w_nz[:, :, :self.turning.nv] = pred.w
                    self.obstacle_rows.use_prediction(pred.free, self._pose_w_nz)
            else:
                # f = F x0 + G r + f_c with x0 and r linear in (state, reference): F and G folded into
                # two constant maps in __init__, so a step costs two products (see _fold_linear_term)
                f = self._f_of_state @ state + self._f_of_ref @ eta_ref_b + self.f_const
            upper, obstacles = self._bounds(measured, x0, limits)
            sol = self._solve(f, upper, x0, obstacles, pred, hard=soft_groups)
            infeasible = limit = False
            if soft_groups and not sol.ok and (sol.infeasible or sol.iteration_limit):
                infeasible, limit = sol.infeasible, sol.iteration_limit
                soft = self._solve(f, upper, x0, obstacles, pred, hard=False)
                sol = dataclasses.replace(soft, iterations=soft.iterations + sol.iterations,
                                          solve_time_s=soft.solve_time_s + sol.solve_time_s)
            iterations, solve_time = iterations + sol.iterations, solve_time + sol.solve_time_s
            if not sol.ok or not self._turns or rti + 1 == self._rti_max:
                break
            guide = self._plan_guide(state, x0, sol.z, pred)
            if self._guide_holds(used, guide):
                break
        if rti:  # more than one QP: the step's iterations and time are the sums
            sol = dataclasses.replace(sol, iterations=iterations, solve_time_s=solve_time)
        self.last_rti_iterations = rti + 1
        if not sol.ok:  # the hard problem's cause is kept: a soft re-solve that failed too is still counted
            return self._fallback(x0, sol.status, sol.iterations, sol.solve_time_s, infeasible, limit)
        if soft_groups and not (infeasible or limit):  # the hard problem's: its slacks are fixed at zero
            sol.z[self._slack_index] = 0.0
        plan = self.qp.inputs(sol.z)
        u = self.u_prev + plan[0] if self.rate_form else plan[0]
        if not math.isfinite(float(u.sum())):
            return self._fallback(x0, "non-finite solution", sol.iterations, sol.solve_time_s)
        self.failures = 0
        self._plan = plan
        self._du_applied = u - self.u_prev
        self.u_prev = u
        slacks = {name: max(value, 0.0) for name, value in zip(self._slack_names, sol.z[self._slack_index].tolist())}
        step = MpcStep(u.copy(), "optimal", sol.status, sol.iterations, sol.solve_time_s,
                       slacks.get("thrust", 0.0), x0, sol.z, slacks, infeasible, limit, pred)
        if self.turning is not None:
            psi, disp, d_nu = self.turning.guide_from_plan(x0, sol.z[:self.turning.nv], pred.maps)
            self._observer_model = pred.maps.first if pred.maps is not None else None
            self._guide = psi, disp, np.vstack([state[12:15], state[12:15] + d_nu])
        if self.obstacle_rows is not None:
            self._plan_eta = self.predicted_eta(step)
        return step

    def _plan_guide(self, state: np.ndarray, x0: np.ndarray, z: np.ndarray,
                    pred: TurnedPrediction) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(psi_mid (N,), body displacements (N, 2), velocities nu_k (N, 3)) of a plan of this
        step: the guide it would give a re-linearisation now."""
        psi, disp, d_nu = self.turning.guide_from_plan(x0, z[:self.turning.nv], pred.maps)
        nu0 = state[12:15]
        return 0.5 * (psi[:-1] + psi[1:]), disp, np.vstack([nu0, nu0 + d_nu[:-1]])

    def _guide_holds(self, used: tuple[np.ndarray, np.ndarray, np.ndarray],
                     plan: tuple[np.ndarray, np.ndarray, np.ndarray]) -> bool:
        """Whether the plan stays within the RTI tolerances of the guide it was linearised about."""
        heading = float(np.max(np.abs(plan[0] - used[0])))
        speed = float(np.max(np.abs(plan[2][:, :2] - used[2][:, :2])))
        return heading <= self.settings.rti_heading_tolerance_rad and speed <= self.settings.rti_speed_tolerance_mps

    def _turned(self, state: np.ndarray, x0: np.ndarray, eta_ref_b: np.ndarray, reference: np.ndarray | None,
                guide: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                ) -> tuple[TurnedPrediction, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
        """This step's turned prediction: the state reference from the poses (their steps as
        the reference increments, so the trajectory's speed is tracked too), linearised about
        the last plan shifted by one step, else the reference, else the free response."""
        turning, n = self.turning, self.qp.horizon
        ref = np.tile(eta_ref_b, (n + 1, 1)) if reference is None else np.asarray(reference, dtype=float)
        ry = ref[1:]
        if self.settings.output_set == "full":
            ry = np.hstack([ry, np.zeros((n, 3)), np.tile(state[15:18], (n, 1))])
        x_ref = ry @ self._x_ref_map.T
        if reference is not None:
            mid_r, disp_r = turning.guide_from_poses(ref)
            x_ref[:, 0:2] = disp_r
            x_ref[:, 2] = np.diff(ref[:, 2])
        if not self._turns:
            return turning.predict(x0, x_ref, np.zeros(n), np.zeros((n, 2))), None
        nu = np.repeat(state[None, 12:15], n, axis=0)  # step k's velocity map about nu_k; nu_0 measured
        if guide is not None:  # a plan of this step (a repeated real-time iteration)
            mid, disp, nu = guide
        elif self._guide is not None:
            psi_old, disp_old, nu_old = self._guide
            psi = np.concatenate([psi_old[1:], psi_old[-1:]]) - float(state[2])
            mid, disp = 0.5 * (psi[:-1] + psi[1:]), np.vstack([disp_old[1:], disp_old[-1:]])
            nu[1:] = nu_old[2:]
        elif reference is not None:
            mid, disp = mid_r, disp_r
            nu[1:, 0:2] = disp_r[1:] / self.settings.sample_time_s
            nu[1:, 2] = np.diff(ref[1:, 2]) / self.settings.sample_time_s
        else:
            psi, disp, _ = turning.guide_from_plan(x0, np.zeros(turning.nv))
            mid = 0.5 * (psi[:-1] + psi[1:])
        return turning.predict(x0, x_ref, mid, disp, nu), (mid, disp, nu)

    def _solve(self, f: np.ndarray, upper: np.ndarray, x0: np.ndarray, obstacles: bool,
               pred: TurnedPrediction | None = None, hard: bool = False) -> QpSolution:
        """Solve, trying the obstacle rows relaxed first: changing those rows of ``A`` costs the
        solver a refactorisation, and when the relaxed optimum keeps every prepared row (all
        edges, every step) it is the optimum of the full problem too (a convex QP whose optimum
        over the larger set lies in the smaller one), so most steps in open water skip it."""
        self._a_rows = None
        if not obstacles:
            return self.backend.solve(f, upper, None, hard=hard)
        rows = self._obstacle_group.rows
        upper[rows] = INACTIVE_ROW
        relaxed = self.backend.solve(f, upper, None, hard=hard)
        if not relaxed.ok and relaxed.infeasible:  # infeasible without the rows: with them too
            return relaxed
        if relaxed.ok:
            pose = pred.poses(relaxed.z) if pred is not None else \
                (self.qp.pose_x0 @ x0 + self.qp.pose_w @ relaxed.z).reshape(self.qp.horizon, 3)
            # clears(): a bound proving every row kept, without forming the rows (the answer is the
            # one violation() would give; most steps in open water end here)
            if self.obstacle_rows.clears(pose) or self.obstacle_rows.violation(pose) <= OBSTACLE_ROW_TOLERANCE_M:
                return relaxed
        self._a_rows, upper[rows] = self.obstacle_rows.block()
        full = self.backend.solve(f, upper, self._a_rows, hard=hard)
        return dataclasses.replace(full, iterations=full.iterations + relaxed.iterations,
                                   solve_time_s=full.solve_time_s + relaxed.solve_time_s)

    def _row_bounds(self, state: np.ndarray, x0: np.ndarray,
                    limits: StepLimits | None) -> tuple[np.ndarray, np.ndarray | None]:
        """Upper bounds of every general row and the obstacle block (None without a corridor),
        as the full QP of this step has them (for checks and benchmarks)."""
        upper, obstacles = self._bounds(state, x0, limits)
        if not obstacles:
            return upper, None
        block, upper[self.qp.group("obstacle").rows] = self.obstacle_rows.block()
        return upper, block

    def _bounds(self, state: np.ndarray, x0: np.ndarray, limits: StepLimits | None) -> tuple[np.ndarray, bool]:
        """Upper bounds of the thrust and speed rows; the obstacle rows prepared (True) or off."""
        qp = self.qp
        upper = self._upper
        np.matmul(qp.upper_u_prev, self.u_prev, out=upper)
        upper += qp.upper_const
        speed = self._speed_group
        if speed is not None and limits is not None and limits.speed_limit_mps is not None:
            lim = np.asarray(limits.speed_limit_mps, dtype=float)
            n = qp.horizon
            nu_pred = (qp.nu_x0 @ x0).reshape(n, 3)[:, :2] + state[12:14]  # free response
            rows = speed.rows
            upper[rows.start:rows.start + 2 * n] = (lim - nu_pred).ravel()
            upper[rows.start + 2 * n:rows.stop] = (lim + nu_pred).ravel()
        obstacle = self._obstacle_group
        if obstacle is None or self.obstacle_rows is None:
            return upper, False
        upper[obstacle.rows] = INACTIVE_ROW
        if limits is None or limits.normals is None or not len(limits.normals):
            return upper, False
        self.obstacle_rows.defer(limits.normals, limits.offsets, x0, self._previous_poses(state))
        return upper, True

    def _previous_poses(self, state: np.ndarray) -> np.ndarray | None:
        """The last plan's predicted poses moved into this step's frame and shifted by one
        step (N x 3), or None without a plan: their headings keep the obstacle rows linear."""
        if self._plan_eta is None or not len(self._plan_eta):
            return None
        dx, dy, d_psi = float(state[0]), float(state[1]), float(state[2])  # the ship's motion since, this frame
        c, s_ = math.cos(d_psi), math.sin(d_psi)
        plan = self._plan_eta
        out = np.empty_like(plan)
        # shifted by one step, the last pose held: it is the same input as the one before, so
        # its row is computed once and copied (no concatenated copy of the plan)
        shifted = len(plan) > 1
        head, prev = (out[:-1], plan[1:]) if shifted else (out, plan)
        head[:, 0] = c * prev[:, 0] + s_ * prev[:, 1] - dx
        head[:, 1] = -s_ * prev[:, 0] + c * prev[:, 1] - dy
        head[:, 2] = prev[:, 2] - d_psi
        if shifted:
            out[-1] = out[-2]
        return out

    def _fold_linear_term(self) -> None:
        """Constant maps with ``initial_state(s) = X s`` and ``f = Fs s + Fr ref + f_c``.

        Both :meth:`initial_state` and :meth:`reference_vector` are linear in the state and
        the reference; their matrices are read off by applying them to unit vectors, so the
        folded maps can never drift from the two methods they replace on the hot path.
        """
        eye_s, ref0 = np.eye(18), np.zeros(3)
        self._x0_of_state = np.column_stack([self.initial_state(e) for e in eye_s])
        r_of_state = np.column_stack([self.reference_vector(e, ref0) for e in eye_s])
        r_of_ref = np.column_stack([self.reference_vector(np.zeros(18), e) for e in np.eye(3)])
        self._f_of_state = self.qp.f_x0 @ self._x0_of_state + self.qp.f_r @ r_of_state
        self._f_of_ref = self.qp.f_r @ r_of_ref

    def _fallback(self, x0: np.ndarray, why: str, iterations: int, solve_time_s: float,
                  hard_infeasible: bool = False, hard_iteration_limit: bool = False) -> MpcStep:
        """Previous plan shifted by one step; zero thrust after ``max_failures`` in a row.
        ``hard_*``: why the soft problem was solved (it failed too), reported as on a solved step."""
        self.failures += 1
        self._plan_eta = None
        self._guide = None
        self._observer_model = None
        if self._plan is not None and self.failures < self.settings.max_failures:
            self._plan = np.vstack([self._plan[1:], np.zeros((1, 3)) if self.rate_form else self._plan[-1:]])
            u = self.u_prev + self._plan[0] if self.rate_form else self._plan[0]
            status = "shifted"
        else:
            u = np.zeros(3)
            status = "zero"
        if not np.all(np.isfinite(u)):
            u, status = np.zeros(3), "zero"
        self._du_applied = u - self.u_prev
        self.u_prev = u
        return MpcStep(u.copy(), status, why, iterations, solve_time_s, 0.0,
                       hard_infeasible=hard_infeasible, hard_iteration_limit=hard_iteration_limit)

    def predicted_eta(self, step: MpcStep) -> np.ndarray:
        """(N, 3) predicted ``[x_p, y_p, psi_p]`` (vessel-parallel) of a solved step; empty
        for a fallback.  Kept out of :meth:`step` so it costs nothing on the command path."""
        if step.z is None:
            return np.zeros((0, 3))
        if step.prediction is not None:
            return step.prediction.poses(step.z)
        states = self.qp.predict(step.x0, step.z)
        if self.rate_form:
            ny = self.model.c.shape[0]
            return states[:, self.model.nx - ny:self.model.nx - ny + 3]
        return states[:, :3]

    def unconstrained_gain(self) -> np.ndarray:
        """``-H^-1 [F G]``: the unconstrained solution map (the benchmark's floor)."""
        return -np.linalg.solve(self.qp.h, np.hstack([self.qp.f_x0, self.qp.f_r]))
