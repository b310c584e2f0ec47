"""A convex polygon of free water around the ship and its path ahead (contract 5). No ROS.

Published as ``guidance/corridor``; the MPC keeps its predicted hull corners inside it.
Grown IRIS-like (Deits & Tedrake 2014, in 2-D and without the ellipsoid): the seed is the
convex hull of the ship's outline and the route over the next ``lookahead_m``, shortened
until it is itself free water; then, repeatedly, the obstacle point nearest to the seed
inside the current region gives a half-plane through that point, perpendicular to the
distance, which keeps the whole seed (it separates the point from a convex set) and
drops the obstacle beyond it.  It stops when no obstacle is left inside.  The result is
free water itself, not shrunk: obstacles may touch its boundary, never enter it.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import nearest_points

INSIDE_TOLERANCE_M = 1e-3  # an obstacle closer than this to the inside of a cut counts as touching
SLIVER_AREA_M2 = 1e-4  # an obstacle piece left inside this small (area and perimeter) ...
SLIVER_LENGTH_M = 0.05  # ... counts as touching too


@dataclass(frozen=True)
class CorridorSettings:
    """How far ahead and how wide the corridor may grow (m)."""

    lookahead_m: float = 800.0  # route length covered ahead of the ship, at most
    max_half_width_m: float = 600.0  # the region never reaches further than this from the seed
    sample_spacing_m: float = 20.0  # route samples for the seed
    max_cuts: int = 64  # half-planes at most (then the seed itself is the region)
    lookahead_s: float = 120.0  # the guidance step covers this long at the speed limit ...
    min_lookahead_m: float = 60.0  # ... but at least this far


def obstacles_of(land: shapely.Geometry, quays: list[LineString]) -> shapely.Geometry:
    """Land and quays as one geometry (built once per map)."""
    parts = [g for g in [land, *quays] if g is not None and not g.is_empty]
    return shapely.union_all(parts) if parts else shapely.GeometryCollection()


def route_ahead(position: np.ndarray, waypoints: np.ndarray, length_m: float, spacing_m: float) -> np.ndarray:
    """Points along ``position -> waypoints[0] -> ...`` up to ``length_m`` (K, 2), spaced ``spacing_m``."""
    pts = np.vstack([np.asarray(position, dtype=float)[None, :2], np.asarray(waypoints, dtype=float).reshape(-1, 2)])
    if len(pts) == 1 or length_m <= 0.0:
        return pts[:1]
    line = LineString(pts)
    total = min(float(line.length), length_m)
    steps = max(1, math.ceil(total / spacing_m))
    # one vectorised interpolation (the same GEOS call per distance as one Point at a time)
    return shapely.get_coordinates(shapely.line_interpolate_point(line, [total * i / steps for i in range(steps + 1)]))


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
    if not free(seed(1)):
        return Point(path[0]).buffer(INSIDE_TOLERANCE_M)
    if hi > 1 and free(seed(hi)):  # the whole path free (most steps): where the search would end
        return seed(hi)
    while lo < hi:  # the same search as without the check above (its answer is cached for it)
        mid = (lo + hi + 1) // 2
        if free(seed(mid)):
            lo = mid
        else:
            hi = mid - 1
    return seed(lo)


def cut(region: Polygon, point: np.ndarray, normal: np.ndarray, extent: float) -> Polygon:
    """``region`` intersected with the half-plane ``normal' (p - point) <= 0``."""
    n = normal / np.linalg.norm(normal)
    t = np.array([-n[1], n[0]])
    big = 4.0 * extent
    p = np.asarray(point, dtype=float)
    half = shapely.polygons(np.array([p + t * big, p + t * big - n * big, p - t * big - n * big, p - t * big]))
    out = region.intersection(half)
    return out if isinstance(out, Polygon) else Polygon()


SAMPLE_CACHE_LIMIT = 8  # maps whose boundary samples are kept (a sweep runs one or a few)
_SAMPLES_BY_MAP: dict[tuple[bytes, float], tuple[np.ndarray, np.ndarray]] = {}
_SAMPLES_BY_OBJECT: dict[int, tuple[weakref.ref, float, tuple[np.ndarray, np.ndarray]]] = {}


def boundary_samples(obstacles: shapely.Geometry, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (K, 2) on every obstacle boundary and quay line, at most ``spacing_m`` apart
    along every edge, every vertex included (rounded to 1e-6 m, sorted, unique), and the
    same points as shapely geometries (K,).

    Sampled once per map and spacing, not per step: the obstacles do not move.  Kept by the
    geometry object (what a mission's steps pass) and by its content (what a sweep's cases
    with the same map share).
    """
    spacing_m = float(spacing_m)
    hit = _SAMPLES_BY_OBJECT.get(id(obstacles))
    if hit is not None and hit[0]() is obstacles and hit[1] == spacing_m:
        return hit[2]
    key = (shapely.to_wkb(obstacles), spacing_m)
    samples = _SAMPLES_BY_MAP.get(key)
    if samples is None:
        lines = [shapely.boundary(g) if g.geom_type in ("Polygon", "MultiPolygon") else g
                 for g in shapely.get_parts(obstacles) if not g.is_empty]
        pts = shapely.get_coordinates(shapely.segmentize(np.array(lines, dtype=object), spacing_m)) if lines else \
            np.zeros((0, 2))
        pts = np.unique(np.round(pts, 6), axis=0)
        samples = (pts, shapely.points(pts))
        if len(_SAMPLES_BY_MAP) >= SAMPLE_CACHE_LIMIT:
            _SAMPLES_BY_MAP.pop(next(iter(_SAMPLES_BY_MAP)))
        _SAMPLES_BY_MAP[key] = samples
    ident = id(obstacles)
    _SAMPLES_BY_OBJECT[ident] = (weakref.ref(obstacles, lambda _, k=ident: _SAMPLES_BY_OBJECT.pop(k, None)),
                                 spacing_m, samples)
    return samples


def boundary_points(obstacles: shapely.Geometry, window: Polygon, spacing_m: float) -> np.ndarray:
    """Points (K, 2) on the obstacles' boundaries (and quay lines) inside the axis-aligned box
    ``window`` (its edges included), at most ``spacing_m`` apart along every edge, every
    vertex included: :func:`boundary_samples` selected by the box."""
    return boundary_points_and_geometries(obstacles, window, spacing_m)[0]


def boundary_points_and_geometries(obstacles: shapely.Geometry, window: Polygon,
                                   spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`boundary_points` and the same points as shapely geometries."""
    pts, geoms = boundary_samples(obstacles, spacing_m)
    minx, miny, maxx, maxy = window.bounds
    inside = (pts[:, 0] >= minx) & (pts[:, 0] <= maxx) & (pts[:, 1] >= miny) & (pts[:, 1] <= maxy)
    return pts[inside], geoms[inside]


def significant(geom: shapely.Geometry) -> shapely.Geometry | None:
    """The parts of an intersection that are more than round-off: points (a corner of the
    region on an obstacle's vertex) and slivers (area and perimeter below the tolerances)
    are touching, not entering; None when nothing else is left."""
    parts = [g for g in shapely.get_parts(geom) if not g.is_empty and g.geom_type not in ("Point", "MultiPoint")
             and (g.area > SLIVER_AREA_M2 or g.length > SLIVER_LENGTH_M)]
    return shapely.union_all(parts) if parts else None


def corridor(obstacles: shapely.Geometry, hull: Polygon, path: np.ndarray,
             settings: CorridorSettings = CorridorSettings()) -> np.ndarray:
    """Vertices (M, 2), counter-clockwise, of a convex free-water polygon containing the ship
    outline ``hull`` and as much of ``path`` (ship position first) as a convex free region can.

    All in the ``map`` frame (ENU, m).  Obstacles are taken as points on their boundaries
    (``sample_spacing_m`` apart): each cut goes through the point nearest to the seed and
    drops every point on or beyond it; a final check against the obstacles themselves adds
    the nearest offending point until nothing but touching is left.  Raises ValueError when
    the ship's centre is inside an obstacle (no free water to grow from).
    """
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(path)) or not hull.is_valid:
        raise ValueError("corridor: non-finite path or invalid hull")
    if not shapely.is_prepared(obstacles):
        shapely.prepare(obstacles)  # in place, once per map: the predicates below reuse its index
    if obstacles.contains(Point(path[0])):
        raise ValueError("corridor: the ship's position is inside an obstacle")
    seed = free_seed(hull, path, obstacles)
    minx, miny, maxx, maxy = seed.bounds
    w = settings.max_half_width_m
    window = box(minx - w, miny - w, maxx + w, maxy + w)
    extent = max(maxx - minx, maxy - miny) + 2.0 * w
    points, candidates = boundary_points_and_geometries(obstacles, window, settings.sample_spacing_m)
    region = window
    for _ in range(settings.max_cuts):
        if len(points):
            nearest = int(np.argmin(shapely.distance(seed, candidates)))
            q = points[nearest]
            # the seed's point nearest to q (shapely's nearest_points, without a new Point for q)
            on_seed = shapely.get_coordinates(shapely.shortest_line(seed, candidates[nearest]))[0]
        else:
            # an edge between samples beyond two different cuts can still cross the region
            if not obstacles.intersects(region):  # the prepared predicate first: nothing there, nothing to cut
                break
            inner = region.buffer(-INSIDE_TOLERANCE_M)
            if not obstacles.intersects(inner):
                break
            offending = significant(obstacles.intersection(inner))
            if offending is None:
                break
            a, b = nearest_points(seed, offending)
            on_seed, q = np.array(a.coords[0]), np.array(b.coords[0])
        normal = q - on_seed
        if not np.linalg.norm(normal) > 0.0:
            raise ValueError("corridor: an obstacle reaches into the seed")
        normal = normal / np.linalg.norm(normal)
        region = cut(region, q, normal, extent)
        if region.is_empty:
            raise ValueError("corridor: no free region around the seed")
        keep = (points - q) @ normal < -INSIDE_TOLERANCE_M
        points, candidates = points[keep], candidates[keep]
    else:
        # a ragged coast used up the cuts: take the seed itself, which is free water
        region = seed
    region = shapely.geometry.polygon.orient(region.simplify(0.0), sign=1.0)
    return np.array(region.exterior.coords[:-1])
