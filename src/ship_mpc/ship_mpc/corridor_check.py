"""Is a corridor the ship's?  Guidance's corridor checked against the state it is used with.

A corridor is guidance's convex polygon of free water *around the ship* (contract 5).  One
that is well-formed but does not hold the ship's own hull at the state it is applied to (a
convex polygon 5 km away, issue 18) would put the MPC's obstacle rows somewhere else: every
row violated, the slack taking them all, the ship steered by a shape that is not its water.
Such a corridor is refused (``corridor_off_hull``): counted, and the step falls back.

The hull may lean out of its corridor a little while the rows are soft (a slack step, a
gust): up to ``constraints.corridor_hull_tolerance_m`` plus ``..._beams`` hull beams (ROS
parameters of the MPC, defaults in config/ship_gnc.yaml: 10 m + 1 beam).  That tolerance is
an **estimate**: guidance builds each corridor around the hull of the same step, so a real
corridor holds the hull (bench/corridor_tolerance.py measures the worst corner at <= 0 m
outside over calm, noisy and rough runs); the headroom is for a soft step: the obstacle rows'
deepest margin (``margin_max_m``, 8 m) plus 4 sigma of the 0.5 m position noise (2 m) = 10 m,
and one beam for the corner swing of a 5 degree heading error over half the hull (8 m on the
180 m ferry, less than its 28 m beam).  Plain arithmetic on a handful of floats; no rclpy.
"""

from __future__ import annotations

import math

import numpy as np

# the defaults of constraints.corridor_hull_tolerance_m / _beams (config/ship_gnc.yaml), see above
HULL_OUTSIDE_TOLERANCE_M = 10.0
BEAM_SHARE = 1.0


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
             beam_m: float, tolerance_m: float = HULL_OUTSIDE_TOLERANCE_M,
             tolerance_beams: float = BEAM_SHARE) -> float | None:
    """The distance outside (m) when the hull stands more than ``tolerance_m`` plus
    ``tolerance_beams`` beams outside the corridor (it is not the ship's), else None."""
    outside = hull_outside_m(normals, offsets, pose_b, corners_frd)
    limit = tolerance_m + tolerance_beams * beam_m
    return outside if not outside <= limit else None  # NaN is refused too
