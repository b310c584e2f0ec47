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

**Velocities along the plan too** (:class:`AlongPlanModel`): the velocity form's increments
obey ``dx_{k+1} = A_k dx_k + B_k du_k`` with ``A_k, B_k`` the zero-order hold of the full
model's Jacobian at the guide's velocity ``nu_k`` (Coriolis and quadratic damping included:
:func:`ship_gnc_model.linear.velocity_jacobians`, the one model's equations differentiated,
not re-derived).  About rest it is the LTI model of thesis 2.37 (tested); at 2.5 m/s in a
turn the sway-yaw coupling ``m u r`` it adds is ten times the linear one.  Then ``Phi``,
``Gamma`` and every map below are formed per step.

Without it only the position rows of the prediction change, so of the Hessian only the terms
involving them are formed per step: with ``G`` the scaled prediction of the inputs, ``P`` its position
rows and ``O`` the others, ``G' Q G = A_OO + B' G_P + G_P' B + G_P' Q_PP G_P`` with the constant
``A_OO = G_O' Q_OO G_O`` (plus the input weight) and ``B = Q_PO G_O``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ship_gnc_model.dynamics import ShipModel
from ship_gnc_model.linear import thruster_lag_matrix, velocity_jacobians
from ship_gnc_model.vessel import Vessel
from ship_mpc.condensed_qp import HESSIAN_REGULARISATION, QpData
from ship_mpc.linear_model import zero_order_hold_batch


class AlongPlanModel:
    """Per-step velocity-form matrices ``(A~_k, B~_k)`` linearised at velocities ``nu_k``."""

    def __init__(self, vessel: Vessel, ts_s: float, output: np.ndarray) -> None:
        self.model = ShipModel(vessel)
        self.ts_s = ts_s
        self.c = np.asarray(output, dtype=float)  # (ny, 9): y = C x
        a_thr = thruster_lag_matrix(vessel)
        self._a = np.zeros((9, 9))  # [eta_p, nu, tau]: eta_p_dot = nu, tau_dot = A_thr (u - tau)
        self._a[0:3, 3:6] = np.eye(3)
        self._a[3:6, 6:9] = np.linalg.inv(vessel.mass_matrix)
        self._a[6:9, 6:9] = -a_thr
        self._b = np.zeros((9, 3))
        self._b[6:9] = a_thr

    def continuous(self, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 9, 9), (K, 9, 3): the model's Jacobian at each velocity ``nu`` (K, 3)."""
        k = len(nu)
        a = np.repeat(self._a[None], k, axis=0)
        a[:, 3:6, 3:6] = velocity_jacobians(self.model, nu)
        return a, np.repeat(self._b[None], k, axis=0)

    def discrete(self, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Velocity form (thesis 3.16) per step: ``A~ = [[A, 0], [C A, I]]``, ``B~ = [B; C B]``."""
        ad, bd = zero_order_hold_batch(*self.continuous(nu), self.ts_s)
        k, ny = len(nu), self.c.shape[0]
        a_aug = np.zeros((k, 9 + ny, 9 + ny))
        a_aug[:, :9, :9] = ad
        a_aug[:, 9:, :9] = self.c @ ad
        a_aug[:, 9:, 9:] = np.eye(ny)
        return a_aug, np.concatenate([bd, self.c @ bd], axis=1)


@dataclass(frozen=True)
class PredictionMaps:
    """``X_k = phi[k] x0 + g[k] w`` (k = 1..N) and what the cost needs of them."""

    phi: np.ndarray  # (N, nx, nx)
    g: np.ndarray  # (N, nx, nv): in the scaled inputs w
    g_o: np.ndarray  # (N nx, nv): g with the position rows zeroed
    a_oo: np.ndarray  # (nv, nv): g_o' Q g_o + R
    b: np.ndarray  # (2N, nv): Q_PO g_o
    first: tuple[np.ndarray, np.ndarray] | None = None  # step 0's 9-state (A, B): the increment observer's


@dataclass(frozen=True)
class TurnedPrediction:
    """One step's prediction maps: pose ``[x, y, psi]`` (N, 3) = ``free + w @ z[:nv]``."""

    free: np.ndarray  # (N, 3) the poses with zero input changes (vessel-parallel frame)
    w: np.ndarray  # (N, 3, nv) their derivative in the scaled inputs
    hessian: np.ndarray  # (nv, nv) the inputs' block of H (normalised as the QP's)
    linear: np.ndarray  # (nv,) the inputs' part of f
    maps: PredictionMaps | None = None  # the step's state maps (None: the QP's LTI ones)

    def poses(self, z: np.ndarray) -> np.ndarray:
        """(N, 3) predicted poses of a solution ``z``."""
        nv = self.w.shape[2]
        return self.free + self.w @ z[:nv]


class TurningPrediction:
    """Per-step position maps and cost of the condensed QP, linearised about a guide."""

    def __init__(self, qp: QpData, q_stage: np.ndarray, p_terminal: np.ndarray, r_input: np.ndarray,
                 pose_index: int, along: AlongPlanModel | None = None) -> None:
        n, nu = qp.horizon, qp.nu
        nx = qp.phi.shape[1]
        nv = n * nu
        self.n, self.nx, self.nv, self.pose_index = n, nx, nv, pose_index
        self.along = along
        self._v_scale = qp.v_scale
        self._psi_row = pose_index + 2
        blocks = np.stack([p_terminal if k == n - 1 else q_stage for k in range(n)])  # (N, nx, nx)
        self._q = blocks
        pos = np.array([pose_index, pose_index + 1])
        self._pos = pos
        self._q_pp = blocks[:, pos][:, :, pos]  # (N, 2, 2)
        self._r_bar = np.kron(np.eye(n), r_input) * np.outer(qp.v_scale, qp.v_scale)
        g = qp.gamma * qp.v_scale[None, :]  # prediction in the scaled inputs w
        self.lti = self._maps(qp.phi.reshape(n, nx, nx), g.reshape(n, nx, nv))
        full = g.T @ np.einsum("kab,kbz->kaz", blocks, self.lti.g).reshape(n * nx, nv) + self._r_bar
        self.norm = float(np.max(np.diag(full)))  # build_qp's normalisation (the same matrices)

    def _maps(self, phi3: np.ndarray, g3: np.ndarray,
              first: tuple[np.ndarray, np.ndarray] | None = None) -> PredictionMaps:
        """The cost's constant-in-the-guide parts of one set of state maps."""
        n, nx, nv = self.n, self.nx, self.nv
        g_o = g3.copy()
        g_o[:, self._pos, :] = 0.0
        q_g_o = np.einsum("kab,kbz->kaz", self._q, g_o)
        g_o = g_o.reshape(n * nx, nv)
        a_oo = g_o.T @ q_g_o.reshape(n * nx, nv) + self._r_bar
        return PredictionMaps(phi3, g3, g_o, a_oo, q_g_o[:, self._pos, :].reshape(2 * n, nv), first)

    def maps_along(self, nu: np.ndarray) -> PredictionMaps:
        """The state maps of the model linearised at ``nu`` (N, 3): ``nu[k]`` for step k's map."""
        a, b = self.along.discrete(nu)
        n, nx, nv = self.n, self.nx, self.nv
        phi3 = np.empty((n, nx, nx))
        g3 = np.zeros((n, nx, nv))
        power = np.eye(nx)
        gam = np.zeros((nx, nv))
        bw = b * self._v_scale.reshape(n, 1, -1)  # B~_k in the scaled inputs of step k
        for k in range(n):
            power = a[k] @ power
            gam = a[k] @ gam
            gam[:, 3 * k:3 * k + 3] += bw[k]
            phi3[k], g3[k] = power, gam
        return self._maps(phi3, g3, (a[0, :9, :9].copy(), b[0, :9].copy()))

    def guide_from_poses(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(psi_mid (N,), body displacement (N, 2)) of a pose sequence (N + 1, 3) starting at
        the present step: the guide a reference trajectory gives."""
        p = np.asarray(poses, dtype=float)
        mid = 0.5 * (p[:-1, 2] + p[1:, 2])
        step = np.diff(p[:, :2], axis=0)
        c, s = np.cos(mid), np.sin(mid)
        return mid, np.column_stack([c * step[:, 0] + s * step[:, 1], -s * step[:, 0] + c * step[:, 1]])

    def guide_from_plan(self, x0: np.ndarray, w: np.ndarray,
                        maps: PredictionMaps | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(headings psi_i (N + 1,) from x0's, body displacements (N, 2), velocity changes
        ``nu_i - nu_0`` (N, 3)) of a plan, before shifting."""
        m = maps or self.lti
        x = m.phi @ x0 + m.g @ w  # (N, nx)
        psi = np.concatenate([[x0[self._psi_row]], x[:, self._psi_row]])
        return psi, x[:, 0:2], np.cumsum(x[:, 3:6], axis=0)

    def predict(self, x0: np.ndarray, x_ref: np.ndarray, psi_mid: np.ndarray, disp: np.ndarray,
                nu: np.ndarray | None = None) -> TurnedPrediction:
        """Maps and cost for the QP's state ``x0`` (nx,), state reference ``x_ref`` (N, nx) and
        the guide: headings over each step ``psi_mid`` (N,), body displacements ``disp`` (N, 2)
        and, with an :class:`AlongPlanModel`, the body velocities ``nu`` (N, 3) at which each
        step's velocity dynamics are linearised (None: the LTI model of the QP)."""
        m = self.lti if nu is None or self.along is None else self.maps_along(np.asarray(nu, dtype=float))
        n, nx, nv = self.n, self.nx, self.nv
        psi_row = self._psi_row
        g_psi, phi_psi = m.g[:, psi_row, :], m.phi[:, psi_row, :]
        e_psi = np.zeros((1, nx))
        e_psi[0, psi_row] = 1.0
        # heading over step i: the mean of its start (x0's for the first) and its end
        g_mid = 0.5 * (np.vstack([np.zeros((1, nv)), g_psi[:-1]]) + g_psi)
        phi_mid = 0.5 * (np.vstack([e_psi, phi_psi[:-1]]) + phi_psi)
        c, s = np.cos(psi_mid), np.sin(psi_mid)
        gd = m.g[:, 0:2, :]
        rot = np.empty_like(gd)
        rot[:, 0] = c[:, None] * gd[:, 0] - s[:, None] * gd[:, 1]
        rot[:, 1] = s[:, None] * gd[:, 0] + c[:, None] * gd[:, 1]
        tang = np.column_stack([-s * disp[:, 0] - c * disp[:, 1], c * disp[:, 0] - s * disp[:, 1]])  # R' d_bar
        rot += tang[:, :, None] * g_mid[:, None, :]
        g_p = np.cumsum(rot, axis=0)  # (N, 2, nv)
        d_free = m.phi[:, 0:2, :] @ x0
        m_free = phi_mid @ x0
        step_free = np.column_stack([c * d_free[:, 0] - s * d_free[:, 1], s * d_free[:, 0] + c * d_free[:, 1]])
        step_free += tang * (m_free - psi_mid)[:, None]
        p_free = x0[self.pose_index:self.pose_index + 2] + np.cumsum(step_free, axis=0)
        g_pf = g_p.reshape(2 * n, nv)
        cross = m.b.T @ g_pf
        hess = m.a_oo + cross + cross.T + g_pf.T @ np.einsum("kab,kbz->kaz", self._q_pp, g_p).reshape(2 * n, nv)
        x_free = m.phi @ x0
        x_free[:, self._pos] = p_free
        qe = np.einsum("kab,kb->ka", self._q, x_free - x_ref)
        lin = m.g_o.T @ qe.ravel() + g_pf.T @ qe[:, self._pos].ravel()
        hess = 0.5 * (hess + hess.T) / self.norm
        hess[np.diag_indices(nv)] += HESSIAN_REGULARISATION
        free = np.column_stack([p_free, phi_psi @ x0])
        w = np.concatenate([g_p, g_psi[:, None, :]], axis=1)
        return TurnedPrediction(free, w, hess, lin / self.norm, None if m is self.lti else m)
