"""QP solver backends behind one interface: set up once, then update vectors and solve.

* :class:`DaqpBackend` - DAQP's ``daqp.Model``: exact dual active-set method; the model
  keeps its working set between solves (warm start).  The default: exact and fastest.
* :class:`OsqpBackend` - OSQP (ADMM), as the design asks; warm started, with polishing.
  At its default tolerances its first move can be far from the optimum, so the defaults
  in config are eps 1e-7 with polishing.  It solves in slack columns scaled so that each
  slack's linear (exact-penalty) weight is at most 1 (:func:`osqp_column_scale`).

Both solve ``min 0.5 z'Hz + f'z  s.t.  box_lower <= z <= box_upper,  A z <= upper``.
Per solve the linear term, the row bounds and, when given, the obstacle block of ``A``
change; ``hard=True`` fixes every slack at zero (the hard problem, for the exact-penalty check).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from ship_mpc.condensed_qp import QpData


@dataclass(frozen=True)
class QpSolution:
    """What a backend returns for one solve."""

    z: np.ndarray
    ok: bool
    status: str
    iterations: int
    solve_time_s: float
    duals: np.ndarray | None = None  # multipliers: nz box bounds, then the general rows
    infeasible: bool = False  # the solver proved the problem infeasible
    iteration_limit: bool = False  # the solver stopped at its iteration limit (feasibility unknown)


class QpBackend(Protocol):
    """The interface every backend implements."""

    name: str

    def solve(self, f: np.ndarray, row_upper: np.ndarray, obstacle_rows: np.ndarray | None = None,
              hard: bool = False) -> QpSolution:
        """Solve with the linear term ``f`` and general-row upper bounds ``row_upper``;
        ``obstacle_rows`` replaces the obstacle block of ``A``; ``hard`` zeroes the slacks."""
        ...

    def set_inputs_hessian(self, h_inputs: np.ndarray) -> None:
        """Replace the inputs' block of ``H`` (nv x nv) for the next solves (the turning
        prediction's per-step cost, ship_mpc.rti_model); the slacks' block stays."""
        ...


def obstacle_block(qp: QpData) -> slice:
    """Rows of ``A`` that change per step (empty when there are none)."""
    g = qp.group("obstacle")
    return g.rows if g is not None else slice(0, 0)


def hard_box_upper(qp: QpData) -> np.ndarray:
    """The box upper bounds with every slack fixed at zero."""
    upper = qp.box_upper.copy()
    for g in qp.groups:
        upper[g.slack_index] = 0.0
    return upper


DAQP_INFEASIBLE = -1  # DAQP's exit flags (daqp/include/constants.h: EXIT_INFEASIBLE, EXIT_ITERLIMIT)
DAQP_ITERATION_LIMIT = -4


class DaqpBackend:
    """DAQP with a persistent workspace (``daqp.Model``)."""

    name = "daqp"

    def __init__(self, qp: QpData, iter_limit: int, primal_tol: float) -> None:
        import daqp

        self._qp = qp
        self._model = daqp.Model()
        self._model.settings = {"iter_limit": int(iter_limit), "primal_tol": float(primal_tol)}
        n_box = qp.nz
        self._lower = np.concatenate([qp.box_lower, np.full(qp.a.shape[0], -1e30)])
        self._upper = np.concatenate([qp.box_upper, qp.upper_const])
        self._lower[np.isneginf(self._lower)] = -1e30
        self._upper[np.isposinf(self._upper)] = 1e30
        self._n_box = n_box
        self._a = np.ascontiguousarray(qp.a, dtype=float)
        self._block = obstacle_block(qp)
        self._soft_box = self._upper[:n_box].copy()
        self._hard_box = np.minimum(hard_box_upper(qp), 1e30)
        self._h = qp.h.copy()
        self._h_changed = False
        flag, _ = self._model.setup(qp.h, np.zeros(qp.nz), self._a, self._upper.copy(), self._lower.copy())
        if flag < 0:
            raise RuntimeError(f"DAQP setup failed with exit flag {flag}")

    def set_inputs_hessian(self, h_inputs: np.ndarray) -> None:
        nv = h_inputs.shape[0]
        self._h[:nv, :nv] = h_inputs
        self._h_changed = True

    def solve(self, f: np.ndarray, row_upper: np.ndarray, obstacle_rows: np.ndarray | None = None,
              hard: bool = False) -> QpSolution:
        start = time.perf_counter()
        self._upper[self._n_box:] = row_upper
        self._upper[:self._n_box] = self._hard_box if hard else self._soft_box
        h = None
        if self._h_changed:
            h, self._h_changed = self._h, False
        if obstacle_rows is not None:
            self._a[self._block] = obstacle_rows
            self._model.update(H=h, f=f, A=self._a, bupper=self._upper)
        else:
            self._model.update(H=h, f=f, bupper=self._upper)  # the lower bounds never change
        z, _, flag, info = self._model.solve()
        elapsed = time.perf_counter() - start
        ok = flag >= 1
        return QpSolution(np.asarray(z, dtype=float), ok, f"exitflag {flag}", int(info["iterations"]), elapsed,
                          np.asarray(info["lam"], dtype=float), flag == DAQP_INFEASIBLE, flag == DAQP_ITERATION_LIMIT)


def osqp_column_scale(qp: QpData) -> np.ndarray:
    """Per variable ``d`` of the change ``z = d * y`` OSQP solves in: 1 for the inputs, and
    ``1 / f_slack`` for a slack whose linear weight ``f_slack`` exceeds 1.

    Why: OSQP scales the whole cost by the largest |q| entry.  The exact-penalty weight of
    the thrust slack (1e9 in config: ~86 in the normalised units where max diag H = 1) is
    four orders above the inputs' linear terms, so that scaling shrinks the inputs' part of
    the cost and ADMM ends "solved inaccurate" at max_iter on steps pressing the bounds.
    In ``y`` the slack's weight is 1; the problem and its optimum are the same (a change
    of variables, not of the penalty), and the row multipliers are unchanged.
    """
    d = np.ones(qp.nz)
    for g in qp.groups:
        weight = abs(float(qp.f_const[g.slack_index]))
        if weight > 1.0:
            d[g.slack_index] = 1.0 / weight
    return d


class OsqpBackend:
    """OSQP on the condensed QP, set up once and warm started, in the variables ``y = z / d``
    (:func:`osqp_column_scale`); solutions and multipliers are returned for ``z``."""

    name = "osqp"

    def __init__(self, qp: QpData, eps_abs: float, eps_rel: float, polish: bool, max_iter: int,
                 adaptive_rho_interval: int) -> None:
        import osqp

        self._qp = qp
        # the identity (box rows) above the general rows, every general entry kept in the
        # pattern, so that a new obstacle block is an update of the values, not of the structure
        nz, m = qp.nz, qp.a.shape[0]
        self._d = d = osqp_column_scale(qp)
        # box rows stay the identity on y (bounds divided by d); general rows are A diag(d)
        dense = np.vstack([np.eye(nz), qp.a * d])
        pattern = np.vstack([np.eye(nz), np.ones((m, nz))]) != 0.0
        rows_idx, cols_idx = np.nonzero(pattern.T)  # column-major: CSC order
        a = sp.csc_matrix((dense.T[rows_idx, cols_idx], (cols_idx, rows_idx)), shape=(nz + m, nz))
        a.sort_indices()
        self._dense = dense
        self._pattern_t = (rows_idx, cols_idx)
        self._block = obstacle_block(qp)
        self._lower = np.concatenate([qp.box_lower / d, np.full(m, -np.inf)])
        self._upper = np.concatenate([qp.box_upper / d, qp.upper_const])
        self._upper[self._upper >= 1e30] = np.inf
        self._soft_box = qp.box_upper / d
        self._hard_box = hard_box_upper(qp) / d
        self._n_box = qp.nz
        self._solver = osqp.OSQP()
        p_scaled = qp.h * np.outer(d, d)
        p_upper = np.triu(np.ones((qp.nz, qp.nz)))  # the full upper triangle in the pattern (updates keep it)
        self._p_pattern = np.nonzero(p_upper.T)  # column-major order, as CSC stores it
        self._p_dense = p_scaled.copy()
        p_csc = sp.csc_matrix((p_scaled.T[self._p_pattern], (self._p_pattern[1], self._p_pattern[0])),
                              shape=(qp.nz, qp.nz))
        p_csc.sort_indices()
        self._solver.setup(P=p_csc, q=np.zeros(qp.nz), A=a,
                           l=self._lower, u=self._upper.copy(), eps_abs=eps_abs, eps_rel=eps_rel,
                           polishing=polish, max_iter=int(max_iter), warm_starting=True, verbose=False,
                           adaptive_rho_interval=int(adaptive_rho_interval))
        self._p_new: np.ndarray | None = None

    def set_inputs_hessian(self, h_inputs: np.ndarray) -> None:
        nv = h_inputs.shape[0]
        self._p_dense[:nv, :nv] = h_inputs * np.outer(self._d[:nv], self._d[:nv])
        self._p_new = self._p_dense.T[self._p_pattern]

    def solve(self, f: np.ndarray, row_upper: np.ndarray, obstacle_rows: np.ndarray | None = None,
              hard: bool = False) -> QpSolution:
        start = time.perf_counter()
        self._upper[self._n_box:] = np.where(row_upper >= 1e30, np.inf, row_upper)
        self._upper[:self._n_box] = self._hard_box if hard else self._soft_box
        q = f * self._d
        if self._p_new is not None:
            self._solver.update(Px=self._p_new)
            self._p_new = None
        if obstacle_rows is not None:
            self._dense[self._n_box + self._block.start:self._n_box + self._block.stop] = obstacle_rows * self._d
            self._solver.update(q=q, u=self._upper, Ax=self._dense.T[self._pattern_t])
        else:
            self._solver.update(q=q, u=self._upper)
        result = self._solver.solve(raise_error=False)
        elapsed = time.perf_counter() - start
        ok = result.info.status_val == 1 and result.x is not None and np.all(np.isfinite(result.x))
        z = self._d * np.asarray(result.x, dtype=float) if result.x is not None else np.full(self._qp.nz, np.nan)
        duals = None
        if ok and result.y is not None:
            duals = np.asarray(result.y, dtype=float).copy()
            duals[:self._n_box] /= self._d  # a box row bounds y = z / d: its multiplier on z is y's / d
        status = str(result.info.status)
        return QpSolution(z, bool(ok), status, int(result.info.iter), elapsed, duals,
                          "primal infeasible" in status.lower(), "maximum iterations" in status.lower())


def make_backend(name: str, qp: QpData, settings: dict[str, float]) -> QpBackend:
    """The backend called ``name`` ('daqp' or 'osqp') with its settings."""
    if name == "daqp":
        return DaqpBackend(qp, int(settings["daqp.iter_limit"]), settings["daqp.primal_tol"])
    if name == "osqp":
        return OsqpBackend(qp, settings["osqp.eps_abs"], settings["osqp.eps_rel"], bool(settings["osqp.polish"]),
                           int(settings["osqp.max_iter"]), int(settings["osqp.adaptive_rho_interval"]))
    raise ValueError(f"unknown QP backend {name!r} (daqp or osqp)")


def solve_exact(qp: QpData, f: np.ndarray, row_upper: np.ndarray, a: np.ndarray | None = None,
                box_upper: np.ndarray | None = None) -> np.ndarray:
    """Reference solution by quadprog (Goldfarb-Idnani, exact); for tests and benchmarks.

    ``a`` replaces the general rows (e.g. with this step's obstacle block), ``box_upper``
    the box (e.g. :func:`hard_box_upper`); rows with an inactive bound are left out.
    Raises ValueError when the problem is infeasible.
    """
    import quadprog

    a = qp.a if a is None else a
    box_upper = qp.box_upper if box_upper is None else box_upper
    active = row_upper < 1e29
    rows = [-a[active]]
    bounds = [-row_upper[active]]
    finite_lo = np.isfinite(qp.box_lower)
    finite_hi = np.isfinite(box_upper)
    eye = np.eye(qp.nz)
    rows += [eye[finite_lo], -eye[finite_hi]]
    bounds += [qp.box_lower[finite_lo], -box_upper[finite_hi]]
    c = np.vstack(rows).T
    b = np.concatenate(bounds)
    return quadprog.solve_qp(qp.h, -f, c, b, 0)[0]
