"""Is a corridor the ship's?  Guidance's corridor checked against the state it is used with.

A corridor is guidance's convex polygon of free water *around the ship* (contract 5).  One
that is well-formed but does not hold the ship's own hull at the state it is applied to (a
convex polygon 5 km away, issue 18) would put the MPC's obstacle rows somewhere else: every
row violated, the slack taking them all, the ship steered by a shape that is not its water.
Such a corridor is refused (``corridor_off_hull``): counted, and the step falls back.

The hull may lean out of its corridor a little while the rows are soft (a slack step, a
gust): up to :data:`HULL_OUTSIDE_TOLERANCE_M` plus a share of the hull's beam.  Pure numpy-free
arithmetic on a handful of floats; no rclpy.
"""

from __future__ import annotations

import math

import numpy as np

# metres a hull corner may stand outside its corridor before the corridor is not the ship's:
# the obstacle rows keep corners 1-8 m inside (constraints.obstacle.margin_*), a soft step
# may put one a few metres out; a corridor about another place misses the hull by far more
HULL_OUTSIDE_TOLERANCE_M = 10.0
BEAM_SHARE = 1.0  # ... plus this many beams (a wide ship's corner swings further per degree)


def hull_outside_m(normals: np.ndarray, offsets: np.ndarray, pose_b: np.ndarray, corners_frd: np.ndarray) -> float:
    """How far (m) the hull's furthest corner stands outside the half-planes ``n' p <= d``
    (vessel-parallel frame), the hull at ``pose_b = [x, y, psi]``; <= 0 when it is inside."""
    x, y, psi = (float(v) for v in pose_b[:3])
    c, s = math.cos(psi), math.sin(psi)
    worst = -math.inf
    rows = list(zip(np.asarray(normals, dtype=float).tolist(), np.asarray(offsets, dtype=float).tolist()))
    for fx, fy in np.asarray(corners_frd, dtype=float).tolist():
        px, py = x + c * fx - s * fy, y + s * fx + c * fy
        inside_by = min(d - (a * px + b * py) for (a, b), d in rows)
        worst = max(worst, -inside_by)
    return worst


def off_hull(normals: np.ndarray, offsets: np.ndarray, pose_b: np.ndarray, corners_frd: np.ndarray,
             beam_m: float) -> float | None:
    """The distance outside (m) when the corridor does not hold the hull, else None."""
    outside = hull_outside_m(normals, offsets, pose_b, corners_frd)
    limit = HULL_OUTSIDE_TOLERANCE_M + BEAM_SHARE * beam_m
    return outside if not outside <= limit else None  # NaN is refused too
