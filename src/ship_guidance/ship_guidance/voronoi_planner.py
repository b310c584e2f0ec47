"""Waypoints from a Voronoi diagram of the obstacle boundaries (thesis 3.2). No ROS.

1. Sample every land and quay boundary every ``sample_spacing_m`` (plus a frame around the
   scene, only to bound the diagram) and build ``scipy.spatial.Voronoi`` of the samples:
   its edges run at maximum clearance between obstacles.
2. Keep the finite edges that lie in free water with clearance >= ``required`` =
   half beam + safety margin, the clearance measured exactly against the polygons.
3. Connect the start and the berth approach point (``approach_distance_m`` astern of the
   berth pose along the berth heading) to nearby kept vertices by free segments, and run
   Dijkstra with cost ``length * (1 + clearance_penalty * required / clearance)``.
4. Waypoints are the midpoints of consecutive Voronoi vertices of the path (3.1),
   optionally thinned while the clearance holds; an alignment waypoint is added before the
   narrowest passage (thesis: "two extra bounds before the narrow path") and the approach
   point and the berth close the list (thesis: "we append the designed point").
5. Yaw per waypoint: the path tangent, or the slope of the nearest bound (thesis).

All in the ENU ``map`` frame; yaw is ROS yaw (counter-clockwise from east), radians.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import Voronoi, cKDTree
from shapely.geometry import LineString, Point

from ship_gnc_common.frames import wrap_angle
from ship_guidance.harbour_map import HarbourMap, as_polygons


class PlanningError(ValueError):
    """No route: names why (start or berth not in free water, berth unreachable)."""


@dataclass(frozen=True)
class PlannerSettings:
    """Geometry of the ship and the planner's tunables (m)."""

    beam_m: float
    length_m: float
    safety_margin_m: float
    berth_margin_m: float
    sample_spacing_m: float
    frame_padding_m: float
    clearance_penalty: float
    connect_neighbours: int
    approach_distance_m: float
    narrow_passage_clearance_m: float
    alignment_distance_m: float
    thin_waypoints: bool
    yaw_mode: str  # tangent | bound

    @property
    def required_clearance_m(self) -> float:
        """Half beam plus the safety margin: the least distance of the route to any obstacle."""
        return 0.5 * self.beam_m + self.safety_margin_m

    @property
    def berth_clearance_m(self) -> float:
        """Half beam plus the berth margin: the least clearance at start, berth and approach leg."""
        return 0.5 * self.beam_m + self.berth_margin_m


@dataclass(frozen=True)
class Waypoint:
    """One reference pose (ENU map frame)."""

    x_m: float
    y_m: float
    yaw_rad: float
    kind: str  # voronoi | alignment | approach | berth


@dataclass(frozen=True)
class Route:
    """The plan and what was measured of it."""

    waypoints: list[Waypoint]
    min_clearance_m: float  # along start -> ... -> approach (measured)
    approach_clearance_m: float  # along approach -> berth (measured)
    narrowest_xy: tuple[float, float]
    voronoi_vertices: int
    kept_edges: int

    @property
    def length_m(self) -> float:
        """Length of the polyline through the waypoints (from the first waypoint)."""
        pts = np.array([(w.x_m, w.y_m) for w in self.waypoints])
        return float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0


def sample_boundaries(harbour: HarbourMap, spacing_m: float) -> np.ndarray:
    """Points every ``spacing_m`` along every land ring and quay."""
    lines = []
    for poly in as_polygons(harbour.land):
        lines.append(poly.exterior)
        lines.extend(poly.interiors)
    lines.extend(harbour.quays)
    points = []
    for line in lines:
        n = max(int(math.ceil(line.length / spacing_m)), 1)
        distances = np.linspace(0.0, line.length, n, endpoint=False)
        points.extend((p.x, p.y) for p in shapely.line_interpolate_point(line, distances))
    return np.array(points)


def plan_route(harbour: HarbourMap, start: tuple[float, float, float], berth: tuple[float, float, float],
               settings: PlannerSettings) -> Route:
    """Plan from ``start`` to ``berth`` (x, y, yaw in the ENU map frame); see the module doc."""
    s = settings
    required = s.required_clearance_m
    start_pt, berth_pt = Point(start[0], start[1]), Point(berth[0], berth[1])
    heading = np.array([math.cos(berth[2]), math.sin(berth[2])])
    approach_xy = np.array(berth[:2]) - s.approach_distance_m * heading
    approach_pt = Point(*approach_xy)
    for name, point, need in (("start", start_pt, s.berth_clearance_m), ("berth", berth_pt, s.berth_clearance_m),
                              ("berth approach point", approach_pt, s.berth_clearance_m)):
        if harbour.is_on_land(point.x, point.y):
            raise PlanningError(f"the {name} ({point.x:.0f}, {point.y:.0f}) is on land")
        clearance = harbour.clearance(point)
        if clearance < need:
            raise PlanningError(f"the {name} ({point.x:.0f}, {point.y:.0f}) is {clearance:.1f} m from an obstacle, "
                                f"less than the {need:.1f} m the hull needs")
    approach_leg = LineString([approach_xy, berth[:2]])
    approach_clearance = harbour.clearance(approach_leg)
    if approach_clearance < s.berth_clearance_m:
        raise PlanningError(f"the berth approach leg comes {approach_clearance:.1f} m from an obstacle "
                            f"(needs {s.berth_clearance_m:.1f} m): change approach_distance_m or the berth")

    samples = sample_boundaries(harbour, s.sample_spacing_m)
    min_x, min_y, max_x, max_y = harbour.bounds
    pad = s.frame_padding_m
    min_x, max_x = min(min_x, start[0], berth[0]) - pad, max(max_x, start[0], berth[0]) + pad
    min_y, max_y = min(min_y, start[1], berth[1]) - pad, max(max_y, start[1], berth[1]) + pad
    frame = LineString([(min_x, min_y), (max_x, min_y), (max_x, max_y), (min_x, max_y), (min_x, min_y)])
    n_frame = max(int(frame.length / (4.0 * s.sample_spacing_m)), 8)
    frame_pts = [(p.x, p.y) for p in shapely.line_interpolate_point(frame, np.linspace(0, frame.length, n_frame,
                                                                                         endpoint=False))]
    points = np.vstack([samples, np.array(frame_pts)]) if len(samples) else np.array(frame_pts)
    vor = Voronoi(points)
    vertices = vor.vertices
    inside = (vertices[:, 0] > min_x) & (vertices[:, 0] < max_x) & (vertices[:, 1] > min_y) & (vertices[:, 1] < max_y)
    ridges = np.array([r for r in vor.ridge_vertices if r[0] >= 0 and r[1] >= 0 and inside[r[0]] and inside[r[1]]
                       and not np.array_equal(vertices[r[0]], vertices[r[1]])])  # no zero-length edges
    if not len(ridges):
        raise PlanningError("the Voronoi diagram has no usable edges")
    segments = shapely.linestrings(np.stack([vertices[ridges[:, 0]], vertices[ridges[:, 1]]], axis=1))
    clearance = _clearances(harbour, segments)
    keep = clearance >= required
    kept, kept_clear = ridges[keep], clearance[keep]

    graph: dict[int, list[tuple[int, float]]] = {}
    for (a, b), c in zip(kept, kept_clear):
        length = float(np.hypot(*(vertices[a] - vertices[b])))
        cost = length * (1.0 + s.clearance_penalty * required / max(c, 1e-9))
        graph.setdefault(int(a), []).append((int(b), cost))
        graph.setdefault(int(b), []).append((int(a), cost))
    nodes = np.array(sorted(graph))
    if not len(nodes):
        raise PlanningError(f"berth unreachable: no free-water passage is {required:.1f} m clear "
                            f"(half beam {0.5 * s.beam_m:.1f} m + margin {s.safety_margin_m:.1f} m)")
    start_id, goal_id = -1, -2
    tree = cKDTree(vertices[nodes])
    coords = {start_id: np.array(start[:2]), goal_id: approach_xy}
    for special in (start_id, goal_id):
        k = min(s.connect_neighbours, len(nodes))
        _, idx = tree.query(coords[special], k=k)
        for j in np.atleast_1d(idx):
            v = int(nodes[j])
            link = LineString([coords[special], vertices[v]])
            c = harbour.clearance(link)
            if c >= required:
                cost = link.length * (1.0 + s.clearance_penalty * required / c)
                graph.setdefault(special, []).append((v, cost))
                graph.setdefault(v, []).append((special, cost))
    path = _dijkstra(graph, start_id, goal_id)
    if path is None:
        raise PlanningError(f"berth unreachable: no route with clearance >= {required:.1f} m "
                            f"(half beam {0.5 * s.beam_m:.1f} m + margin {s.safety_margin_m:.1f} m) "
                            "connects the start to the berth approach")
    vertex_path = [vertices[v] for v in path[1:-1]]
    midpoints = [0.5 * (a + b) for a, b in zip(vertex_path, vertex_path[1:])]  # thesis (3.1)
    pts = [np.array(start[:2]), *midpoints, approach_xy]
    if s.thin_waypoints:
        pts = _thin(harbour, pts, required)
    pts, narrowest, alignment_index = _add_alignment(harbour, pts, required, s)
    _check_turn_room(harbour, pts, berth, s)
    clearances = [harbour.clearance(LineString([a, b])) for a, b in zip(pts, pts[1:])]
    waypoints = _with_yaw(harbour, pts, berth, s, alignment_index)
    return Route(waypoints=waypoints, min_clearance_m=float(min(clearances)),
                 approach_clearance_m=float(approach_clearance), narrowest_xy=narrowest,
                 voronoi_vertices=len(vertices), kept_edges=int(keep.sum()))


def _check_turn_room(harbour: HarbourMap, pts: list[np.ndarray], berth: tuple[float, float, float],
                     s: PlannerSettings) -> None:
    """At the approach point the ship turns from the last leg onto the berth heading; the
    bow and stern sweep up to ``0.5 L |sin(turn)|`` sideways (the whole half length for
    more than 90 degrees), so that much room beyond the berth clearance must be free."""
    if s.approach_distance_m <= 0.0 or len(pts) < 2:
        return
    leg = pts[-1] - pts[-2]
    turn = abs(wrap_angle(berth[2] - math.atan2(leg[1], leg[0])))
    sweep = 0.5 * s.length_m * (1.0 if turn > math.pi / 2 else math.sin(turn))
    need = s.berth_clearance_m + sweep
    room = harbour.clearance(Point(*pts[-1]))
    if room < need:
        raise PlanningError(f"the berth approach point ({pts[-1][0]:.0f}, {pts[-1][1]:.0f}) has {room:.1f} m of room "
                            f"but turning {math.degrees(turn):.0f} deg onto the berth heading needs {need:.1f} m: "
                            "move it into open water (approach_distance_m or the berth)")


def _clearances(harbour: HarbourMap, segments: np.ndarray) -> np.ndarray:
    obstacles = [g for g in (harbour.land, *harbour.quays) if not g.is_empty]
    return np.min(np.vstack([shapely.distance(segments, o) for o in obstacles]), axis=0)


def _dijkstra(graph: dict[int, list[tuple[int, float]]], source: int, target: int) -> list[int] | None:
    best = {source: 0.0}
    previous: dict[int, int] = {}
    queue = [(0.0, source)]
    while queue:
        cost, node = heapq.heappop(queue)
        if node == target:
            path = [node]
            while node in previous:
                node = previous[node]
                path.append(node)
            return path[::-1]
        if cost > best.get(node, math.inf):
            continue
        for nxt, weight in graph.get(node, []):
            new = cost + weight
            if new < best.get(nxt, math.inf):
                best[nxt], previous[nxt] = new, node
                heapq.heappush(queue, (new, nxt))
    return None


def _thin(harbour: HarbourMap, pts: list[np.ndarray], required: float) -> list[np.ndarray]:
    """Greedy string pulling: skip waypoints while the straight segment stays clear."""
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and harbour.clearance(LineString([pts[i], pts[j]])) < required:
            j -= 1
        out.append(pts[j])
        i = j
    return out


def _add_alignment(harbour: HarbourMap, pts: list[np.ndarray], required: float,
                   s: PlannerSettings) -> tuple[list[np.ndarray], tuple[float, float], int | None]:
    """Insert an alignment waypoint before the narrowest passage when it is narrow.

    Returns the points, the narrowest waypoint and the index of the inserted one (or None).
    """
    inner = list(range(1, len(pts) - 1))
    if not inner:
        return pts, (float(pts[0][0]), float(pts[0][1])), None
    clear = [harbour.clearance(Point(*pts[i])) for i in inner]
    k = inner[int(np.argmin(clear))]
    narrowest = (float(pts[k][0]), float(pts[k][1]))
    if min(clear) >= s.narrow_passage_clearance_m:
        return pts, narrowest, None
    direction = pts[k + 1] - pts[k - 1]
    direction = direction / max(np.linalg.norm(direction), 1e-9)
    candidate = pts[k] - s.alignment_distance_m * direction
    ok = (harbour.clearance(LineString([pts[k - 1], candidate])) >= required
          and harbour.clearance(LineString([candidate, pts[k]])) >= required)
    if ok and np.linalg.norm(candidate - pts[k - 1]) > 0.1 * s.alignment_distance_m:
        return [*pts[:k], candidate, *pts[k:]], narrowest, k
    return pts, narrowest, None


def _with_yaw(harbour: HarbourMap, pts: list[np.ndarray], berth: tuple[float, float, float],
              s: PlannerSettings, alignment_index: int | None) -> list[Waypoint]:
    """Waypoints after the start, each with its yaw; the approach and berth take the berth's."""
    waypoints = []
    inner = pts[1:-1]
    for i, p in enumerate(inner, start=1):
        into = pts[i] - pts[i - 1]
        out = pts[i + 1] - pts[i]
        tangent = math.atan2(into[1] + out[1], into[0] + out[0]) if np.any(into + out) else math.atan2(out[1], out[0])
        yaw = tangent if s.yaw_mode == "tangent" else _bound_slope(harbour, p, tangent)
        kind = "alignment" if i == alignment_index else "voronoi"
        waypoints.append(Waypoint(float(p[0]), float(p[1]), wrap_angle(yaw), kind))
    if s.approach_distance_m > 0.0:
        waypoints.append(Waypoint(float(pts[-1][0]), float(pts[-1][1]), wrap_angle(berth[2]), "approach"))
    waypoints.append(Waypoint(float(berth[0]), float(berth[1]), wrap_angle(berth[2]), "berth"))
    return waypoints


def _bound_slope(harbour: HarbourMap, p: np.ndarray, tangent: float) -> float:
    """Direction of the nearest obstacle edge, turned to within 90 deg of ``tangent``."""
    point = Point(*p)
    best, best_d = None, math.inf
    for geom in (harbour.land, *harbour.quays):
        if geom.is_empty:
            continue
        boundary = geom.boundary if geom.geom_type in ("Polygon", "MultiPolygon") else geom
        d = boundary.distance(point)
        if d < best_d:
            proj = boundary.project(point)
            a = boundary.interpolate(max(proj - 1.0, 0.0))
            b = boundary.interpolate(min(proj + 1.0, boundary.length))
            best, best_d = math.atan2(b.y - a.y, b.x - a.x), d
    if best is None:
        return tangent
    if abs(wrap_angle(best - tangent)) > math.pi / 2:
        best += math.pi
    return best
