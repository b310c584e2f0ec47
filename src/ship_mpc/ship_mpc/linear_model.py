"""The MPC's prediction models (thesis 2.36, 2.37, 3.16), discretised by zero-order hold.

All in the vessel-parallel frame (Fossen's ``eta_p``, thesis 2.34), NED/FRD axes, SI units.
The continuous matrices (M, D and the thruster lag of the one vessel model) come from
:mod:`ship_gnc_model.linear`; here they are sampled and augmented.

* :func:`plain_model` - thesis (2.36): ``x = [eta_p, nu]``, ``u = tau`` (no thruster lag).
* :func:`thruster_model` - thesis (2.37): ``x = [eta_p, nu, tau]``, ``u = tau_cmd``.  As
  printed, (2.37) feeds ``u`` into the velocity row; the consistent model, which the plant
  integrates (2.31), is ``tau_dot = A_thr (u - tau)``: input matrix ``[0; 0; A_thr]`` and
  ``-A_thr`` in the thrust row.
* :func:`integral_action` - thesis (3.16)/(3.24): the velocity form
  ``x~ = [dx, y]``, ``A~ = [[A, 0], [C A, I]]``, ``B~ = [B; C B]``, input ``du``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ship_gnc_model.linear import plain_matrices, thruster_matrices
from ship_gnc_model.vessel import Vessel


@dataclass(frozen=True)
class DiscreteModel:
    """``x(k+1) = A x(k) + B u(k)`` with output ``y = C x``, sampled at ``ts_s``."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    ts_s: float

    @property
    def nx(self) -> int:
        """Number of states."""
        return self.a.shape[0]

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.b.shape[1]


def zero_order_hold(a: np.ndarray, b: np.ndarray, ts_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation via the exponential of ``[[A, B], [0, 0]] * Ts``."""
    nx, nu = b.shape
    block = np.zeros((nx + nu, nx + nu))
    block[:nx, :nx], block[:nx, nx:] = a, b
    phi = scipy.linalg.expm(block * ts_s)
    return phi[:nx, :nx], phi[:nx, nx:]


def plain_model(vessel: Vessel, ts_s: float) -> DiscreteModel:
    """Thesis (2.36): ``[eta_p, nu]`` driven directly by ``tau``; output the 6 states."""
    ad, bd = zero_order_hold(*plain_matrices(vessel), ts_s)
    return DiscreteModel(ad, bd, np.eye(6), ts_s)


def thruster_model(vessel: Vessel, ts_s: float, output: np.ndarray | None = None) -> DiscreteModel:
    """Thesis (2.37), made consistent with (2.31): 9 states, input the thrust command.

    ``output`` (ny x 9) selects the tracked outputs; the thesis tracks all 9 states.
    """
    ad, bd = zero_order_hold(*thruster_matrices(vessel), ts_s)
    return DiscreteModel(ad, bd, np.eye(9) if output is None else np.asarray(output, dtype=float), ts_s)


def integral_action(model: DiscreteModel) -> DiscreteModel:
    """Velocity-form augmentation (3.16): state ``[dx; y]``, input ``du``, output ``y``.

    With more outputs than inputs (the thesis's ``y = x``: 9 outputs, 3 inputs) the
    augmented pair has uncontrollable modes at z = 1 (``x(k) - A x(k-1)`` off the range
    of ``B``: the constant disturbance), so no Riccati terminal cost exists for it; with
    ``y = eta`` (3 outputs) it is stabilisable and the DARE has a solution.
    """
    a, b, c = model.a, model.b, model.c
    ny = c.shape[0]
    a_aug = np.block([[a, np.zeros((model.nx, ny))], [c @ a, np.eye(ny)]])
    b_aug = np.vstack([b, c @ b])
    c_aug = np.hstack([np.zeros((ny, model.nx)), np.eye(ny)])
    return DiscreteModel(a_aug, b_aug, c_aug, model.ts_s)


def expm_batch(m: np.ndarray) -> np.ndarray:
    """``exp(M_k)`` of a stack (K, n, n) by scaling and squaring a degree-12 Taylor series
    (relative error below 1e-15 once scaled to norm 1/2): one batched product per term,
    where scipy's expm of a stack costs a Pade solve per matrix (~100x slower here)."""
    m = np.asarray(m, dtype=float)
    norm = float(np.max(np.sum(np.abs(m), axis=-1))) if m.size else 0.0
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    a = m / 2.0 ** squarings
    eye = np.broadcast_to(np.eye(m.shape[-1]), m.shape)
    out = eye + a / 12.0
    for k in range(11, 0, -1):  # Horner: I + A/1 (I + A/2 (... (I + A/12)))
        out = eye + (a @ out) / k
    for _ in range(squarings):
        out = out @ out
    return out


def zero_order_hold_batch(a: np.ndarray, b: np.ndarray, ts_s: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`zero_order_hold` of a stack of pairs (K, nx, nx), (K, nx, nu)."""
    k, nx, nu = b.shape
    block = np.zeros((k, nx + nu, nx + nu))
    block[:, :nx, :nx], block[:, :nx, nx:] = a, b
    phi = expm_batch(block * ts_s)
    return phi[:, :nx, :nx], phi[:, :nx, nx:]
