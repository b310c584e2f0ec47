"""The area the hull sweeps along a route, and its clearance from land and quays. No ROS.

A route is legs sailed at a constant heading joined by turns at the waypoints.  The ship's
reference point (midship, the point the MPC steers) follows the legs; at a waypoint the hull
turns about that point (the pivot) from the heading of one leg to the heading of the next.
So the planner checks two kinds of area, each exact for the hull outline used here (a
pentagon: a rectangle aft tapering to the bow over one beam, as the run's collision test):

* **leg**: the hull moved along its own axis from one end of the leg to the other at the
  leg's heading, i.e. the hull stretched by the leg length (the convex hull of the two end
  poses).  A leg sailed stern first (``approach: astern``) is the same area.
* **turn**: the union of the hull rotated about the pivot through the turn, covered by
  convex parts between poses at most 2.5 deg apart (see :func:`turn_sweep_parts`;
  conservative: the parts also fill the notches between two poses' bows and sterns, at most
  ~2 m for a 180 m ship, measured in the tests).

Clearances are exact shapely distances to every obstacle part (land polygons and quay
lines) through an STRtree; an area that overlaps land has clearance 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.ops import nearest_points

from ship_guidance.harbour_map import HarbourMap, as_polygons

TURN_STEP_RAD = math.radians(2.5)  # largest rotation between two poses of a turn sweep
AMBIGUOUS_TURN_RAD = math.radians(175.0)  # turns this large are checked both ways round


@dataclass(frozen=True)
class HullShape:
    """The hull outline in body axes (x forward, y to port, m), origin at the pivot (midship)."""

    length_m: float
    beam_m: float

    @property
    def outline(self) -> np.ndarray:
        """Pentagon vertices (5 x 2), counter-clockwise."""
        half_l, half_b = 0.5 * self.length_m, 0.5 * self.beam_m
        shoulder = half_l - min(self.beam_m, self.length_m)
        return np.array([(-half_l, -half_b), (shoulder, -half_b), (half_l, 0.0), (shoulder, half_b),
                         (-half_l, half_b)])

    @property
    def turn_radius_m(self) -> float:
        """Largest distance of the outline from the pivot: room a full turn needs around it."""
        return float(np.max(np.hypot(*self.outline.T)))


def _rotate(points: np.ndarray, yaw: float | np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = points[..., 0], points[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def hull_at(hull: HullShape, x: float, y: float, yaw: float) -> Polygon:
    """The hull polygon at a pose (ENU map frame, ROS yaw)."""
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


@dataclass(frozen=True)
class Clearance:
    """Distance of an area from the nearest obstacle, and where that obstacle is."""

    distance_m: float
    obstacle_xy: tuple[float, float]


PIECE_VERTICES = 32  # boundary pieces of at most this many segments in the index


def _pieces(line: shapely.Geometry) -> list[shapely.Geometry]:
    """A ring or line cut into LineStrings of at most ``PIECE_VERTICES`` segments (sharing ends)."""
    coords = shapely.get_coordinates(line)
    if len(coords) < 2:
        return []
    step = PIECE_VERTICES
    return [shapely.linestrings(coords[i:i + step + 1]) for i in range(0, len(coords) - 1, step)]


class ObstacleIndex:
    """Land and quays of a map in an STRtree, for exact vectorised distances.

    The tree holds the land's boundary and the quays cut into short pieces
    (``PIECE_VERTICES``), not whole polygons: a fjord's shore is one polygon of thousands of
    vertices, and a distance to it costs all of them, where a piece's costs a few (a 30 km
    fjord planned 3x faster).  An area that does not touch any boundary lies wholly in water
    or wholly on land; one point of it tells which (the land is prepared for that test), and
    an area on land has distance 0, as the distance to the polygon itself gives."""

    def __init__(self, harbour: HarbourMap) -> None:
        polygons = as_polygons(harbour.land)
        parts: list[shapely.Geometry] = []
        for poly in polygons:
            for ring in (poly.exterior, *poly.interiors):
                parts.extend(_pieces(ring))
        for quay in harbour.quays:
            if not quay.is_empty:
                parts.extend(_pieces(quay))
        self.parts = np.array(parts, dtype=object)
        self.tree = shapely.STRtree(self.parts) if parts else None
        self.land = shapely.union_all(polygons) if polygons else None
        if self.land is not None:
            shapely.prepare(self.land)

    def distances(self, areas: np.ndarray) -> np.ndarray:
        """Distance (m) of each area from the nearest obstacle (0 when touching or on land)."""
        areas = np.atleast_1d(np.asarray(areas, dtype=object))
        if self.tree is None or not len(areas):
            return np.full(len(areas), math.inf)
        idx, dist = self.tree.query_nearest(areas, return_distance=True, all_matches=False)
        out = np.full(len(areas), math.inf)
        np.minimum.at(out, idx[0], dist)
        if self.land is not None:
            apart = np.nonzero(out > 0.0)[0]
            if len(apart):  # clear of every boundary: wholly in water or wholly on land
                owner, xy = _one_point(areas[apart])
                on_land = shapely.contains_xy(self.land, xy[:, 0], xy[:, 1])
                out[apart[owner[on_land]]] = 0.0
        return out

    def nearest(self, area: shapely.Geometry) -> Clearance:
        """Distance and the nearest obstacle point of one area (for messages)."""
        if self.tree is None:
            return Clearance(math.inf, (math.nan, math.nan))
        j = int(self.tree.query_nearest(area)[0])
        part = self.parts[j]
        p = nearest_points(area, part)[1]
        return Clearance(float(area.distance(part)), (float(p.x), float(p.y)))


def _one_point(areas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(which areas, one vertex of each): the first coordinate of every non-empty geometry."""
    coords, index = shapely.get_coordinates(areas, return_index=True)
    owner, first = np.unique(index, return_index=True)
    return owner, coords[first]


def describe(point_xy: tuple[float, float] | np.ndarray) -> str:
    """'(x, y)' rounded to metres, for messages."""
    p = Point(float(point_xy[0]), float(point_xy[1]))
    return f"({p.x:.0f}, {p.y:.0f})"
