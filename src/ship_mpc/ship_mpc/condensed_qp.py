"""Condensed MPC quadratic program, built once; per step only vectors change.

Decision ``z = [w; eps]``: the scaled input sequence ``v = D_v w`` (``du`` for the
integral-action form, ``u`` for the plain form) and one slack ``eps >= 0`` (a share of
the thrust bound) for the soft thrust bounds.  With the prediction (thesis 3.8)
``X = Phi x0 + Gamma v`` and the input sequence ``U = L v + K u_prev`` (3.19: ``L = I_L``,
``K = I_M`` for ``du``; ``L = I``, ``K = 0`` for ``u``)::

    min  (X - X_ref)' Qbar (X - X_ref) + v' Rbar v + s_q eps^2 + s_l eps
    s.t. v_min <= v <= v_max                   (hard input-rate bounds)
         u_min - b eps <= U <= u_max + b eps   (soft thrust bounds, 3.22/3.23; rows divided by b)
         0 <= eps

``Qbar = blkdiag(Q, ..., Q, P)``.  Written in ``z`` it is ``0.5 z' H z + f' z`` with the
constant ``H`` and ``f = F x0 + G r + f_c`` (``r`` the output reference), and the constraint
bounds ``upper = c + E u_prev``.  ``H``, ``F``, ``G``, ``c``, ``E`` are computed here once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ship_mpc.linear_model import DiscreteModel

HESSIAN_REGULARISATION = 1e-12  # relative to the largest diagonal entry (normalised to 1)


@dataclass(frozen=True)
class QpData:
    """The constant parts of the QP and the maps that give its per-step vectors."""

    h: np.ndarray  # (nz, nz) Hessian, normalised so that max(diag) = 1
    f_x0: np.ndarray  # (nz, nx) f = f_x0 @ x0 + f_r @ r
    f_r: np.ndarray  # (nz, nr)
    f_const: np.ndarray  # (nz,) the slack's linear weight
    a: np.ndarray  # (m, nz) general constraint rows
    upper_const: np.ndarray  # (m,) upper = upper_const + upper_u_prev @ u_prev
    upper_u_prev: np.ndarray  # (m, nu)
    box_lower: np.ndarray  # (nz,)
    box_upper: np.ndarray  # (nz,)
    v_scale: np.ndarray  # (nv,) physical v = v_scale * w
    phi: np.ndarray  # prediction X = phi x0 + gamma v  (for the predicted path)
    gamma: np.ndarray
    horizon: int
    nu: int
    has_slack: bool

    @property
    def nz(self) -> int:
        """Number of decision variables."""
        return self.h.shape[0]

    def linear_term(self, x0: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``f`` for this step's state and reference."""
        return self.f_x0 @ x0 + self.f_r @ r + self.f_const

    def row_upper(self, u_prev: np.ndarray) -> np.ndarray:
        """Upper bounds of the general rows for the previous command ``u_prev``."""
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
             soft: bool = True) -> QpData:
    """Assemble the condensed QP (see the module docstring).

    ``q_stage`` and ``p_terminal`` weigh the state (nx x nx); ``r_input`` weighs ``v``
    (nu x nu); ``x_ref_map`` (nx x nr) turns the reference ``r`` into the state reference;
    ``v_bound`` is the symmetric bound of ``v`` (the rate bound for ``rate_form``, else
    ignored in favour of the thrust bounds), also used to scale ``w = v / v_bound``.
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
    l_w = lower_tri @ d_v
    bound_scale = np.tile(0.5 * (u_max - u_min), n)
    u_max_s, u_min_s = np.tile(u_max, n), np.tile(u_min, n)

    has_slack = soft
    nz = n * nu + (1 if has_slack else 0)
    h = np.zeros((nz, nz))
    h[: n * nu, : n * nu] = h_v
    f_x0 = np.zeros((nz, f_x0_v.shape[1]))
    f_x0[: n * nu] = f_x0_v
    f_r = np.zeros((nz, f_r_v.shape[1]))
    f_r[: n * nu] = f_r_v
    rows = np.zeros((2 * n * nu, nz))
    rows[: n * nu, : n * nu], rows[n * nu:, : n * nu] = l_w, -l_w
    if has_slack:
        h[-1, -1] = slack_quadratic
        rows[: n * nu, -1] = rows[n * nu:, -1] = -bound_scale
    upper_const = np.concatenate([u_max_s, -u_min_s])
    upper_u_prev = np.vstack([-k_prev, k_prev])
    # rows in shares of the bound rather than newtons: every row and its bound of order 1
    row_scale = 1.0 / np.concatenate([bound_scale, bound_scale])
    rows *= row_scale[:, None]
    upper_const = upper_const * row_scale
    upper_u_prev = upper_u_prev * row_scale[:, None]

    # |w| <= 1 is the rate bound; the plain form's thrust bounds are the rows above
    box_upper = np.ones(n * nu) if rate_form else np.full(n * nu, np.inf)
    box_lower = -box_upper
    if has_slack:
        box_lower = np.append(box_lower, 0.0)
        box_upper = np.append(box_upper, np.inf)

    norm = float(np.max(np.diag(h_v)))
    if not norm > 0.0:
        raise ValueError("the MPC Hessian is zero: all weights vanish")
    h /= norm
    h[np.diag_indices(nz)] += HESSIAN_REGULARISATION  # keeps H definite when an input weight is 0
    f_x0 /= norm
    f_r /= norm
    f_const = np.zeros(nz)
    if has_slack:
        f_const[-1] = slack_linear / norm
    return QpData(h=0.5 * (h + h.T), f_x0=f_x0, f_r=f_r, f_const=f_const, a=rows, upper_const=upper_const,
                  upper_u_prev=upper_u_prev, box_lower=box_lower, box_upper=box_upper,
                  v_scale=scale, phi=phi, gamma=gamma, horizon=n, nu=nu, has_slack=has_slack)
