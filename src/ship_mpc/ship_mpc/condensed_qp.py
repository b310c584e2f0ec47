"""Condensed MPC quadratic program, built once; per step only vectors change.

Decision ``z = [w; eps]``: the scaled input sequence ``v = D_v w`` (``du`` for the
integral-action form, ``u`` for the plain form) and one slack ``eps >= 0`` per soft group:
thrust (a share of the thrust bound), and, when laid out, speed (m/s) and obstacle (m).
With the prediction (thesis 3.8) ``X = Phi x0 + Gamma v`` and the input sequence
``U = L v + K u_prev`` (3.19: ``L = I_L``, ``K = I_M`` for ``du``; ``L = I``, ``K = 0`` for ``u``)::

    min  (X - X_ref)' Qbar (X - X_ref) + v' Rbar v + sum_g (s_q,g eps_g^2 + s_l,g eps_g)
    s.t. v_min <= v <= v_max                   (hard input-rate bounds)
         u_min - b eps <= U <= u_max + b eps   (soft thrust bounds, 3.22/3.23; rows divided by b)
         |nu_k[0:2]| <= limit + eps_speed      (optional: predicted surge and sway, k = 1..N)
         n_j' p_j(z) <= d_j + eps_obstacle     (optional: K rows per step, set each step)
         0 <= eps

``Qbar = blkdiag(Q, ..., Q, P)``.  Written in ``z`` it is ``0.5 z' H z + f' z``, i.e. half
the cost above (so ``H[eps, eps] = s_q`` and ``f[eps] = s_l / 2``), with the constant ``H``
and ``f = F x0 + G r + f_c`` (``r`` the output reference), and the thrust rows' bounds
``upper = c + E u_prev``.  ``H``, ``F``, ``G``, ``c``, ``E`` are computed here once; the
speed and obstacle rows' bounds and the obstacle rows themselves are set per step from
the prediction maps (``pose_*``, ``nu_*``) kept here.

Exact penalty: the linear slack weight must exceed the l1 norm of the hard problem's
multipliers of that group's rows (in the half-cost units of ``f``) for the slack to stay
zero whenever the hard problem is feasible; :mod:`ship_mpc.controller` checks it each step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ship_mpc.linear_model import DiscreteModel

HESSIAN_REGULARISATION = 1e-12  # relative to the largest diagonal entry (normalised to 1)


SLACK_GROUPS = ("thrust", "speed", "obstacle")
INACTIVE_ROW = 1e30  # an upper bound DAQP reads as +infinity: the row is skipped


@dataclass(frozen=True)
class SoftGroup:
    """One group of soft rows sharing a slack: weights in the half-cost units of ``f``."""

    name: str
    rows: slice  # general rows of this group
    slack_index: int  # index of its slack in z
    slack_linear: float  # f[slack], normalised with H


@dataclass(frozen=True)
class QpData:
    """The constant parts of the QP and the maps that give its per-step vectors."""

    h: np.ndarray  # (nz, nz) Hessian, normalised so that max(diag) = 1
    f_x0: np.ndarray  # (nz, nx) f = f_x0 @ x0 + f_r @ r
    f_r: np.ndarray  # (nz, nr)
    f_const: np.ndarray  # (nz,) the slacks' linear weights
    a: np.ndarray  # (m, nz) general constraint rows (the obstacle block is a template of zeros)
    upper_const: np.ndarray  # (m,) thrust rows: upper = upper_const + upper_u_prev @ u_prev
    upper_u_prev: np.ndarray  # (m, nu)
    box_lower: np.ndarray  # (nz,)
    box_upper: np.ndarray  # (nz,)
    v_scale: np.ndarray  # (nv,) physical v = v_scale * w
    phi: np.ndarray  # prediction X = phi x0 + gamma v  (for the predicted path)
    gamma: np.ndarray
    horizon: int
    nu: int
    has_slack: bool
    groups: tuple[SoftGroup, ...] = ()
    pose_x0: np.ndarray | None = None  # (N*3, nx): predicted output pose = pose_x0 x0 + pose_w z
    pose_w: np.ndarray | None = None  # (N*3, nz)
    nu_x0: np.ndarray | None = None  # (N*3, nx): predicted nu_k - nu_0 = nu_x0 x0 + nu_w z
    nu_w: np.ndarray | None = None  # (N*3, nz)
    obstacle_rows_per_step: int = 0

    @property
    def nz(self) -> int:
        """Number of decision variables."""
        return self.h.shape[0]

    def group(self, name: str) -> SoftGroup | None:
        """The soft group called ``name``, None when it is not laid out."""
        return next((g for g in self.groups if g.name == name), None)

    def linear_term(self, x0: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``f`` for this step's state and reference."""
        return self.f_x0 @ x0 + self.f_r @ r + self.f_const

    def row_upper(self, u_prev: np.ndarray) -> np.ndarray:
        """Upper bounds of the general rows for ``u_prev``; speed and obstacle rows inactive."""
        return self.upper_const + self.upper_u_prev @ u_prev

    def inputs(self, z: np.ndarray) -> np.ndarray:
        """Physical ``v`` sequence (N x nu) of a solution ``z``."""
        return (self.v_scale * z[: self.horizon * self.nu]).reshape(self.horizon, self.nu)

    def predict(self, x0: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Predicted states (N x nx) for the solution ``z``."""
        v = self.v_scale * z[: self.horizon * self.nu]
        return (self.phi @ x0 + self.gamma @ v).reshape(self.horizon, -1)


def prediction_matrices(model: DiscreteModel, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """``Phi`` (N nx x nx) and ``Gamma`` (N nx x N nu) of thesis (3.8)."""
    nx, nu = model.nx, model.nu
    phi = np.zeros((horizon * nx, nx))
    gamma = np.zeros((horizon * nx, horizon * nu))
    power = np.eye(nx)
    powers_b = []
    for k in range(horizon):
        powers_b.append(power @ model.b)  # A^k B
        power = model.a @ power
        phi[k * nx:(k + 1) * nx] = power  # A^(k+1)
    for row in range(horizon):
        for col in range(row + 1):
            gamma[row * nx:(row + 1) * nx, col * nu:(col + 1) * nu] = powers_b[row - col]
    return phi, gamma


def build_qp(model: DiscreteModel, horizon: int, q_stage: np.ndarray, p_terminal: np.ndarray,
             r_input: np.ndarray, x_ref_map: np.ndarray, *, rate_form: bool, v_bound: np.ndarray,
             u_min: np.ndarray, u_max: np.ndarray, slack_quadratic: float, slack_linear: float,
             soft: bool = True, speed_rows: bool = False, speed_slack: tuple[float, float] = (0.0, 0.0),
             obstacle_rows_per_step: int = 0, obstacle_slack: tuple[float, float] = (0.0, 0.0),
             pose_index: int | None = None, nu_index: int | None = None) -> QpData:
    """Assemble the condensed QP (see the module docstring).

    ``q_stage`` and ``p_terminal`` weigh the state (nx x nx); ``r_input`` weighs ``v``
    (nu x nu); ``x_ref_map`` (nx x nr) turns the reference ``r`` into the state reference;
    ``v_bound`` is the symmetric bound of ``v`` (the rate bound for ``rate_form``, else
    ignored in favour of the thrust bounds), also used to scale ``w = v / v_bound``.
    ``slack_*`` weigh the thrust slack; ``speed_slack`` and ``obstacle_slack`` are the
    (quadratic, linear) weights of the speed (per m/s) and obstacle (per m) slacks, whose
    rows exist only with ``speed_rows`` / ``obstacle_rows_per_step > 0`` (rate form only).
    ``pose_index`` / ``nu_index``: where the predicted pose ``[x, y, psi]`` and the velocity
    differences ``d_nu`` sit in the state (needed for those rows).
    """
    nx, nu, n = model.nx, model.nu, horizon
    phi, gamma = prediction_matrices(model, n)
    q_bar = np.zeros((n * nx, n * nx))
    for k in range(n):
        q_bar[k * nx:(k + 1) * nx, k * nx:(k + 1) * nx] = p_terminal if k == n - 1 else q_stage
    r_bar = np.kron(np.eye(n), r_input)
    scale = np.tile(np.asarray(v_bound, dtype=float), n)
    d_v = np.diag(scale)
    h_v = d_v @ (gamma.T @ q_bar @ gamma + r_bar) @ d_v
    f_x0_v = d_v @ gamma.T @ q_bar @ phi
    f_r_v = -d_v @ gamma.T @ q_bar @ np.tile(x_ref_map, (n, 1))

    if rate_form:
        lower_tri = np.kron(np.tril(np.ones((n, n))), np.eye(nu))  # I_L of (3.19)
        k_prev = np.tile(np.eye(nu), (n, 1))  # I_M
    else:
        lower_tri = np.eye(n * nu)
        k_prev = np.zeros((n * nu, nu))
        speed_rows, obstacle_rows_per_step = False, 0
    l_w = lower_tri @ d_v
    bound_scale = np.tile(0.5 * (u_max - u_min), n)
    u_max_s, u_min_s = np.tile(u_max, n), np.tile(u_min, n)

    # soft groups and their slacks, in this order after the n*nu inputs
    wanted = [("thrust", soft, 2 * n * nu, (slack_quadratic, slack_linear)),
              ("speed", soft and speed_rows, 4 * n, speed_slack),
              ("obstacle", soft and obstacle_rows_per_step > 0, obstacle_rows_per_step * n, obstacle_slack)]
    laid_out = [(name, m, w) for name, on, m, w in wanted if on]
    has_slack = bool(laid_out)
    nv = n * nu
    nz = nv + len(laid_out)
    m_rows = 2 * n * nu + sum(m for name, m, _ in laid_out if name != "thrust")
    h = np.zeros((nz, nz))
    h[:nv, :nv] = h_v
    f_x0 = np.zeros((nz, f_x0_v.shape[1]))
    f_x0[:nv] = f_x0_v
    f_r = np.zeros((nz, f_r_v.shape[1]))
    f_r[:nv] = f_r_v
    rows = np.zeros((m_rows, nz))
    rows[: nv, : nv], rows[nv: 2 * nv, : nv] = l_w, -l_w
    upper_const = np.full(m_rows, INACTIVE_ROW)
    upper_const[: 2 * nv] = np.concatenate([u_max_s, -u_min_s])
    upper_u_prev = np.zeros((m_rows, nu))
    upper_u_prev[: 2 * nv] = np.vstack([-k_prev, k_prev])
    # thrust rows in shares of the bound rather than newtons: every row and its bound of order 1
    row_scale = 1.0 / np.concatenate([bound_scale, bound_scale])
    rows[: 2 * nv] *= row_scale[:, None]
    upper_const[: 2 * nv] *= row_scale
    upper_u_prev[: 2 * nv] *= row_scale[:, None]

    norm = float(np.max(np.diag(h_v)))
    if not norm > 0.0:
        raise ValueError("the MPC Hessian is zero: all weights vanish")
    groups = []
    f_const = np.zeros(nz)
    next_row = 2 * nv
    for i, (name, m, (w_quad, w_lin)) in enumerate(laid_out):
        col = nv + i
        if name == "thrust":
            span = slice(0, 2 * nv)
        else:
            span = slice(next_row, next_row + m)
            next_row += m
        rows[span, col] = -1.0
        h[col, col] = w_quad
        # the QP's objective is half the cost: the linear weight halves with it
        f_const[col] = 0.5 * w_lin / norm
        groups.append(SoftGroup(name, span, col, 0.5 * w_lin / norm))

    # |w| <= 1 is the rate bound; the plain form's thrust bounds are the rows above
    box_upper = np.ones(nv) if rate_form else np.full(nv, np.inf)
    box_lower = -box_upper
    if has_slack:
        box_lower = np.append(box_lower, np.zeros(len(laid_out)))
        box_upper = np.append(box_upper, np.full(len(laid_out), np.inf))

    h /= norm
    h[np.diag_indices(nz)] += HESSIAN_REGULARISATION  # keeps H definite when an input weight is 0
    f_x0 /= norm
    f_r /= norm

    pose_x0 = pose_w = nu_x0 = nu_w = None
    if pose_index is not None:
        sel = np.concatenate([np.arange(k * nx + pose_index, k * nx + pose_index + 3) for k in range(n)])
        pose_x0 = phi[sel]
        pose_w = np.zeros((3 * n, nz))
        pose_w[:, :nv] = gamma[sel] @ d_v
    if nu_index is not None:
        sel = np.concatenate([np.arange(k * nx + nu_index, k * nx + nu_index + 3) for k in range(n)])
        cumulative = np.kron(np.tril(np.ones((n, n))), np.eye(3))  # nu_k - nu_0 = sum of d_nu
        nu_x0 = cumulative @ phi[sel]
        nu_w = np.zeros((3 * n, nz))
        nu_w[:, :nv] = cumulative @ gamma[sel] @ d_v
    if speed_rows:
        # |nu_k[0:2]| <= limit: rows [u_1, v_1, ..., -u_1, -v_1, ...] in z; bounds per step
        g = next(gr for gr in groups if gr.name == "speed")
        surge_sway = np.concatenate([[3 * k, 3 * k + 1] for k in range(n)])
        rows[g.rows.start:g.rows.start + 2 * n, :nv] = nu_w[surge_sway, :nv]
        rows[g.rows.start + 2 * n:g.rows.stop, :nv] = -nu_w[surge_sway, :nv]
    return QpData(h=0.5 * (h + h.T), f_x0=f_x0, f_r=f_r, f_const=f_const, a=rows, upper_const=upper_const,
                  upper_u_prev=upper_u_prev, box_lower=box_lower, box_upper=box_upper,
                  v_scale=scale, phi=phi, gamma=gamma, horizon=n, nu=nu, has_slack=has_slack,
                  groups=tuple(groups), pose_x0=pose_x0, pose_w=pose_w, nu_x0=nu_x0, nu_w=nu_w,
                  obstacle_rows_per_step=obstacle_rows_per_step if rate_form else 0)
