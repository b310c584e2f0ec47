"""Corridor half-planes as linear rows of the MPC's QP: hull points stay in free water. No ROS.

Guidance publishes a convex polygon of free water around the ship and its path (contract 5,
``guidance/corridor``, ``map`` frame).  Here it becomes, for every predicted step ``k`` and
the ``K`` edges nearest to the predicted hull, one row ``n_j' p_k <= d_j - margin`` on the
hull point ``p_k`` that leans furthest across that edge.

A predicted hull point is ``p_k = [x_k, y_k] + R(psi_k) c`` (vessel-parallel frame, ``c``
in FRD body axes).  It is not linear in the heading, so the rotation is linearised about
the heading of the previous plan ``psi_bar_k`` (shifted by one step):
``R(psi_k) c ~ R(psi_bar_k) c + (psi_k - psi_bar_k) R'(psi_bar_k) c``, which is exact at the
planned heading and linear in the decision variables.  For a fixed heading the hull point
with the largest ``n_j' R c`` binds first; the others are implied, so one row per edge and
step would suffice at a fixed heading (the hull polygon is convex and the corners are its
vertices); with the heading free the two leaning furthest are candidates, and the ``K``
nearest candidates per step become rows.
"""

from __future__ import annotations

import numpy as np

from ship_gnc_common.frames import rotation_3dof, vectors_enu_to_ned
from ship_gnc_model.polygon import MIN_EDGE_M, half_planes
from ship_mpc.condensed_qp import INACTIVE_ROW, QpData

__all__ = ["CORNERS_PER_EDGE", "MIN_EDGE_M", "ObstacleRows", "corridor_in_vessel_frame", "half_planes",
           "hull_points_prediction"]
CORNERS_PER_EDGE = 2  # candidate rows per edge and step: the hull points leaning furthest across it


def corridor_in_vessel_frame(vertices_enu: np.ndarray, origin_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-planes of a ``map`` (ENU) polygon in the vessel-parallel frame at ``origin_ned``
    (``[N, E, psi]``: the ship's pose that the navigation state is taken about)."""
    pts = np.asarray(vertices_enu, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError("corridor vertices must be (x east, y north) pairs")
    ned = vectors_enu_to_ned(pts) - np.asarray(origin_ned[:2], dtype=float)
    rot = rotation_3dof(float(origin_ned[2]))[:2, :2]
    return half_planes(ned @ rot)  # rows: R(psi)^T (p - o)


class ObstacleRows:
    """Builds the obstacle block of ``A`` and its bounds each step."""

    def __init__(self, qp: QpData, hull_points_frd: np.ndarray, margin_m: float, margin_per_mps: float = 0.0,
                 margin_max_m: float = 0.0, sample_time_s: float = 1.0, steps: int | None = None) -> None:
        if qp.pose_w is None or qp.obstacle_rows_per_step <= 0:
            raise ValueError("the QP has no obstacle rows or no pose prediction maps")
        self.qp = qp
        self.points = np.asarray(hull_points_frd, dtype=float)
        if self.points.ndim != 2 or self.points.shape[1] != 2 or not len(self.points):
            raise ValueError("hull points must be a (P, 2) array in FRD")
        self.margin_m = float(margin_m)
        self.margin_per_mps = float(margin_per_mps)
        self.margin_max_m = max(float(margin_max_m), self.margin_m)
        self.ts = float(sample_time_s)
        # predicted steps that get rows: the velocity-form free response carries the last
        # step's (noisy) displacement through the whole horizon, so far steps would bind on noise
        self.steps = qp.horizon if steps is None or steps <= 0 else min(int(steps), qp.horizon)
        self.k = qp.obstacle_rows_per_step
        n = qp.horizon
        # the predicted pose rows [x_k, y_k, psi_k] of the decision variables, per step
        self._pose_w = qp.pose_w.reshape(n, 3, qp.nz)
        self._block = np.zeros((n * self.k, qp.nz))
        self._slack = qp.group("obstacle").slack_index
        self._block[:, self._slack] = -1.0
        self._upper = np.empty(n * self.k)
        self.radius = float(np.max(np.hypot(self.points[:, 0], self.points[:, 1])))  # of the hull points (m)
        self._deferred: tuple | None = None  # defer()'s arguments until the rows are needed
        self.prepared = 0  # steps whose rows were formed (diagnostics, benchmarks)
        self._lti_pose_w = self._pose_w
        self._turned_free: np.ndarray | None = None  # this step's turned prediction (use_prediction)

    def use_prediction(self, free: np.ndarray | None, pose_w: np.ndarray | None) -> None:
        """This step's pose prediction (ship_mpc.rti_model): ``free`` (N, 3) and ``pose_w``
        (N, 3, nz); None for both: the QP's linear (vessel-parallel) prediction."""
        self._turned_free = None if free is None else np.asarray(free, dtype=float)
        self._pose_w = self._lti_pose_w if pose_w is None else pose_w

    def prepare(self, normals: np.ndarray, offsets: np.ndarray, x0: np.ndarray,
                previous: np.ndarray | None) -> None:
        """Linearise every edge's row for every step: half-planes ``n' p <= d`` in the
        vessel-parallel frame, the QP's initial state ``x0`` and the previous plan's poses
        (N x 3, this frame; None: the free response stands in).  Row ``(k, j)`` reads
        ``g_kj' pose_k <= h_kj`` on the predicted pose ``[x, y, psi]`` of step k.

        Written for small arrays (N x M x P of ~20 x 6 x 5): 2-vector dot products spelled
        out and only the two chosen hull points' derivatives formed; the same arithmetic, in
        the same order, as the einsum form (tests/test_obstacle_rows_exact.py keeps it so)."""
        qp, n = self.qp, self.qp.horizon
        self._deferred = None
        self.prepared += 1
        normals = np.asarray(normals, dtype=float)
        # the prediction with zero input changes
        self._free = free = (qp.pose_x0 @ x0).reshape(n, 3) if self._turned_free is None else self._turned_free
        guide = free if previous is None else previous
        # margin per step from the planned speed: wider where the plan is fast
        step = np.empty((n, 2))
        step[0] = guide[0, :2]
        np.subtract(guide[1:, :2], guide[:-1, :2], out=step[1:])
        speed = np.sqrt(step[:, 0] * step[:, 0] + step[:, 1] * step[:, 1]) / self.ts
        margin = np.minimum(self.margin_m + self.margin_per_mps * speed, self.margin_max_m)  # (n,)
        offsets = np.asarray(offsets, dtype=float)[None, :] - margin[:, None]  # (n, M)
        psi_bar = guide[:, 2]
        c, s = np.cos(psi_bar)[:, None], np.sin(psi_bar)[:, None]
        px, py = self.points[:, 0], self.points[:, 1]
        nx, ny = normals[:, 0][None, :, None], normals[:, 1][None, :, None]
        # R(psi_bar) c for every step (n) and hull point (P), and n_j' R c: (n, M, P)
        lean = (c * px - s * py)[:, None, :] * nx + (s * px + c * py)[:, None, :] * ny
        # the two hull points leaning furthest across each edge: at a fixed heading the first
        # binds alone, but with the heading free the plan could turn the second (the other end
        # of a ship lying along a quay) into the edge while easing the first
        top = np.argsort(-lean, axis=2)[..., :min(CORNERS_PER_EDGE, lean.shape[2])]  # (n, M, c)
        lean_top = _along_last(lean, top)  # (n, M, c)
        pxt, pyt = px[top], py[top]
        c3, s3 = c[:, :, None], s[:, :, None]
        slope = (-s3 * pxt - c3 * pyt) * nx + (c3 * pxt - s3 * pyt) * ny  # n_j' R'(psi_bar) c
        g = np.empty((*top.shape, 3))
        g[..., 0], g[..., 1], g[..., 2] = nx, ny, slope
        self._g = g.reshape(n, -1, 3)  # (n, M c, 3)
        off = offsets[:, :, None]
        self._h = (off - lean_top + psi_bar[:, None, None] * slope).reshape(n, -1)  # (n, M c)
        self._h[self.steps:] = INACTIVE_ROW
        self._rank_inputs = (off, guide, normals, lean_top)  # block() ranks the rows from these

    def _clearance(self) -> np.ndarray:
        """(n, M c) clearance of every prepared row at the guide poses: block()'s ranking,
        formed only when the rows go into the QP."""
        off, guide, normals, lean_top = self._rank_inputs
        return (off - (guide[:, :2] @ normals.T)[:, :, None] - lean_top).reshape(guide.shape[0], -1)

    def defer(self, normals: np.ndarray, offsets: np.ndarray, x0: np.ndarray, previous: np.ndarray | None) -> None:
        """:meth:`prepare` when first needed (:meth:`violation`, :meth:`block`): a step whose
        relaxed plan :meth:`clears` every row never forms them."""
        self._deferred = (np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float), x0, previous)

    def _ensure(self) -> None:
        if self._deferred is not None:
            args, self._deferred = self._deferred, None
            self.prepare(*args)

    def clears(self, pose: np.ndarray) -> bool:
        """True when no row of the deferred step can be violated at the poses (N x 3): for every
        step with rows and every edge, ``n' p - (d - margin_max) + r (1 + |psi - psi_bar|) <= -1e-6``
        with ``r`` the hull points' largest radius.  A row reads ``n' p + lean + slope (psi -
        psi_bar) <= d - margin`` with ``|lean|, |slope| <= r`` (a unit normal, a rotated hull point)
        and ``margin <= margin_max``, so this bounds every row's excess from above: when it holds,
        :meth:`violation` would be below zero too (1e-6 m leaves room for rounding), and the rows
        need not be formed.  False without a deferred step (then :meth:`violation` decides)."""
        if self._deferred is None:
            return False
        normals, offsets, x0, previous = self._deferred
        k = self.steps
        psi_bar = ((self.qp.pose_x0 @ x0).reshape(-1, 3) if previous is None else previous)[:k, 2]
        p = pose[:k]
        excess = (p[:, :2] @ normals.T - offsets).max(axis=1) + self.radius * (1.0 + np.abs(p[:, 2] - psi_bar))
        return float(excess.max()) + self.margin_max_m <= -1e-6

    def violation(self, pose: np.ndarray) -> float:
        """Largest excess (m) of any prepared row at the predicted poses (N x 3)."""
        self._ensure()
        return float(np.max(np.einsum("nmc,nc->nm", self._g, pose) - self._h))

    def block(self) -> tuple[np.ndarray, np.ndarray]:
        """(obstacle block of A, its upper bounds): the ``K`` edges nearest to the guide
        poses per step, in the decision variables, from the last :meth:`prepare`."""
        self._ensure()
        qp, n, k = self.qp, self.qp.horizon, self.k
        take = min(k, self._g.shape[1])
        steps = np.arange(n)[:, None]
        nearest = np.argsort(self._clearance(), axis=1)[:, :take]  # (n, take)
        g = self._g[steps, nearest]  # (n, take, 3)
        out_a = self._block.reshape(n, k, qp.nz)
        out_u = self._upper.reshape(n, k)
        out_a[:, :take] = np.einsum("ntc,ncz->ntz", g, self._pose_w)
        out_a[:, :, self._slack] = -1.0
        out_u[:, :take] = self._h[steps, nearest] - np.einsum("ntc,nc->nt", g, self._free)
        if take < k:  # fewer edges than rows: the spare rows are switched off
            out_a[:, take:, :self._slack] = 0.0
            out_u[:, take:] = INACTIVE_ROW
        return self._block, self._upper

    def rows(self, normals: np.ndarray, offsets: np.ndarray, x0: np.ndarray,
             previous: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`prepare` then :meth:`block`."""
        self.prepare(normals, offsets, x0, previous)
        return self.block()


def _along_last(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``np.take_along_axis(values, index, axis=-1)`` for a 3-D ``values``, as one flat gather
    (the same elements; numpy's general form costs ~30 us in Python per call here)."""
    rows = values.shape[0] * values.shape[1]
    width = values.shape[2]
    flat = np.arange(0, rows * width, width)[:, None] + index.reshape(rows, -1)
    return values.reshape(-1)[flat].reshape(index.shape)


def hull_points_prediction(qp: QpData, x0: np.ndarray, z: np.ndarray, hull_points_frd: np.ndarray) -> np.ndarray:
    """Predicted hull points (N, P, 2) of a solution, in the vessel-parallel frame (exact rotation)."""
    pose = (qp.pose_x0 @ x0 + qp.pose_w @ z).reshape(qp.horizon, 3)
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    pts = np.asarray(hull_points_frd, dtype=float)
    x = pose[:, 0, None] + c[:, None] * pts[:, 0] - s[:, None] * pts[:, 1]
    y = pose[:, 1, None] + s[:, None] * pts[:, 0] + c[:, None] * pts[:, 1]
    return np.stack([x, y], axis=2)
