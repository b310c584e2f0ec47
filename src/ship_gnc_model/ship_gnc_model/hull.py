"""The hull outline, once, and the area it sweeps along a route. No ROS.

**The outline** (:class:`HullShape`): a pentagon, a rectangle aft tapering to a point at the
bow over one beam, in body axes with the origin at the pivot (midship, the point the MPC
steers).  Everything that needs the ship's shape takes it from here: the outcome judge's
collision test and the corridor's seed (:func:`hull_points` / :func:`hull_polygon`, ENU), the
MPC's obstacle rows (:meth:`HullShape.outline_frd`, FRD), the planner's sweeps (below).

**Sweeps.** A route is legs sailed at a constant heading joined by turns at the waypoints.
The reference point follows the legs; at a waypoint the hull turns about it from the heading
of one leg to the heading of the next.  Two kinds of area, each exact for this outline:

* **leg**: the hull moved along its own axis from one end of the leg to the other at the
  leg's heading, i.e. the hull stretched by the leg length (the convex hull of the two end
  poses).  A leg sailed stern first (``approach: astern``) is the same area.
* **turn**: the union of the hull rotated about the pivot through the turn, covered by
  convex parts between poses at most 2.5 deg apart (see :func:`turn_sweep_parts`;
  conservative: the parts also fill the notches between two poses' bows and sterns, at most
  ~2 m for a 180 m ship, measured in the tests).

Posing the outline at one pose (:func:`hull_points`) runs on Python floats (one pose a call:
numpy's per-call cost would dominate) and the sweeps on arrays (thousands of poses); both
rotate the same vertices by the ROS yaw (``base_link`` FLU to ``map`` ENU).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import shapely
from shapely.geometry import Polygon

TURN_STEP_RAD = math.radians(2.5)  # largest rotation between two poses of a turn sweep
AMBIGUOUS_TURN_RAD = math.radians(175.0)  # turns this large are checked both ways round


@dataclass(frozen=True)
class HullShape:
    """The hull outline in body axes, origin at the pivot (midship), metres."""

    length_m: float
    beam_m: float

    @property
    def outline(self) -> np.ndarray:
        """Pentagon vertices (5 x 2), FLU (x forward, y to port), counter-clockwise from the
        starboard quarter: stern starboard, starboard shoulder, bow, port shoulder, stern port."""
        return np.array(_outline_flu(float(self.length_m), float(self.beam_m)))

    @property
    def outline_frd(self) -> np.ndarray:
        """The same vertices in FRD (x forward, y to starboard), from the bow: bow, starboard
        shoulder, stern starboard, stern port, port shoulder (the MPC's hull points)."""
        flu = self.outline
        frd = np.column_stack([flu[:, 0], 0.0 - flu[:, 1]])  # a reflection (exact; 0.0 - : no -0.0)
        return np.roll(frd[::-1], 3, axis=0)  # reversed: counter-clockwise in FRD coordinates, bow first

    @property
    def turn_radius_m(self) -> float:
        """Largest distance of the outline from the pivot: room a full turn needs around it."""
        return float(np.max(np.hypot(*self.outline.T)))


@lru_cache(maxsize=64)
def _outline_flu(length_m: float, beam_m: float) -> tuple[tuple[float, float], ...]:
    """:attr:`HullShape.outline` as float pairs (the shoulder one beam, at most the length, aft of the bow)."""
    half_l, half_b = 0.5 * length_m, 0.5 * beam_m
    shoulder = half_l - min(beam_m, length_m)
    return ((-half_l, -half_b), (shoulder, -half_b), (half_l, 0.0), (shoulder, half_b), (-half_l, half_b))


def hull_points(x: float, y: float, yaw: float, length_m: float, beam_m: float) -> list[tuple[float, float]]:
    """The outline's vertices at a pose (ENU map frame, ROS yaw), counter-clockwise."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * px - s * py, y + s * px + c * py) for px, py in _outline_flu(float(length_m), float(beam_m))]


def hull_polygon(x: float, y: float, yaw: float, length_m: float, beam_m: float) -> Polygon:
    """The hull polygon at a pose (ENU, ROS yaw): what the outcome judge tests for contact."""
    return shapely.polygons(hull_points(x, y, yaw, length_m, beam_m))


def _rotate(points: np.ndarray, yaw: float | np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = points[..., 0], points[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def hull_at(hull: HullShape, x: float, y: float, yaw: float) -> Polygon:
    """The hull polygon at a pose (ENU map frame, ROS yaw), as the sweeps pose it (arrays)."""
    return Polygon(_rotate(hull.outline, yaw) + np.array([x, y]))


def leg_sweeps(hull: HullShape, starts: np.ndarray, ends: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """Areas swept by the hull moving from ``starts`` to ``ends`` (k x 2) at headings ``yaws`` (k).

    The hull is convex and keeps its heading, so the area is the convex hull of the two end
    poses (for motion along the hull's axis, ahead or astern: the hull stretched by the leg
    length); one polygon per leg (vectorised)."""
    starts, ends = np.atleast_2d(starts), np.atleast_2d(ends)
    yaws = np.broadcast_to(np.asarray(yaws, dtype=float), (len(starts),))
    body = _rotate(np.broadcast_to(hull.outline, (len(starts), 5, 2)), yaws[:, None])
    pts = np.concatenate([body + starts[:, None, :], body + ends[:, None, :]], axis=1)
    return shapely.convex_hull(shapely.multipoints(pts))


def turn_sweep_parts(hull: HullShape, pivots: np.ndarray, yaw_from: np.ndarray, yaw_to: np.ndarray,
                     max_step_rad: float = TURN_STEP_RAD) -> tuple[np.ndarray, np.ndarray]:
    """The areas swept by the hull turning about ``pivots`` (k x 2) from ``yaw_from`` to
    ``yaw_to`` (k), the shorter way round (both ways from 175 deg on), as convex parts:
    returns (parts, owner index).

    Each part is the convex hull of two poses ``step <= max_step_rad`` apart, with the
    outline scaled by ``1 / cos(step / 2)`` about the pivot: the chord between the scaled
    positions of a point is tangent to the arc that point traces, so the parts together
    cover the swept area (the scaling adds ``r (1 / cos(step / 2) - 1)``, 2 cm for r = 91 m at
    2.5 deg; the convex hulls fill the notch between two poses' bows, under 2 m for the
    ferry).  Their union is the turn's area; its distance is their least one."""
    pivots = np.atleast_2d(np.asarray(pivots, dtype=float))
    k = len(pivots)
    yaw_from = np.broadcast_to(np.asarray(yaw_from, dtype=float), (k,))
    yaw_to = np.broadcast_to(np.asarray(yaw_to, dtype=float), (k,))
    turn = np.remainder(yaw_to - yaw_from + math.pi, 2.0 * math.pi) - math.pi
    # near 180 deg either way round is as short (the controller may take either): a full turn
    turn = np.where(np.abs(turn) >= AMBIGUOUS_TURN_RAD, 2.0 * math.pi, turn)
    n_steps = np.maximum(np.ceil(np.abs(turn) / max_step_rad).astype(int), 1)
    owner = np.repeat(np.arange(k), n_steps)
    first = np.cumsum(n_steps) - n_steps
    j = np.arange(len(owner)) - first[owner]  # step number within its turn
    step = turn[owner] / n_steps[owner]
    scale = 1.0 / np.cos(0.5 * step)
    body = hull.outline[None, :, :] * scale[:, None, None]
    a = _rotate(body, (yaw_from[owner] + j * step)[:, None])
    b = _rotate(body, (yaw_from[owner] + (j + 1) * step)[:, None])
    pts = np.concatenate([a, b], axis=1) + pivots[owner][:, None, :]
    parts = shapely.convex_hull(shapely.multipoints(pts))
    return parts, owner


def turn_sweeps(hull: HullShape, pivots: np.ndarray, yaw_from: np.ndarray, yaw_to: np.ndarray) -> list:
    """The turn areas as one (multi)polygon each, for figures and messages."""
    parts, owner = turn_sweep_parts(hull, pivots, yaw_from, yaw_to)
    return [shapely.union_all(parts[owner == i]) for i in range(int(owner.max()) + 1)]
