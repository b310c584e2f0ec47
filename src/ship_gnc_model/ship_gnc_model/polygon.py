"""Half-planes of a convex polygon: ``n' p <= d`` for every edge. No ROS.

One function for both users: the MPC turns guidance's corridor into QP rows with it, and
guidance tests whether the ship's outline is still deep inside the corridor it grew last.
"""

from __future__ import annotations

import math

import numpy as np

MIN_EDGE_M = 1e-6  # shorter polygon edges carry no direction and are dropped


def half_planes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (M, 2) and offsets (M,) with ``n' p <= d`` inside a convex polygon.

    Either orientation; a repeated closing vertex and zero-length edges are dropped.
    Raises ValueError for fewer than three distinct vertices, non-finite or non-convex input.
    A corridor has a handful of vertices, so numpy's per-call overhead would dominate: the
    arithmetic runs on Python floats (the same IEEE operations in the same order as the
    array form: ``sqrt(dx^2 + dy^2)``, the edge turned right, divided by its length), and
    only the orientation's sum is numpy's (its pairwise order).
    """
    pts = np.asarray(vertices, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError("corridor vertices must be finite (x, y) pairs")
    xs, ys = pts[:, 0].tolist(), pts[:, 1].tolist()
    if not (all(map(math.isfinite, xs)) and all(map(math.isfinite, ys))):
        raise ValueError("corridor vertices must be finite (x, y) pairs")
    ex, ey = _edges(xs, ys)
    keep = [math.sqrt(a * a + b * b) > MIN_EDGE_M for a, b in zip(ex, ey)]
    if not all(keep):
        xs = [v for v, k in zip(xs, keep) if k]
        ys = [v for v, k in zip(ys, keep) if k]
        ex, ey = _edges(xs, ys)
    m = len(xs)
    if m < 3:
        raise ValueError(f"corridor needs at least 3 distinct vertices, got {m}")
    cross = [ex[i] * ey[i + 1 - m] - ey[i] * ex[i + 1 - m] for i in range(m)]
    scale = max(max(map(abs, ex)), max(map(abs, ey))) ** 2
    total = float(np.array(cross).sum())
    if not (all(c >= -1e-9 * scale for c in cross) or all(c <= 1e-9 * scale for c in cross)) or abs(total) == 0.0:
        raise ValueError("corridor polygon is not convex")
    # counter-clockwise: the outward normal is the edge turned right
    nx, ny = (ey, [-v for v in ex]) if total > 0 else ([-v for v in ey], ex)
    normals, offsets = [], []
    for a, b, px, py in zip(nx, ny, xs, ys):
        length = math.sqrt(a * a + b * b)
        a, b = a / length, b / length
        normals.append((a, b))
        offsets.append(a * px + b * py)
    return np.array(normals), np.array(offsets)


def _edges(xs: list[float], ys: list[float]) -> tuple[list[float], list[float]]:
    """Edge vectors ``p[i+1] - p[i]`` (closing edge last) of a polygon's vertex lists."""
    return ([b - a for a, b in zip(xs, xs[1:] + xs[:1])], [b - a for a, b in zip(ys, ys[1:] + ys[:1])])


