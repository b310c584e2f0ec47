"""A prediction that turns: the condensed QP's positions rotated with the planned headings. No ROS.

The MPC's model (:mod:`ship_mpc.linear_model`, thesis 2.37) lives in the vessel-parallel
frame: heading, body velocity and thrust are exactly linear there (``psi_dot = r``,
``M nu_dot + D nu = tau``), but the position is not: over predicted step ``i`` the ship's
centre moves by ``R(psi_mid_i) d_i``, where ``d_i`` is the step's displacement in body axes
(what the linear model calls the position increment, ``x_b`` integrating ``nu``) and
``psi_mid_i = (psi_{i-1} + psi_i) / 2`` the heading over the step (second-order accurate for
the step's rotation).  The linear model moves it by ``d_i`` alone (vessel-parallel: the
centre does not turn with the ship).

Real-time-iteration style, one QP per step: the product is linearised about a guide - the
previous plan shifted by one step, or, without one, the reference trajectory::

    R(psi) d ~ R(psi_bar) d + R'(psi_bar) d_bar (psi - psi_bar)

exact on the guide and affine in the decision variables (``d`` and ``psi`` are linear maps of
them, from the LTI prediction).  With ``psi_bar = 0`` and ``d_bar = 0`` it is the linear
model's prediction, term by term (a test keeps it so).

Only the position rows of the prediction change, so of the Hessian only the terms involving
them are formed per step: with ``G`` the scaled prediction of the inputs, ``P`` its position
rows and ``O`` the others, ``G' Q G = A_OO + B' G_P + G_P' B + G_P' Q_PP G_P`` with the constant
``A_OO = G_O' Q_OO G_O`` (plus the input weight) and ``B = Q_PO G_O``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ship_mpc.condensed_qp import HESSIAN_REGULARISATION, QpData


@dataclass(frozen=True)
class TurnedPrediction:
    """One step's prediction maps: pose ``[x, y, psi]`` (N, 3) = ``free + w @ z[:nv]``."""

    free: np.ndarray  # (N, 3) the poses with zero input changes (vessel-parallel frame)
    w: np.ndarray  # (N, 3, nv) their derivative in the scaled inputs
    hessian: np.ndarray  # (nv, nv) the inputs' block of H (normalised as the QP's)
    linear: np.ndarray  # (nv,) the inputs' part of f

    def poses(self, z: np.ndarray) -> np.ndarray:
        """(N, 3) predicted poses of a solution ``z``."""
        nv = self.w.shape[2]
        return self.free + self.w @ z[:nv]


class TurningPrediction:
    """Per-step position maps and cost of the condensed QP, linearised about a guide."""

    def __init__(self, qp: QpData, q_stage: np.ndarray, p_terminal: np.ndarray, r_input: np.ndarray,
                 pose_index: int) -> None:
        n, nu = qp.horizon, qp.nu
        nx = qp.phi.shape[1]
        nv = n * nu
        self.n, self.nx, self.nv, self.pose_index = n, nx, nv, pose_index
        g = qp.gamma * qp.v_scale[None, :]  # prediction in the scaled inputs w
        g3 = g.reshape(n, nx, nv)
        phi3 = qp.phi.reshape(n, nx, nx)
        self._g, self._phi3 = g, phi3
        self._g_disp, self._phi_disp = g3[:, 0:2, :].copy(), phi3[:, 0:2, :].copy()  # body displacement d_i
        psi_row = pose_index + 2
        self._g_psi, self._phi_psi = g3[:, psi_row, :].copy(), phi3[:, psi_row, :].copy()
        e_psi = np.zeros((1, nx))
        e_psi[0, psi_row] = 1.0
        # heading over step i: the mean of its start (x0's for the first) and its end
        self._g_mid = 0.5 * (np.vstack([np.zeros((1, nv)), self._g_psi[:-1]]) + self._g_psi)
        self._phi_mid = 0.5 * (np.vstack([e_psi, self._phi_psi[:-1]]) + self._phi_psi)
        blocks = np.stack([p_terminal if k == n - 1 else q_stage for k in range(n)])  # (N, nx, nx)
        self._q = blocks
        pos = np.array([pose_index, pose_index + 1])
        self._q_pp = blocks[:, pos][:, :, pos]  # (N, 2, 2)
        g_o = g3.copy()
        g_o[:, pos, :] = 0.0
        self._g_o = g_o.reshape(n * nx, nv)
        q_g_o = np.einsum("kab,kbz->kaz", blocks, g_o)
        r_bar = np.kron(np.eye(n), r_input) * np.outer(qp.v_scale, qp.v_scale)
        self._a_oo = self._g_o.T @ q_g_o.reshape(n * nx, nv) + r_bar
        self._b = q_g_o[:, pos, :].reshape(2 * n, nv)  # Q_PO G_O
        full = g.T @ np.einsum("kab,kbz->kaz", blocks, g3).reshape(n * nx, nv) + r_bar
        self.norm = float(np.max(np.diag(full)))  # build_qp's normalisation (the same matrices)
        self._pos = pos

    def guide_from_poses(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(psi_mid (N,), body displacement (N, 2)) of a pose sequence (N + 1, 3) starting at
        the present step: the guide a reference trajectory gives."""
        p = np.asarray(poses, dtype=float)
        mid = 0.5 * (p[:-1, 2] + p[1:, 2])
        step = np.diff(p[:, :2], axis=0)
        c, s = np.cos(mid), np.sin(mid)
        return mid, np.column_stack([c * step[:, 0] + s * step[:, 1], -s * step[:, 0] + c * step[:, 1]])

    def guide_from_plan(self, x0: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(headings psi_i (N + 1,) from x0's, body displacements (N, 2)) of a plan, before shifting."""
        psi = np.concatenate([[x0[self.pose_index + 2]], self._phi_psi @ x0 + self._g_psi @ w])
        disp = self._phi_disp @ x0 + self._g_disp @ w
        return psi, disp

    def predict(self, x0: np.ndarray, x_ref: np.ndarray, psi_mid: np.ndarray, disp: np.ndarray) -> TurnedPrediction:
        """Maps and cost for the QP's state ``x0`` (nx,), state reference ``x_ref`` (N, nx) and
        the guide: headings over each step ``psi_mid`` (N,) and body displacements ``disp`` (N, 2)."""
        c, s = np.cos(psi_mid), np.sin(psi_mid)
        gd = self._g_disp
        rot = np.empty_like(gd)
        rot[:, 0] = c[:, None] * gd[:, 0] - s[:, None] * gd[:, 1]
        rot[:, 1] = s[:, None] * gd[:, 0] + c[:, None] * gd[:, 1]
        tang = np.column_stack([-s * disp[:, 0] - c * disp[:, 1], c * disp[:, 0] - s * disp[:, 1]])  # R' d_bar
        rot += tang[:, :, None] * self._g_mid[:, None, :]
        g_p = np.cumsum(rot, axis=0)  # (N, 2, nv)
        d_free = self._phi_disp @ x0
        m_free = self._phi_mid @ x0
        step_free = np.column_stack([c * d_free[:, 0] - s * d_free[:, 1], s * d_free[:, 0] + c * d_free[:, 1]])
        step_free += tang * (m_free - psi_mid)[:, None]
        p_free = x0[self.pose_index:self.pose_index + 2] + np.cumsum(step_free, axis=0)
        n, nv = self.n, self.nv
        g_pf = g_p.reshape(2 * n, nv)
        cross = self._b.T @ g_pf
        hess = self._a_oo + cross + cross.T + g_pf.T @ np.einsum("kab,kbz->kaz", self._q_pp, g_p).reshape(2 * n, nv)
        x_free = (self._phi3 @ x0)
        x_free[:, self._pos] = p_free
        qe = np.einsum("kab,kb->ka", self._q, x_free - x_ref)
        lin = self._g_o.T @ qe.ravel() + g_pf.T @ qe[:, self._pos].ravel()
        hess = 0.5 * (hess + hess.T) / self.norm
        hess[np.diag_indices(nv)] += HESSIAN_REGULARISATION
        free = np.column_stack([p_free, self._phi_psi @ x0])
        w = np.concatenate([g_p, self._g_psi[:, None, :]], axis=1)
        return TurnedPrediction(free, w, hess, lin / self.norm)
