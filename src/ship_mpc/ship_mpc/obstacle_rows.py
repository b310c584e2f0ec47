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

from ship_gnc_common.frames import rotation_3dof, vector_enu_to_ned
from ship_mpc.condensed_qp import INACTIVE_ROW, QpData

MIN_EDGE_M = 1e-6  # shorter polygon edges carry no direction and are dropped
CORNERS_PER_EDGE = 2  # candidate rows per edge and step: the hull points leaning furthest across it


def hull_corners_frd(length_m: float, beam_m: float) -> np.ndarray:
    """The vertices (5 x 2, FRD: forward, starboard) of the pentagon hull that the outcome
    judge also uses: a rectangle aft tapering to the bow over one beam."""
    half_l, half_b = 0.5 * length_m, 0.5 * beam_m
    return np.array([[half_l, 0.0], [half_l - beam_m, half_b], [-half_l, half_b], [-half_l, -half_b],
                     [half_l - beam_m, -half_b]])


def half_planes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (M, 2) and offsets (M,) with ``n' p <= d`` inside a convex polygon.

    Either orientation; a repeated closing vertex and zero-length edges are dropped.
    Raises ValueError for fewer than three distinct vertices, non-finite or non-convex input.
    """
    pts = np.asarray(vertices, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise ValueError("corridor vertices must be finite (x, y) pairs")
    keep = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1) > MIN_EDGE_M
    pts = pts[keep]
    if len(pts) < 3:
        raise ValueError(f"corridor needs at least 3 distinct vertices, got {len(pts)}")
    edges = np.roll(pts, -1, axis=0) - pts
    cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    scale = float(np.max(np.abs(edges))) ** 2
    if not (np.all(cross >= -1e-9 * scale) or np.all(cross <= 1e-9 * scale)) or abs(float(np.sum(cross))) == 0.0:
        raise ValueError("corridor polygon is not convex")
    sign = 1.0 if np.sum(cross) > 0 else -1.0  # counter-clockwise: outward normal is the edge turned right
    normals = sign * np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    offsets = np.einsum("ij,ij->i", normals, pts)
    return normals, offsets


def corridor_in_vessel_frame(vertices_enu: np.ndarray, origin_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-planes of a ``map`` (ENU) polygon in the vessel-parallel frame at ``origin_ned``
    (``[N, E, psi]``: the ship's pose that the navigation state is taken about)."""
    pts = np.asarray(vertices_enu, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError("corridor vertices must be (x east, y north) pairs")
    ned = np.array([vector_enu_to_ned(p) for p in pts]) - np.asarray(origin_ned[:2], dtype=float)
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

    def prepare(self, normals: np.ndarray, offsets: np.ndarray, x0: np.ndarray,
                previous: np.ndarray | None) -> None:
        """Linearise every edge's row for every step: half-planes ``n' p <= d`` in the
        vessel-parallel frame, the QP's initial state ``x0`` and the previous plan's poses
        (N x 3, this frame; None: the free response stands in).  Row ``(k, j)`` reads
        ``g_kj' pose_k <= h_kj`` on the predicted pose ``[x, y, psi]`` of step k."""
        qp, n = self.qp, self.qp.horizon
        normals = np.asarray(normals, dtype=float)
        self._free = free = (qp.pose_x0 @ x0).reshape(n, 3)  # the prediction with zero input changes
        guide = free if previous is None else previous
        # margin per step from the planned speed: wider where the plan is fast
        path = np.vstack([np.zeros((1, 2)), guide[:, :2]])
        speed = np.linalg.norm(np.diff(path, axis=0), axis=1) / self.ts
        margin = np.minimum(self.margin_m + self.margin_per_mps * speed, self.margin_max_m)  # (n,)
        offsets = np.asarray(offsets, dtype=float)[None, :] - margin[:, None]  # (n, M)
        psi_bar = guide[:, 2]
        c, s = np.cos(psi_bar), np.sin(psi_bar)
        px, py = self.points[:, 0], self.points[:, 1]
        # R(psi_bar) c and dR/dpsi c for every step (n) and hull point (P): (n, P, 2)
        rc = np.stack([c[:, None] * px - s[:, None] * py, s[:, None] * px + c[:, None] * py], axis=2)
        drc = np.stack([-s[:, None] * px - c[:, None] * py, c[:, None] * px - s[:, None] * py], axis=2)
        lean = np.einsum("npd,md->nmp", rc, normals)  # (n, M, P): n_j' R c
        # the two hull points leaning furthest across each edge: at a fixed heading the first
        # binds alone, but with the heading free the plan could turn the second (the other end
        # of a ship lying along a quay) into the edge while easing the first
        top = np.argsort(-lean, axis=2)[..., :min(CORNERS_PER_EDGE, lean.shape[2])]  # (n, M, c)
        steps = np.arange(n)[:, None, None]
        lean_top = np.take_along_axis(lean, top, axis=2)  # (n, M, c)
        slope = np.einsum("nmcd,md->nmc", drc[steps, top], normals)  # n_j' R'(psi_bar) c
        edges = np.broadcast_to(normals[None, :, None, :], (*top.shape, 2))
        self._g = np.concatenate([edges, slope[..., None]], axis=3).reshape(n, -1, 3)  # (n, M c, 3)
        off = np.broadcast_to(offsets[:, :, None], top.shape)
        self._h = (off - lean_top + psi_bar[:, None, None] * slope).reshape(n, -1)  # (n, M c)
        self._h[self.steps:] = INACTIVE_ROW
        self._clearance = (off - (guide[:, :2] @ normals.T)[:, :, None] - lean_top).reshape(n, -1)

    def violation(self, pose: np.ndarray) -> float:
        """Largest excess (m) of any prepared row at the predicted poses (N x 3)."""
        return float(np.max(np.einsum("nmc,nc->nm", self._g, pose) - self._h))

    def block(self) -> tuple[np.ndarray, np.ndarray]:
        """(obstacle block of A, its upper bounds): the ``K`` edges nearest to the guide
        poses per step, in the decision variables, from the last :meth:`prepare`."""
        qp, n, k = self.qp, self.qp.horizon, self.k
        take = min(k, self._g.shape[1])
        steps = np.arange(n)[:, None]
        nearest = np.argsort(self._clearance, axis=1)[:, :take]  # (n, take)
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


def hull_points_prediction(qp: QpData, x0: np.ndarray, z: np.ndarray, hull_points_frd: np.ndarray) -> np.ndarray:
    """Predicted hull points (N, P, 2) of a solution, in the vessel-parallel frame (exact rotation)."""
    pose = (qp.pose_x0 @ x0 + qp.pose_w @ z).reshape(qp.horizon, 3)
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    pts = np.asarray(hull_points_frd, dtype=float)
    x = pose[:, 0, None] + c[:, None] * pts[:, 0] - s[:, None] * pts[:, 1]
    y = pose[:, 1, None] + s[:, None] * pts[:, 0] + c[:, None] * pts[:, 1]
    return np.stack([x, y], axis=2)
