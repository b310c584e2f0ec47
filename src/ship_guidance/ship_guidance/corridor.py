"""A convex polygon of free water around the ship and its path ahead (contract 5). No ROS.

Published as ``guidance/corridor``; the MPC keeps its predicted hull corners inside it.
Grown IRIS-like (Deits & Tedrake 2014, in 2-D and without the ellipsoid): the seed is the
convex hull of the ship's outline and the route over the next ``lookahead_m``, shortened
until it is itself free water; then, repeatedly, the obstacle edge nearest to the seed
inside the current region gives a half-plane through its nearest point, perpendicular to
the distance, which keeps the whole seed (it separates two convex sets) and drops the
edge beyond it.  It stops when no edge is left inside.  Edges, not sampled boundary
points: a point sampled beside the foot of the perpendicular tilts the cut with the
ship's heading and cuts free water off along a quay (a 180 m hull 6 m off a wall lost
4 m of it at 3 degrees of yaw).  The result is free water itself, not shrunk: obstacles
may touch its boundary, never enter it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from ship_guidance.corridor_cuts import CUTS_USED_UP, REACHES_INTO_SEED, cut_loop

INSIDE_TOLERANCE_M = 1e-3  # an obstacle closer than this to the inside of a cut counts as touching


@dataclass(frozen=True)
class CorridorSettings:
    """How far ahead and how wide the corridor may grow (m)."""

    lookahead_m: float = 800.0  # route length covered ahead of the ship, at most
    max_half_width_m: float = 600.0  # the region never reaches further than this from the seed
    sample_spacing_m: float = 20.0  # route samples for the seed
    max_cuts: int = 64  # half-planes at most (then the seed itself is the region)
    lookahead_s: float = 120.0  # the guidance step covers this long at the speed limit ...
    min_lookahead_m: float = 60.0  # ... but at least this far
    reuse_steps: int = 0  # SafetyMonitor: the last corridor may answer this many steps in a row (0: never) ...
    reuse_clearance_m: float = 15.0  # ... while ship and route ahead are at least this far inside it


def obstacles_of(land: shapely.Geometry, quays: list[LineString]) -> shapely.Geometry:
    """Land and quays as one geometry (built once per map)."""
    parts = [g for g in [land, *quays] if g is not None and not g.is_empty]
    return shapely.union_all(parts) if parts else shapely.GeometryCollection()


def route_ahead(position: np.ndarray, waypoints: np.ndarray, length_m: float, spacing_m: float) -> np.ndarray:
    """Points along ``position -> waypoints[0] -> ...`` up to ``length_m`` (K, 2), spaced ``spacing_m``."""
    pts = np.concatenate([np.asarray(position, dtype=float)[None, :2],
                          np.asarray(waypoints, dtype=float).reshape(-1, 2)])
    if len(pts) == 1 or length_m <= 0.0:
        return pts[:1]
    line = shapely.linestrings(pts)  # LineString(pts) without the Python constructor
    total = min(float(line.length), length_m)
    steps = max(1, math.ceil(total / spacing_m))
    # one vectorised interpolation (the same GEOS call per distance as one Point at a time)
    return shapely.get_coordinates(shapely.line_interpolate_point(line, [total * i / steps for i in range(steps + 1)]))


def route_polyline(x: float, y: float, waypoints: list[tuple[float, float]],
                   length_m: float) -> list[tuple[float, float]]:
    """The vertices of the route ``(x, y) -> waypoints[0] -> ...`` cut at ``length_m``: the polyline
    that :func:`route_ahead` samples (its points lie on it, up to rounding), in Python floats."""
    out = [(x, y)]
    left, px, py = length_m, x, y
    for wx, wy in waypoints:
        if left <= 0.0:
            break
        seg = math.hypot(wx - px, wy - py)
        if seg >= left:
            f = left / seg
            out.append((px + f * (wx - px), py + f * (wy - py)))
            break
        out.append((wx, wy))
        left, px, py = left - seg, wx, wy
    return out


def free_seed(hull: Polygon, path: np.ndarray, obstacles: shapely.Geometry) -> Polygon:
    """The convex hull of the ship outline and the longest free prefix of ``path``.

    The hull of a prefix grows with the prefix, so a binary search finds the longest
    prefix whose hull touches no obstacle's interior; without one, the ship outline alone
    (or, touching, its centre) seeds the region.  ``obstacles`` is best prepared
    (``shapely.prepare``): the search asks it one predicate per probe.
    """
    outline = shapely.get_coordinates(hull)
    seeds: dict[int, Polygon] = {}

    def seed(count: int) -> Polygon:
        if count not in seeds:
            seeds[count] = shapely.multipoints(np.vstack([outline, path[:count]])).convex_hull
        return seeds[count]

    def free(geom: shapely.Geometry) -> bool:
        if not geom.intersects(obstacles):  # nothing touches it, so nothing is inside its shrunk copy either
            return True
        return geom.area > 0 and not geom.buffer(-INSIDE_TOLERANCE_M).intersects(obstacles)

    lo, hi = 1, len(path)
    if hi > 1 and not seed(hi).intersects(obstacles):
        # the whole path's hull touches nothing (most steps): the prefix hulls inside it touch
        # nothing either (GEOS hulls keep input points, its predicates are exact), so the
        # checks below would end here too - with this very polygon
        return seeds[hi]
    if not free(seed(1)):
        return Point(path[0]).buffer(INSIDE_TOLERANCE_M)
    if hi > 1 and free(seed(hi)):  # the whole path free: where the search would end
        return seed(hi)
    while lo < hi:  # the same search as without the check above (its answer is cached for it)
        mid = (lo + hi + 1) // 2
        if free(seed(mid)):
            lo = mid
        else:
            hi = mid - 1
    return seed(lo)


# a vertex nearer than this to the chord of its neighbours adds nothing (m); dropping it only
# shrinks a convex polygon, so the corridor stays free water
COLLINEAR_M = 1e-9


def clip_convex(vertices: list[tuple[float, float]],
                cuts: list[tuple[tuple[float, float], tuple[float, float]]]) -> list[tuple[float, float]]:
    """A convex counter-clockwise polygon cut by the half-planes ``n' (p - q) <= 0`` of
    ``cuts`` ((q, n) pairs, ``n`` of unit length), counter-clockwise, without repeated or
    collinear vertices; empty (fewer than 3 vertices) when nothing is left.

    Sutherland-Hodgman in Python floats: a convex polygon of a few vertices and a few cuts
    takes microseconds this way against tens for one GEOS intersection each.  A vertex on a
    cut's line is kept and a side is split only where its ends lie strictly on both sides,
    so no vertex is produced twice."""
    poly = list(vertices)
    for (q0, q1), (n0, n1) in cuts:
        side = [n0 * (x - q0) + n1 * (y - q1) for x, y in poly]
        out = []
        for k, (a, fa) in enumerate(zip(poly, side)):
            b, fb = poly[k + 1 - len(poly)], side[k + 1 - len(side)]
            if fa <= 0.0:
                out.append(a)
            if (fa < 0.0 < fb) or (fb < 0.0 < fa):  # the side crosses the line: where it does
                t = fa / (fa - fb)
                out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
        poly = out
        if len(poly) < 3:
            return []
    return _tidy_convex(poly)


def _tidy_convex(poly: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """``poly`` without the vertices within :data:`COLLINEAR_M` of the chord of their
    neighbours (repeated points included); empty when fewer than 3 are left."""
    changed = True
    while changed and len(poly) >= 3:
        changed = False
        for k in range(len(poly)):
            (ax, ay), (bx, by), (cx, cy) = poly[k - 1], poly[k], poly[k + 1 - len(poly)]
            chord = math.hypot(cx - ax, cy - ay)
            twice_area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)  # > 0: a left (convex) turn
            if chord <= COLLINEAR_M or twice_area <= COLLINEAR_M * chord:
                del poly[k]
                changed = True
                break
    return poly if len(poly) >= 3 else []


def obstacle_edges(obstacles: shapely.Geometry) -> np.ndarray:
    """Every straight edge (S, 2, 2) of the obstacles' boundaries and of the quay lines (built
    once per map): polygon rings and line strings as segments, a point as a zero-length one."""
    out: list[np.ndarray] = []

    def add(coords: np.ndarray) -> None:
        if len(coords) == 1:
            out.append(np.stack([coords, coords], axis=1))
        elif len(coords) > 1:
            out.append(np.stack([coords[:-1], coords[1:]], axis=1))

    def visit(geom: shapely.Geometry) -> None:
        if geom is None or geom.is_empty:
            return
        kind = geom.geom_type
        if kind == "Polygon":
            for ring in (geom.exterior, *geom.interiors):
                add(np.asarray(ring.coords, dtype=float)[:, :2])
        elif kind in ("LineString", "LinearRing", "Point"):
            add(np.asarray(geom.coords, dtype=float)[:, :2])
        else:  # Multi* and collections
            for part in shapely.get_parts(geom):
                visit(part)

    visit(obstacles)
    return np.concatenate(out) if out else np.zeros((0, 2, 2))


def edge_boxes(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per edge the bounding box's low and high corner (S, 2) each (once per map)."""
    edges = np.asarray(edges, dtype=float).reshape(-1, 2, 2)
    return edges.min(axis=1), edges.max(axis=1)


def _edges_in(edges: np.ndarray, window: tuple[float, float, float, float],
              boxes: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The edges whose bounding box meets ``window`` (minx, miny, maxx, maxy)."""
    lo, hi = edge_boxes(edges) if boxes is None else boxes
    minx, miny, maxx, maxy = window
    keep = (hi[:, 0] >= minx) & (lo[:, 0] <= maxx) & (hi[:, 1] >= miny) & (lo[:, 1] <= maxy)
    return edges[keep]


def corridor(obstacles: shapely.Geometry, hull: Polygon, path: np.ndarray,
             settings: CorridorSettings = CorridorSettings(), edges: np.ndarray | None = None,
             edge_bounds: tuple[np.ndarray, np.ndarray] | None = None, compiled: bool = False) -> np.ndarray:
    """Vertices (M, 2), counter-clockwise, of a convex free-water polygon containing the ship
    outline ``hull`` and as much of ``path`` (ship position first) as a convex free region can.

    All in the ``map`` frame (ENU, m).  Obstacles are taken edge by edge (``edges``, from
    :func:`obstacle_edges` once per map; computed here when None): each cut is the separating
    line of the seed and the edge nearest to it, through the edge's nearest point and
    perpendicular to the distance, so a cut along a straight quay lies on the quay whatever
    the ship's heading; the edges beyond it are dropped, those crossing it clipped.  An edge is
    convex, so every cut keeps the whole seed and drops at least the edge it came from; when
    no edge is left the region holds no obstacle boundary and, containing the free seed, is
    free water.  ``edge_bounds``: :func:`edge_boxes` of ``edges`` (once per map; computed
    here when None).  ``compiled``: the cut loop (:mod:`corridor_cuts`) compiled by numba where
    it is installed (the same function, the same cuts to the bit).  Raises ValueError when the ship's centre
    is inside an obstacle.
    """
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if not np.isfinite(path).all() or not hull.is_valid:
        raise ValueError("corridor: non-finite path or invalid hull")
    if not shapely.is_prepared(obstacles):
        shapely.prepare(obstacles)  # in place, once per map: the seed search's predicates reuse its index
    if obstacles.contains(Point(path[0])):
        raise ValueError("corridor: the ship's position is inside an obstacle")
    if edges is None:
        edges = obstacle_edges(obstacles)
    seed = free_seed(hull, path, obstacles)
    minx, miny, maxx, maxy = seed.bounds
    w = settings.max_half_width_m
    bounds = (minx - w, miny - w, maxx + w, maxy + w)
    local = _edges_in(np.asarray(edges, dtype=float).reshape(-1, 2, 2), bounds, edge_bounds)
    seed_vertices = shapely.get_coordinates(seed)[:-1]
    cuts, ending = cut_loop(local, seed_vertices, settings.max_cuts, INSIDE_TOLERANCE_M, compiled)
    if ending == REACHES_INTO_SEED:
        raise ValueError("corridor: an obstacle reaches into the seed")
    if ending == CUTS_USED_UP:  # a ragged coast used up the cuts: take the seed itself, which is free water
        region = shapely.geometry.polygon.orient(seed.simplify(0.0), sign=1.0)
        return shapely.get_coordinates(region)[:-1]
    # the box cut by every half-plane at once: each cut keeps the seed, so their order is free
    minx, miny, maxx, maxy = bounds
    region = clip_convex([(minx, miny), (maxx, miny), (maxx, maxy), (minx, maxy)], cuts)
    if not region:
        raise ValueError("corridor: no free region around the seed")
    return np.array(region, dtype=float)

