"""Waypoints from a Voronoi diagram of the obstacle boundaries (thesis 3.2), checked for the hull. No ROS.

1. Sample every land and quay boundary every ``sample_spacing_m`` (plus a frame around the
   scene, only to bound the diagram) and build ``scipy.spatial.Voronoi`` of the samples:
   its edges run at maximum clearance between obstacles.
2. Keep the finite edges whose centreline clearance is at least half beam + safety margin
   (a hull cannot pass where its centreline does not fit), measured exactly.
3. The berth: the hull at the berth pose, and the **approach leg** of ``approach_distance_m``
   along the berth heading (sailed ahead, or stern first with ``approach: astern``: then the
   approach point lies *ahead* of the berth), checked with the berth margin.  Behind the
   approach point the berth line is extended in steps of half a ship length while it stays
   clear: entry points from which a ship already on the berth heading needs no turn at all
   (this is how berths alongside walls and at the end of basins, and berths that need a
   turn of up to 180 deg, plan).
4. Start, entry points and approach point are linked to nearby kept vertices; Dijkstra with
   cost ``length * (1 + clearance_penalty * required / clearance)``; the path's points are
   the midpoints of consecutive Voronoi vertices (3.1).
5. **Hull-aware thinning** (:mod:`ship_gnc_model.hull`, :mod:`ship_guidance.hull_sweep`): from each waypoint the next is
   the farthest path point such that the leg's hull sweep and the turn about the waypoint
   (from the heading of the leg before to the leg after) keep the safety margin; the last
   turn onto the berth heading, at the approach or an entry point, keeps its margin too.
   Where a turn does not fit, the search backs off to nearer points (an *alignment*
   waypoint that splits the turn) and, failing that, to other points; if the path still
   fails, the route is planned through a *turning* point in open water where any turn fits.
   The thinning can only choose among one path's points, so when the shortest path holds
   no chain that fits (e.g. a straight link whose centreline clears half beam + berth
   margin but whose hull sweep misses the safety margin), the planner re-plans through
   ``PATH_MODES``: links (and the direct link) only where they fit the hull as legs, long
   segments subdivided; then without the clearance-share preference; then only through
   edges on which any turn fits, each directly and via a turning point.
   A refusal names the point or leg, the room it has, the room it needs and the parameter.
   Margins: every turn after the start keeps the safety margin (a long hull swings most
   when it turns; the start, at rest, the berth margin); legs keep it too, except within
   ``slow_zone_m`` of the berth along the route (three ship lengths, where the speed
   schedule holds the ship at 1 m/s or less), where they keep the berth margin.  The search
   is bounded (expansions, ``planning_time_budget_s`` of the planning thread's CPU time).
6. Yaw per waypoint: the path tangent (or the slope of the nearest bound, thesis), the
   outgoing heading after turns over 45 deg (the ship turns at the pivot before it leaves).

All in the ENU ``map`` frame; yaw is ROS yaw (counter-clockwise from east), radians.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.spatial import Voronoi, cKDTree
from shapely.geometry import LineString, Point

from ship_gnc_common.frames import wrap_angle
from ship_gnc_model.hull import TURN_STEP_RAD, HullShape, hull_at, leg_sweeps, turn_sweep_parts
from ship_guidance.harbour_map import HarbourMap, as_polygons
from ship_guidance.hull_sweep import ObstacleIndex, describe

APPROACH_MODES = ("ahead", "astern")
STRAIGHT_ON_RAD = math.radians(1.0)  # smaller heading changes are no turn: the legs' sweeps cover them
TANGENT_TURN_LIMIT_RAD = math.radians(45.0)  # larger turns: the waypoint takes the outgoing heading
TURN_BATCH = 12  # turn sweeps evaluated together while searching the next waypoint
BRANCHES = 3  # path points tried from one waypoint before it counts as a dead end
MAX_EXPANSIONS = 250  # waypoints expanded per search before it gives up (then the closest miss is named)
MAX_EXPANSIONS_TOTAL = 600  # ... and over all searches of one pass of a plan (turning points included)
RESAMPLE_SHIP_LENGTHS = 0.2  # path points kept this far apart as waypoint candidates
LINK_SEARCH_ROUNDS = 4  # a point without a link among its nearest vertices tries 4x, 16x, 64x as many


class PlanningError(ValueError):
    """No route: names why and where (start or berth not in free water, a turn or leg without room, ...)."""


@dataclass(frozen=True)
class PlannerSettings:
    """Geometry of the ship and the planner's tunables (m, s)."""

    beam_m: float
    length_m: float
    safety_margin_m: float
    berth_margin_m: float
    sample_spacing_m: float
    frame_padding_m: float
    clearance_penalty: float
    connect_neighbours: int
    approach_distance_m: float
    thin_waypoints: bool
    yaw_mode: str  # tangent | bound
    approach: str = "ahead"  # ahead | astern (contract 7)
    entry_extension_ship_lengths: float = 4.0
    turning_candidates: int = 4
    planning_time_budget_s: float = 5.0
    thin_keep_clearance_share: float = 0.75
    thin_clearance_cap_m: float = 40.0
    slow_zone_m: float = 0.0  # within this of the berth (along the route) the ship is slow: berth margin
    # land of more vertices than this is planned on its conservative outline (HarbourMap.for_planning)
    simplify_above_vertices: int = 20_000
    simplify_tolerance_m: float = 1.0
    band_above_samples: int = 8000  # maps sampled into more boundary points than this plan in a band (0: never)
    band_half_width_m: float = 1000.0  # the band: the coarse route grown by this on each side
    band_coarse_spacing_m: float = 50.0  # boundary sampling of the coarse route

    @property
    def required_clearance_m(self) -> float:
        """Half beam plus the safety margin: the least centreline distance of a route leg to any obstacle."""
        return 0.5 * self.beam_m + self.safety_margin_m

    @property
    def berth_clearance_m(self) -> float:
        """Half beam plus the berth margin: the least centreline clearance near start and berth."""
        return 0.5 * self.beam_m + self.berth_margin_m

    @property
    def hull(self) -> HullShape:
        """The hull outline used for the sweeps."""
        return HullShape(max(self.length_m, self.beam_m), self.beam_m)


@dataclass(frozen=True)
class Waypoint:
    """One reference pose (ENU map frame). ``leg_yaw_rad``: the heading held on the leg that
    ends here (the approach leg: the berth heading, also stern first); None: along the leg."""

    x_m: float
    y_m: float
    yaw_rad: float
    kind: str  # sea | voronoi | alignment | turning | entry | approach | pre_berth | berth
    leg_yaw_rad: float | None = None


@dataclass(frozen=True)
class Route:
    """The plan and what was measured of it."""

    waypoints: list[Waypoint]
    min_clearance_m: float  # centreline, along start -> ... -> approach (measured)
    approach_clearance_m: float  # centreline, along approach -> berth (measured)
    narrowest_xy: tuple[float, float]  # where the hull comes closest to an obstacle
    voronoi_vertices: int
    kept_edges: int
    start_xy: tuple[float, float] = (math.nan, math.nan)
    start_yaw_rad: float = math.nan
    hull_clearance_m: float = math.nan  # hull sweeps of the legs and turns up to the approach point
    approach_hull_clearance_m: float = math.nan  # approach leg, the turn onto it and the berth pose
    planning_time_s: float = math.nan
    approach: str = "ahead"
    manoeuvre: str = "line"  # line | alongside (ship_guidance.berthing)
    berth_side: str | None = None  # alongside: port | starboard side to
    lateral_clearance_m: float = math.nan  # alongside: hull sweep of the lateral leg
    planned_in: str = "full map"  # full map | band (the fine graph only around a coarse route)

    @property
    def lateral(self) -> bool:
        """Whether the last leg is sailed sideways (alongside: pre-berth point -> berth)."""
        return len(self.waypoints) >= 2 and self.waypoints[-2].kind == "pre_berth"

    @property
    def points(self) -> np.ndarray:
        """Start and every waypoint (k x 2)."""
        pts = [(w.x_m, w.y_m) for w in self.waypoints]
        if math.isfinite(self.start_xy[0]):
            pts.insert(0, self.start_xy)
        return np.array(pts, dtype=float)

    @property
    def length_m(self) -> float:
        """Length sailed: from the start through every waypoint to the berth (the first leg included)."""
        pts = self.points
        return float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0


SEA_JOIN_BEYOND_M = 5000.0  # starts farther than this outside the map's features get an open-sea leg


def sea_join(harbour: HarbourMap, start_xy: np.ndarray, berth_xy: np.ndarray,
             padding_m: float) -> np.ndarray | None:
    """Where a start far out at sea joins the map, or None when it lies near enough to plan directly.

    A start more than ``SEA_JOIN_BEYOND_M`` (5 km, the old extent rule's margin: every start
    that planned before plans as it did) outside the map's features (and the berth) sails
    straight to the nearest point of their bounds grown by ``padding_m`` (the diagram's frame
    padding), where the map's water begins.  The leg lies wholly outside that box, at least
    ``padding_m`` from every feature, so it is open sea whatever the start's distance (10 km or
    50 km out); the planner's work then
    depends on the map, not on how far out the ship comes from."""
    min_x, min_y, max_x, max_y = harbour.bounds
    min_x, max_x = min(min_x, berth_xy[0]), max(max_x, berth_xy[0])
    min_y, max_y = min(min_y, berth_xy[1]), max(max_y, berth_xy[1])
    x, y = float(start_xy[0]), float(start_xy[1])
    near = max(padding_m, SEA_JOIN_BEYOND_M)  # closer starts plan directly, as they always did
    if min_x - near <= x <= max_x + near and min_y - near <= y <= max_y + near:
        return None
    return np.array([min(max(x, min_x - padding_m), max_x + padding_m),
                     min(max(y, min_y - padding_m), max_y + padding_m)])


def boundary_lines(harbour: HarbourMap) -> list:
    """Every land ring and quay of the map (the lines the planner samples)."""
    lines = []
    for poly in as_polygons(harbour.land):
        lines.append(poly.exterior)
        lines.extend(poly.interiors)
    lines.extend(q for q in harbour.quays if not q.is_empty)
    return lines


def sample_boundaries(harbour: HarbourMap, spacing_m: float, within: shapely.Geometry | None = None,
                      arc_table: bool = False) -> np.ndarray:
    """Points every ``spacing_m`` along every land ring and quay (only their pieces ``within`` an
    area when one is given: every boundary point in it then lies within a spacing of a sample).
    ``arc_table``: every line through one arc-length table (see ``LONG_LINE_VERTICES``)."""
    lines = boundary_lines(harbour)
    if within is not None:
        clipped = shapely.intersection(np.array(lines, dtype=object), within)
        lines = [g for g in shapely.get_parts(shapely.get_parts(clipped))
                 if g.geom_type in ("LineString", "LinearRing") and g.length > 0.0]
    points = []
    for line in lines:
        n = max(int(math.ceil(line.length / spacing_m)), 1)
        distances = np.linspace(0.0, line.length, n, endpoint=False)
        if arc_table or within is not None or shapely.get_num_coordinates(line) > LONG_LINE_VERTICES:
            points.append(_along(shapely.get_coordinates(line), distances))
        else:
            points.append(shapely.get_coordinates(shapely.line_interpolate_point(line, distances)))
    return np.vstack(points) if points else np.zeros((0, 2))


# GEOS interpolates each point by walking the line from its start: n points on a line of m
# vertices cost n * m (a 150,000-vertex island took minutes).  Longer lines than this use
# one arc-length table instead (the maps in config/ are far shorter and keep GEOS's bits)
LONG_LINE_VERTICES = 10_000


def _along(coords: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """Points at ``distances`` (m, ascending) along the polyline ``coords`` (m x 2)."""
    seg = np.hypot(*np.diff(coords, axis=0).T)
    start = np.concatenate([[0.0], np.cumsum(seg)])
    i = np.clip(np.searchsorted(start, distances, side="right") - 1, 0, len(seg) - 1)
    frac = np.where(seg[i] > 0.0, (distances - start[i]) / np.where(seg[i] > 0.0, seg[i], 1.0), 0.0)
    return coords[i] + frac[:, None] * (coords[i + 1] - coords[i])


def _frame_points(ring, spacing_m: float, arc_table: bool) -> np.ndarray:
    """Points every ``spacing_m`` (at least 8) around a frame ring."""
    distances = np.linspace(0, ring.length, max(int(ring.length / spacing_m), 8), endpoint=False)
    if arc_table:
        return _along(shapely.get_coordinates(ring), distances)
    return shapely.get_coordinates(shapely.line_interpolate_point(ring, distances))


def _heading(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.atleast_2d(b) - np.atleast_2d(a)
    return np.arctan2(d[:, 1], d[:, 0])


@dataclass
class _Miss:
    """The closest a failed search came: reported when nothing fits."""

    progress_m: float = -math.inf  # minus the distance of the failing place from the berth
    shortfall_m: float = -math.inf  # room less need there (< 0)
    text: Callable[[], str] | None = None  # builds the message (only for a refusal)


@dataclass
class _Context:
    harbour: HarbourMap
    s: PlannerSettings
    index: ObstacleIndex
    hull: HullShape
    deadline: float  # time.thread_time() at which the budget is spent (CPU s of the planning thread)
    started: float  # time.perf_counter() at the start (the route reports its wall planning time)
    miss: _Miss = field(default_factory=_Miss)
    final_turn_limits: dict = field(default_factory=dict)
    expansions_left: int = MAX_EXPANSIONS_TOTAL
    pivot_clear: dict = field(default_factory=dict)

    def check_time(self, stage: str) -> None:
        # the planner's own CPU time, not wall time: a loaded machine that keeps the planner off
        # its core for seconds must not turn a route that plans on an idle one into a refusal
        if time.thread_time() > self.deadline:
            raise PlanningError(f"route planning exceeded planning_time_budget_s = {self.s.planning_time_budget_s:g} s "
                                f"({stage}): raise planning_time_budget_s or sample_spacing_m")

    def leg_clear(self, a: np.ndarray, b: np.ndarray, yaw: np.ndarray | None = None) -> np.ndarray:
        """Hull-sweep clearance of legs a -> b (vectorised over b), heading along the leg unless given."""
        b = np.atleast_2d(b)
        a = np.broadcast_to(a, b.shape)
        yaw = _heading(a, b) if yaw is None else yaw
        return self.index.distances(leg_sweeps(self.hull, a, b, yaw))

    def turn_clear(self, pivots: np.ndarray, yaw_from: np.ndarray, yaw_to: np.ndarray) -> np.ndarray:
        """Hull-sweep clearance of turns about ``pivots`` (vectorised)."""
        pivots = np.atleast_2d(pivots)
        parts, owner = turn_sweep_parts(self.hull, pivots, yaw_from, yaw_to)
        out = np.full(len(pivots), math.inf)
        np.minimum.at(out, owner, self.index.distances(parts))
        return out

    @property
    def any_turn_room_m(self) -> float:
        """Radius of the disc about the pivot that holds every turn's sweep parts (the outline's
        farthest point, scaled as :func:`turn_sweep_parts` scales it)."""
        return self.hull.turn_radius_m / math.cos(0.5 * TURN_STEP_RAD)

    def pivot_clearance(self, pivot: np.ndarray) -> float:
        """Centreline clearance of a pivot (cached per point): where it exceeds the room any
        turn needs plus the margin, every turn there fits without computing its sweep."""
        key = (float(pivot[0]), float(pivot[1]))
        value = self.pivot_clear.get(key)
        if value is None:
            value = float(self.index.distances(np.array([shapely.points(pivot)]))[0])
            self.pivot_clear[key] = value
        return value

    def where(self, area) -> str:
        near = self.index.nearest(area)
        return f"the obstacle at {describe(near.obstacle_xy)}"


@dataclass(frozen=True)
class _Terminal:
    """A point where the route may end: the approach point or an entry point on the berth line."""

    xy: np.ndarray
    final_yaw: float | None  # heading it must turn onto (None: any, e.g. a turning point)
    margin_m: float
    margin_name: str
    kind: str
    to_berth_m: float = math.inf  # along the route from here to the berth


@dataclass(frozen=True)
class _PathMode:
    """One way of building the Dijkstra path that the hull-aware thinning searches; tried in
    the order of ``PATH_MODES`` until one gives a route (the first is the cheapest and usual)."""

    name: str
    hull_links: bool = False  # links to the graph (and the direct link) only where they fit the hull as legs
    wide: bool = False  # only edges where any turn fits (centreline clearance >= full-turn radius + safety margin)
    subdivide: bool = False  # long path segments split into candidate waypoints about a ship length apart
    keep_share: bool = True  # thinned legs keep thin_keep_clearance_share of the skipped path's clearance


PATH_MODES = (
    _PathMode("shortest"),
    _PathMode("hull-fitting links", hull_links=True, subdivide=True),
    _PathMode("hull-fitting links, margins only", hull_links=True, subdivide=True, keep_share=False),
    _PathMode("wide water", hull_links=True, wide=True, subdivide=True, keep_share=False),
)
SUBDIVIDE_MAX_POINTS = 150  # a subdivided path has at most about this many points


def plan_route(harbour: HarbourMap, start: tuple[float, float, float], berth: tuple[float, float, float],
               settings: PlannerSettings) -> Route:
    """Plan from ``start`` to ``berth`` (x, y, yaw in the ENU map frame); see the module doc."""
    s = settings
    if s.approach not in APPROACH_MODES:
        raise PlanningError(f"berth approach must be one of {APPROACH_MODES}, not {s.approach!r}")
    started = time.perf_counter()
    deadline = time.thread_time() + s.planning_time_budget_s
    ctx = _Context(harbour, s, ObstacleIndex(harbour), s.hull, deadline, started)
    start_xy, berth_xy = np.array(start[:2], dtype=float), np.array(berth[:2], dtype=float)
    heading = np.array([math.cos(berth[2]), math.sin(berth[2])])
    sign = 1.0 if s.approach == "astern" else -1.0  # astern: the approach point lies ahead of the berth
    approach_xy = berth_xy + sign * s.approach_distance_m * heading
    has_approach = s.approach_distance_m > 0.0
    _check_poses(ctx, start, berth, approach_xy if has_approach else None)
    # a start far out at sea: an open-sea leg to the point where the map's water begins; the
    # diagram (and the work) then covers the map, not the sea between it and the start
    origin_xy, origin_yaw, origin_margin = start_xy, float(start[2]), s.berth_margin_m
    join = sea_join(harbour, start_xy, berth_xy, s.frame_padding_m)
    if join is not None:
        origin_xy, origin_yaw, origin_margin = join, float(_heading(start_xy, join)[0]), s.safety_margin_m

    approach_clearance = approach_hull = math.inf
    terminals: list[_Terminal] = []
    if has_approach:
        approach_clearance = harbour.clearance(LineString([approach_xy, berth_xy]))
        approach_hull = _check_approach_leg(ctx, approach_xy, berth_xy, berth[2])
        # turns keep the safety margin wherever they are (a long hull swings most when it turns);
        # straight legs within the slow zone keep the berth margin
        terminals.append(_Terminal(approach_xy, berth[2], s.safety_margin_m, "safety_margin_m", "approach",
                                   s.approach_distance_m))
        if s.approach == "ahead":
            terminals.extend(_entry_points(ctx, approach_xy, heading, berth[2]))
    else:
        terminals.append(_Terminal(berth_xy, berth[2], s.safety_margin_m, "safety_margin_m", "berth", 0.0))
        approach_clearance = approach_hull = math.nan  # no approach leg

    origin = (*origin_xy, origin_yaw)
    points = kinds = None
    planned_in = "full map"
    band = _route_band(ctx, origin, berth, origin_xy, terminals)
    if band is not None:  # the fine graph only around a coarse route; the full map when it has none
        try:
            graph = _VoronoiGraph(ctx, origin, berth, band)
            ctx.check_time("Voronoi diagram in the band")
            points, kinds = _search(ctx, graph, origin_xy, origin_yaw, origin_margin, terminals)
            planned_in = "band"
        except _EmptyBand:
            pass
    if points is None:
        ctx.miss = _Miss()  # a refusal names the whole map's closest miss, never the band's
        graph = _VoronoiGraph(ctx, origin, berth)
        ctx.check_time("Voronoi diagram")
        points, kinds = _search(ctx, graph, origin_xy, origin_yaw, origin_margin, terminals)
        planned_in = "full map"
    if points is None:
        raise PlanningError(_refusal(ctx, graph))

    if join is not None:  # start -> the join point (open sea) -> the route planned from there
        points, kinds = [start_xy, *points], ["start", "sea", *kinds[1:]]
    points, kinds = _merge_collinear(ctx, points, kinds)
    # points: start, inner waypoints..., the terminal (approach point, entry point or berth)
    if has_approach and kinds[-1] == "entry":
        points, kinds = [*points, approach_xy], [*kinds, "approach"]
    route_pts = points  # start ... approach point (or berth when there is no approach leg)
    centre = [harbour.clearance(LineString([a, b])) for a, b in zip(route_pts, route_pts[1:])]
    hull_clear, narrowest = _measure(ctx, route_pts, start[2], berth[2], has_approach)
    last_turn = float(ctx.turn_clear(route_pts[-1], _heading(route_pts[-2], route_pts[-1])[0], berth[2])[0])
    approach_hull = min(approach_hull, last_turn) if has_approach else last_turn
    waypoints = _with_yaw(harbour, route_pts, kinds, berth, s, has_approach)
    return Route(waypoints=waypoints, min_clearance_m=float(min(centre)),
                 approach_clearance_m=float(approach_clearance), narrowest_xy=narrowest,
                 voronoi_vertices=graph.n_vertices, kept_edges=graph.kept_edges,
                 start_xy=(float(start[0]), float(start[1])), start_yaw_rad=float(start[2]),
                 hull_clearance_m=hull_clear, approach_hull_clearance_m=float(approach_hull),
                 planning_time_s=time.perf_counter() - started, approach=s.approach, planned_in=planned_in)


def _search(ctx: _Context, graph: _VoronoiGraph, origin_xy: np.ndarray, origin_yaw: float, origin_margin: float,
            terminals: list[_Terminal]) -> tuple[list, list] | tuple[None, None]:
    """The route on one graph: the shortest path first, directly or via a turning point, then the other modes."""
    for modes in (PATH_MODES[:1], PATH_MODES[1:]):
        ctx.expansions_left = MAX_EXPANSIONS_TOTAL  # each pass has its own search budget
        points, kinds = _plan_segment(ctx, graph, origin_xy, origin_yaw, origin_margin, terminals, modes)
        if points is None:
            points, kinds = _via_turning_point(ctx, graph, origin_xy, origin_yaw, terminals, modes, origin_margin)
        if points is not None:
            return points, kinds
    return None, None


def boundary_samples_estimate(harbour: HarbourMap, spacing_m: float) -> int:
    """How many boundary samples the whole map takes at ``spacing_m`` (its boundary length / spacing)."""
    return int(sum(line.length for line in boundary_lines(harbour)) / spacing_m)


def _route_band(ctx: _Context, origin, berth, origin_xy: np.ndarray,
                terminals: list[_Terminal]) -> shapely.Geometry | None:
    """The band to plan in on a large map: the centreline path of a coarse diagram (boundary
    sampled every ``band_coarse_spacing_m``) grown by ``band_half_width_m``; None on a map of
    at most ``band_above_samples`` samples, or when the coarse diagram has no path (the whole
    map is planned then).  The band only narrows where the fine graph is built: every check of
    the route is the same, and a band without a route falls back to the whole map."""
    s = ctx.s
    if s.band_above_samples <= 0 or s.band_coarse_spacing_m <= s.sample_spacing_m \
            or boundary_samples_estimate(ctx.harbour, s.sample_spacing_m) <= s.band_above_samples:
        return None
    coarse = dataclasses.replace(ctx, s=dataclasses.replace(s, sample_spacing_m=s.band_coarse_spacing_m))
    try:
        path = _VoronoiGraph(coarse, origin, berth, arc_table=True).path(origin_xy, terminals)
    except PlanningError:
        return None
    ctx.check_time("coarse route")
    if path is None:
        return None
    band = LineString(np.array(path)).buffer(s.band_half_width_m)
    return shapely.union_all([band, *(shapely.Point(t.xy).buffer(s.band_half_width_m) for t in terminals)])


def _check_poses(ctx: _Context, start, berth, approach_xy: np.ndarray | None) -> None:
    """Start, berth and approach point in free water; the hull at start and berth clear by the berth margin."""
    s, harbour = ctx.s, ctx.harbour
    named = [("start", start[:2]), ("berth", berth[:2])]
    if approach_xy is not None:
        named.append(("berth approach point", approach_xy))
    for name, xy in named:
        if harbour.is_on_land(float(xy[0]), float(xy[1])):
            if name == "berth approach point":
                side = "ahead of" if s.approach == "astern" else "astern of"
                raise PlanningError(f"the berth approach point {describe(xy)} ({s.approach_distance_m:.0f} m {side} "
                                    "the berth on its heading) is on land: shorten approach_distance_m (or the berth's "
                                    "approach_length_m) or change the berth's approach")
            raise PlanningError(f"the {name} {describe(xy)} is on land")
    for name, pose in (("start", start), ("berth", berth)):
        area = hull_at(ctx.hull, pose[0], pose[1], pose[2])
        near = ctx.index.nearest(area)
        if near.distance_m < s.berth_margin_m:
            raise PlanningError(
                f"the {name} ({pose[0]:.0f}, {pose[1]:.0f}): the hull there is {near.distance_m:.1f} m from "
                f"the obstacle at {describe(near.obstacle_xy)}, less than the berth margin {s.berth_margin_m:.1f} m "
                f"(half beam {0.5 * s.beam_m:.1f} m + berth_margin_m from its side): move the {name} or lower "
                "berth_margin_m")


def _check_approach_leg(ctx: _Context, approach_xy: np.ndarray, berth_xy: np.ndarray, berth_yaw: float) -> float:
    s = ctx.s
    area = leg_sweeps(ctx.hull, approach_xy, berth_xy, np.array([berth_yaw]))[0]
    clear = float(ctx.index.distances(np.array([area]))[0])
    if clear < s.berth_margin_m:
        how = "stern first" if s.approach == "astern" else "ahead"
        raise PlanningError(
            f"the berth approach leg from {describe(approach_xy)} to the berth {describe(berth_xy)} "
            f"({s.approach_distance_m:.0f} m on the berth heading, sailed {how}) leaves the hull {clear:.1f} m from "
            f"{ctx.where(area)}; it needs {s.berth_margin_m:.1f} m (berth_margin_m): change approach_distance_m "
            "(or the berth's approach_length_m / approach) or the berth")
    return clear


def _entry_points(ctx: _Context, approach_xy: np.ndarray, heading: np.ndarray, berth_yaw: float) -> list[_Terminal]:
    """Points further back on the berth line from which the leg to the approach point is clear
    (the berth margin within ``slow_zone_m`` of the berth, the safety margin beyond)."""
    s = ctx.s
    step = 0.5 * s.length_m
    n = int(s.entry_extension_ship_lengths * s.length_m / step) if step > 0 else 0
    out: list[_Terminal] = []
    q = _Terminal(approach_xy, berth_yaw, s.berth_margin_m, "berth_margin_m", "approach", s.approach_distance_m)
    for k in range(1, n + 1):
        xy = approach_xy - k * step * heading
        if ctx.harbour.is_on_land(float(xy[0]), float(xy[1])):
            break
        clear, need = _terminal_leg_clear(ctx, xy, q)
        if clear < need:
            break
        to_berth = s.approach_distance_m + k * step
        out.append(_Terminal(xy, berth_yaw, s.safety_margin_m, "safety_margin_m", "entry", to_berth))
    return out


def _ridge_clearance(ctx: _Context, vertices: np.ndarray, ridges: np.ndarray, generators: np.ndarray,
                     points: np.ndarray, n_samples: int) -> np.ndarray:
    """Clearance of each Voronoi ridge from land and quays: exact wherever a decision hangs on it.

    A ridge's points are nearest to its two generating samples, at least ``d`` (the ridge's
    distance from one of them) away; every boundary point lies within one sample spacing of a
    sample (rings and quays are sampled at that spacing or closer), so the ridge's true
    clearance lies in ``[d - spacing, d]`` when a generator is a boundary sample (and is 0 if it
    lies on land).  Ridges whose band straddles a threshold the graph uses (half beam + safety
    margin; the room any turn needs) and ridges between two frame points are measured exactly;
    the rest keep ``d`` (a ridge below a threshold by the bound is below it exactly; above it, a
    point of it tells land from water).  On a 30 km fjord this measures a few per cent of the
    ridges instead of every one."""
    s = ctx.s
    a, b = vertices[ridges[:, 0]], vertices[ridges[:, 1]]
    p = points[generators[:, 0]]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0.0, 1.0)
    d = np.hypot(*(a + t[:, None] * ab - p).T)
    band = s.sample_spacing_m
    exact = (generators[:, 0] >= n_samples) & (generators[:, 1] >= n_samples)  # two frame points: no bound
    for threshold in (s.required_clearance_m, ctx.hull.turn_radius_m + s.safety_margin_m):
        exact |= (d >= threshold) & (d < threshold + band)
    clearance = d.copy()
    if exact.any():
        clearance[exact] = ctx.index.distances(shapely.linestrings(np.stack([a[exact], b[exact]], axis=1)))
    bounded = np.nonzero(~exact & (d >= s.required_clearance_m))[0]
    land = ctx.index.land
    if len(bounded) and land is not None:
        mid = 0.5 * (a[bounded] + b[bounded])
        clearance[bounded[shapely.contains_xy(land, mid[:, 0], mid[:, 1])]] = 0.0
    return clearance


class _EmptyBand(Exception):
    """The band around the coarse route holds no usable Voronoi edge (the full map is planned instead)."""


def band_reach_m(s: PlannerSettings) -> float:
    """How far outside the band the boundary is sampled: every threshold the graph decides
    (half beam + safety margin, the room any turn needs) plus three spacings, so that inside the
    band each of those decisions is the one the whole map's samples would give (see
    :func:`_ridge_clearance`: a ridge's clearance is at least min(d - spacing, this reach))."""
    turn_room = s.hull.turn_radius_m / math.cos(0.5 * TURN_STEP_RAD)
    return max(s.required_clearance_m, turn_room + s.safety_margin_m) + 3.0 * s.sample_spacing_m


class _VoronoiGraph:
    """Kept Voronoi edges as a graph; points are linked to it on demand.

    ``band`` (an area, or None for the whole map): only the boundary within
    :func:`band_reach_m` of it is sampled, the diagram is bounded by points around that, and
    only edges inside the band are kept (:func:`plan_route`'s band planning)."""

    def __init__(self, ctx: _Context, start, berth, band: shapely.Geometry | None = None,
                 arc_table: bool = False) -> None:
        s, harbour = ctx.s, ctx.harbour
        self.ctx = ctx
        required = s.required_clearance_m
        if band is None:
            samples = sample_boundaries(harbour, s.sample_spacing_m, arc_table=arc_table)
            min_x, min_y, max_x, max_y = harbour.bounds
            pad = s.frame_padding_m
            min_x, max_x = min(min_x, start[0], berth[0]) - pad, max(max_x, start[0], berth[0]) + pad
            min_y, max_y = min(min_y, start[1], berth[1]) - pad, max(max_y, start[1], berth[1]) + pad
            frame = LineString([(min_x, min_y), (max_x, min_y), (max_x, max_y), (min_x, max_y), (min_x, min_y)])
            rings = [frame]
        else:
            reach = band_reach_m(s)
            samples = sample_boundaries(harbour, s.sample_spacing_m, band.buffer(reach))
            outer = band.buffer(reach + 4.0 * s.sample_spacing_m)
            rings = [ring for poly in as_polygons(outer) for ring in (poly.exterior, *poly.interiors)]
        frame_pts = np.vstack([_frame_points(ring, 4.0 * s.sample_spacing_m, band is not None) for ring in rings])
        points = np.vstack([samples, frame_pts]) if len(samples) else frame_pts
        vor = Voronoi(points)
        vertices = vor.vertices
        if band is None:
            inside = ((vertices[:, 0] > min_x) & (vertices[:, 0] < max_x) & (vertices[:, 1] > min_y)
                      & (vertices[:, 1] < max_y))
        else:
            shapely.prepare(band)
            inside = shapely.contains_xy(band, vertices[:, 0], vertices[:, 1])
        ridges = np.asarray(vor.ridge_vertices, dtype=int).reshape(-1, 2)  # 2-D: two vertices each (-1: at infinity)
        generators = np.asarray(vor.ridge_points, dtype=int).reshape(-1, 2)
        usable = (ridges >= 0).all(axis=1)
        ridges, generators = ridges[usable], generators[usable]
        usable = (inside[ridges[:, 0]] & inside[ridges[:, 1]]
                  & np.any(vertices[ridges[:, 0]] != vertices[ridges[:, 1]], axis=1))  # no zero-length edges
        ridges, generators = ridges[usable], generators[usable]
        if not len(ridges):
            if band is not None:
                raise _EmptyBand()
            raise PlanningError("the Voronoi diagram has no usable edges")
        clearance = _ridge_clearance(ctx, vertices, ridges, generators, points, len(samples))
        keep = clearance >= required
        self.vertices, self.n_vertices, self.kept_edges = vertices, len(vertices), int(keep.sum())
        self.edges: dict[int, list[tuple[int, float]]] = {}
        kept, kept_clear = ridges[keep], clearance[keep]
        costs = (np.hypot(*(vertices[kept[:, 0]] - vertices[kept[:, 1]]).T)
                 * (1.0 + s.clearance_penalty * required / np.maximum(kept_clear, 1e-9)))
        self.edge_rows = list(zip(kept[:, 0].tolist(), kept[:, 1].tolist(), costs.tolist(), kept_clear.tolist()))
        for a, b, cost, _ in self.edge_rows:
            self.edges.setdefault(a, []).append((b, cost))
            self.edges.setdefault(b, []).append((a, cost))
        self._wide: dict[float, tuple] = {}
        self.nodes = np.array(sorted(self.edges), dtype=int)
        self.tree = cKDTree(vertices[self.nodes]) if len(self.nodes) else None
        self._samples = samples
        self._node_clearance: np.ndarray | None = None

    @property
    def node_clearance(self) -> np.ndarray:
        """Centreline clearance of each kept vertex (``nodes``): exact only where it can reach the
        room any turn needs (the turning points), else the upper bound of the nearest sample;
        computed when a turning point is first searched for."""
        if self._node_clearance is None:
            self._node_clearance = np.zeros(0)
            if len(self.nodes):
                ctx, samples = self.ctx, self._samples
                node_xy = self.vertices[self.nodes]
                upper = cKDTree(samples).query(node_xy)[0] if len(samples) else np.full(len(node_xy), math.inf)
                self._node_clearance = upper.copy()
                room = ctx.hull.turn_radius_m + ctx.s.safety_margin_m
                near_enough = upper >= room
                if near_enough.any():
                    self._node_clearance[near_enough] = ctx.index.distances(shapely.points(node_xy[near_enough]))
        return self._node_clearance

    def adjacency(self, min_clearance_m: float) -> tuple[dict[int, list[tuple[int, float]]], np.ndarray, cKDTree]:
        """(edges, their vertices, a KD-tree of those) of the kept edges with at least
        ``min_clearance_m`` of centreline clearance (cached)."""
        if min_clearance_m <= self.ctx.s.required_clearance_m:
            return self.edges, self.nodes, self.tree
        if min_clearance_m not in self._wide:
            edges: dict[int, list[tuple[int, float]]] = {}
            for a, b, cost, c in self.edge_rows:
                if c >= min_clearance_m:
                    edges.setdefault(a, []).append((b, cost))
                    edges.setdefault(b, []).append((a, cost))
            nodes = np.array(sorted(edges), dtype=int)
            self._wide[min_clearance_m] = (edges, nodes, cKDTree(self.vertices[nodes]) if len(nodes) else None)
        return self._wide[min_clearance_m]

    def links(self, xy: np.ndarray, need_m: float, subset: tuple | None = None,
              accept: Callable[[np.ndarray], np.ndarray] | None = None) -> list[tuple[int, float]]:
        """(vertex, cost) of free centreline links from ``xy`` to its ``connect_neighbours``
        nearest kept vertices (of ``subset``, an :meth:`adjacency`; default all kept ones),
        and of those only the ones ``accept`` (vertex coordinates -> mask) takes.  When none of
        them gives a link (they lie behind land, e.g. inside a lagoon whose wall the point lies
        off, while the open-water vertices are farther), the next nearest are tried, four
        times as many each round, up to ``LINK_SEARCH_ROUNDS`` rounds."""
        _, nodes, tree = subset or (self.edges, self.nodes, self.tree)
        if tree is None or not len(nodes):
            return []
        s = self.ctx.s
        done, count = 0, min(s.connect_neighbours, len(nodes))
        out: list[tuple[int, float]] = []
        for _ in range(LINK_SEARCH_ROUNDS):
            if out or done >= len(nodes):
                break
            _, idx = tree.query(xy, k=count)
            vs = nodes[np.atleast_1d(idx)[done:]]
            segs = shapely.linestrings(np.stack([np.broadcast_to(xy, (len(vs), 2)), self.vertices[vs]], axis=1))
            clear = self.ctx.index.distances(segs)
            free = clear >= need_m
            if accept is not None and free.any():
                free[free] = accept(self.vertices[vs[free]])
            out = [(int(v), self.link_cost(seg.length, float(c)))
                   for v, c, seg, f in zip(vs, clear, segs, free) if f]
            done, count = count, min(4 * count, len(nodes))
        return out

    def link_cost(self, length_m: float, clearance_m: float) -> float:
        """Cost of a link: as an edge's, ``length * (1 + penalty * required / clearance)``."""
        s = self.ctx.s
        return length_m * (1.0 + s.clearance_penalty * s.required_clearance_m / max(clearance_m, 1e-9))

    def path(self, from_xy: np.ndarray, terminals: list[_Terminal], mode: _PathMode | None = None,
             from_yaw: float | None = None, from_margin: float = 0.0) -> list[np.ndarray] | None:
        """Vertex midpoints of the cheapest path from ``from_xy`` to one of ``terminals`` (any), ends included.

        ``mode.hull_links``: a link from ``from_xy`` or into a terminal (or the direct link
        between them) is used only where it fits the hull as a leg: its sweep keeps the leg's
        margin, the turn onto it at ``from_xy`` keeps ``from_margin`` and the turn at the
        terminal onto the berth heading keeps the terminal's.  Otherwise links need only a
        centreline clearance of half beam + berth margin (the thinning checks the hull).
        ``mode.wide``: only Voronoi edges on which any turn fits."""
        mode = mode or PATH_MODES[0]
        ctx = self.ctx
        need = ctx.s.berth_clearance_m
        subset = self.adjacency(ctx.hull.turn_radius_m + ctx.s.safety_margin_m if mode.wide else 0.0)
        source, target = -1, -2
        graph = dict(subset[0])
        out_of = into = None
        if mode.hull_links:
            def out_of(ends: np.ndarray) -> np.ndarray:
                return self._fits_out_of(from_xy, ends, from_yaw, from_margin)
        graph[source] = self.links(from_xy, need, subset, out_of)
        goal_of: dict[int, int] = {}
        extra: dict[int, list[tuple[int, float]]] = {}
        for gi, t in enumerate(terminals):
            g = t.xy
            if np.linalg.norm(g - from_xy) < 1e-6:
                return [from_xy, g]
            node = -(gi + 3)
            if mode.hull_links:
                def into(starts: np.ndarray, t: _Terminal = t) -> np.ndarray:
                    return self._all_fit_into(starts, t)
            for v, cost in self.links(g, need, subset, into):
                extra.setdefault(v, []).append((node, cost))
            goal_of[node] = gi
            extra.setdefault(node, []).append((target, 0.0))
            direct = LineString([from_xy, g])
            c = ctx.harbour.clearance(direct)
            if c >= need and (not mode.hull_links or (  # the leg is checked against the terminal's need
                    self._fits_into(from_xy, t)
                    and self._fits_out_of(from_xy, g, from_yaw, from_margin, check_leg=False)[0])):
                cost = self.link_cost(direct.length, c) if mode.hull_links else direct.length
                graph[source] = [*graph[source], (node, cost)]
        for v, more in extra.items():
            graph[v] = [*graph.get(v, []), *more]
        nodes = _dijkstra(graph, source, target)
        if nodes is None:
            return None
        goal = terminals[goal_of[nodes[-2]]].xy
        vertex_path = [self.vertices[v] for v in nodes[1:-2]]
        if not vertex_path:
            return [from_xy, goal]
        midpoints = [0.5 * (a + b) for a, b in zip(vertex_path, vertex_path[1:])]  # thesis (3.1)
        return [from_xy, vertex_path[0], *midpoints, vertex_path[-1], goal]

    def _fits_out_of(self, from_xy: np.ndarray, ends: np.ndarray, from_yaw: float | None, from_margin: float,
                     check_leg: bool = True) -> np.ndarray:
        """Which legs from ``from_xy`` to ``ends`` keep the safety margin (``check_leg``) and
        whose turn at ``from_xy`` (from ``from_yaw``) keeps ``from_margin`` (vectorised)."""
        ctx = self.ctx
        ends = np.atleast_2d(ends)
        if not len(ends):
            return np.zeros(0, dtype=bool)
        ok = ctx.leg_clear(from_xy, ends) >= ctx.s.safety_margin_m if check_leg else np.ones(len(ends), dtype=bool)
        return ok & _turns_that_fit(ctx, from_xy, from_yaw, _heading(from_xy, ends), from_margin)

    def _all_fit_into(self, starts: np.ndarray, t: _Terminal) -> np.ndarray:
        """:meth:`_fits_into` for many starts (the legs' sweeps in one batch)."""
        starts = np.atleast_2d(starts)
        if not len(starts):
            return np.zeros(0, dtype=bool)
        clear, need = _terminal_pairs_clear(self.ctx, starts, [t] * len(starts))
        ok = clear >= need
        if t.final_yaw is not None:
            yaws = _heading(starts, t.xy)
            for k in np.nonzero(ok)[0]:
                ok[k] = _final_turn_fits(self.ctx, t, float(yaws[k]))
        return ok

    def _fits_into(self, a: np.ndarray, t: _Terminal) -> bool:
        """Whether the leg a -> terminal keeps its need and the turn there onto the berth heading fits."""
        clear, need = _terminal_leg_clear(self.ctx, a, t)
        if clear < need:
            return False
        return t.final_yaw is None or _final_turn_fits(self.ctx, t, float(_heading(a, t.xy)[0]))


def _plan_segment(ctx: _Context, graph: _VoronoiGraph, from_xy: np.ndarray, from_yaw: float | None,
                  from_margin: float, terminals: list[_Terminal],
                  modes: tuple[_PathMode, ...] = PATH_MODES) -> tuple[list, list] | tuple[None, None]:
    """Dijkstra path to the terminals, thinned with the hull sweeps; (points, kinds) or (None, None).

    The path modes are tried in turn (``PATH_MODES``): the shortest path first; where its
    thinning finds no chain that fits the hull (e.g. the path is one straight link whose
    centreline clears the berth clearance but whose hull sweep does not keep the safety
    margin, so the thinning has no other point to try), paths whose links fit the hull as
    legs, subdivided into more candidate waypoints, then without the clearance-share
    preference, then through water where any turn fits."""
    seen: list[tuple[np.ndarray, float]] = []
    for mode in modes:
        ctx.check_time(f"path ({mode.name})")
        dense = graph.path(from_xy, terminals, mode, from_yaw, from_margin)
        if dense is None:
            continue
        pts = np.array(dense)
        if mode.subdivide:
            pts = _subdivide(pts, ctx.hull.length_m)
        share = ctx.s.thin_keep_clearance_share if mode.keep_share else 0.0
        if any(len(p) == len(pts) and np.allclose(p, pts) and k == share for p, k in seen):
            continue  # the same path searched the same way: the same result
        seen.append((pts, share))
        result = _thin(ctx, pts, from_yaw, from_margin, terminals, share)
        if result is not None:
            return result
    return None, None


def _subdivide(pts: np.ndarray, spacing_m: float) -> np.ndarray:
    """Split path segments longer than ``spacing_m`` (at least 1/``SUBDIVIDE_MAX_POINTS`` of
    the path) into equal parts: more places for an alignment waypoint or a turn on long links."""
    total = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    spacing = max(spacing_m, total / SUBDIVIDE_MAX_POINTS, 1e-6)
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        k = int(math.ceil(float(np.hypot(*(b - a))) / spacing))
        out.extend(a + (b - a) * f for f in np.arange(1, k + 1) / max(k, 1))
    return np.array(out)


def _resample(pts: np.ndarray, spacing_m: float) -> np.ndarray:
    """Keep path points at least ``spacing_m`` apart (ends kept): fewer candidates, same path."""
    out = [pts[0]]
    for p in pts[1:-1]:
        if np.hypot(*(p - out[-1])) >= spacing_m:
            out.append(p)
    out.append(pts[-1])
    return np.array(out)


def _turns_that_fit(ctx: _Context, pivot: np.ndarray, yaw_in: float | None, yaw_out: np.ndarray,
                    margin_m: float) -> np.ndarray:
    """Which turns from ``yaw_in`` onto each of ``yaw_out`` about ``pivot`` keep ``margin_m``.

    On each side a larger turn sweeps a superset of a smaller one (and from 175 deg on the
    sweep is the full circle), so the clearance falls with the turn: a binary search per side
    finds the largest turn that fits with a few sweeps instead of one per candidate."""
    if yaw_in is None or not len(yaw_out):
        return np.ones(len(yaw_out), dtype=bool)
    if ctx.pivot_clearance(pivot) >= ctx.any_turn_room_m + margin_m:
        return np.ones(len(yaw_out), dtype=bool)  # every sweep lies within the disc any turn sweeps
    turn = np.remainder(np.asarray(yaw_out) - yaw_in + math.pi, 2.0 * math.pi) - math.pi
    out = np.abs(turn) < STRAIGHT_ON_RAD  # the legs before and after cover the hull's end poses
    for side in (1.0, -1.0):
        mine = np.nonzero(side * turn >= 0.0)[0]
        if not len(mine):
            continue
        angles = np.unique(side * turn[mine])  # ascending, >= 0
        lo, hi = -1, len(angles) - 1  # angles[:lo + 1] fit; find the last that does
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if ctx.turn_clear(pivot, yaw_in, yaw_in + side * angles[mid])[0] >= margin_m:
                lo = mid
            else:
                hi = mid - 1
        if lo >= 0:
            out[mine] |= side * turn[mine] <= angles[lo] + 1e-12
    return out


def _final_turn_fits(ctx: _Context, t: _Terminal, yaw_in: float) -> bool:
    """Whether the turn at terminal ``t`` from ``yaw_in`` onto its final heading keeps its margin.

    Per terminal and side the largest fitting turn is found once on a 1-degree grid (the
    clearance falls with the turn, see :func:`_turns_that_fit`); a turn fits when it is no
    larger than that grid angle."""
    key = (float(t.xy[0]), float(t.xy[1]), float(t.final_yaw))
    limits = ctx.final_turn_limits.get(key)
    if limits is None:
        grid = np.radians(np.arange(0.0, 181.0, 1.0))
        limits = []
        for side in (1.0, -1.0):
            fits = _turns_that_fit(ctx, t.xy, t.final_yaw, t.final_yaw + side * grid, t.margin_m)
            limits.append(float(grid[fits].max()) if fits.any() else -1.0)
        ctx.final_turn_limits[key] = limits
    # the turn as the ship makes it: from yaw_in onto the final heading
    turn = float(np.remainder(t.final_yaw - yaw_in + math.pi, 2.0 * math.pi) - math.pi)
    # the same sweep as turning back from the final heading by -turn
    side_limit = limits[1] if turn >= 0.0 else limits[0]
    return abs(turn) < STRAIGHT_ON_RAD or abs(turn) <= side_limit + 1e-12


def _terminal_pairs_clear(ctx: _Context, a: np.ndarray, ts: list[_Terminal]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_terminal_leg_clear` for the legs ``a[k] -> ts[k]`` (k of them), their sweeps in one batch."""
    s = ctx.s
    a = np.atleast_2d(np.asarray(a, dtype=float))
    txy = np.array([t.xy for t in ts], dtype=float).reshape(-1, 2)
    to_berth = np.array([t.to_berth_m for t in ts], dtype=float)
    d = txy - a
    length = np.hypot(d[:, 0], d[:, 1])
    yaw = np.arctan2(d[:, 1], d[:, 0])
    inside = s.slow_zone_m - to_berth  # how much of each leg's far end lies in the slow zone
    safety = (inside <= 0.0) | (length < 1e-9)
    whole = safety | (inside >= length)
    split = ~whole
    frac = np.where(split, inside / np.maximum(length, 1e-9), 0.0)
    cut = txy + (a - txy) * frac[:, None]
    starts = np.concatenate([a[whole], a[split], cut[split]])
    ends = np.concatenate([txy[whole], cut[split], txy[split]])
    yaws = np.concatenate([yaw[whole], yaw[split], yaw[split]])
    dist = ctx.index.distances(leg_sweeps(ctx.hull, starts, ends, yaws)) if len(starts) else np.zeros(0)
    clear = np.empty(len(ts))
    need = np.where(safety, s.safety_margin_m, s.berth_margin_m)
    n_whole, n_split = int(whole.sum()), int(split.sum())
    clear[whole] = dist[:n_whole]
    far, near = dist[n_whole:n_whole + n_split], dist[n_whole + n_split:]
    use_far = far - s.safety_margin_m < near - s.berth_margin_m
    clear[split] = np.where(use_far, far, near)
    need[split] = np.where(use_far, s.safety_margin_m, s.berth_margin_m)
    return clear, need


def _terminal_leg_clear(ctx: _Context, a: np.ndarray, t: _Terminal) -> tuple[float, float]:
    """(clearance, need) of the leg a -> terminal: the stretch within ``slow_zone_m`` of the
    berth (along the route) keeps the berth margin, the rest the safety margin."""
    s = ctx.s
    length = float(np.hypot(*(t.xy - a)))
    inside = s.slow_zone_m - t.to_berth_m  # how much of the leg's far end lies in the slow zone
    if inside <= 0.0 or length < 1e-9:
        return float(ctx.leg_clear(a, t.xy)[0]), s.safety_margin_m
    if inside >= length:
        return float(ctx.leg_clear(a, t.xy)[0]), s.berth_margin_m
    split = t.xy + (a - t.xy) * inside / length
    far, near = float(ctx.leg_clear(a, split)[0]), float(ctx.leg_clear(split, t.xy)[0])
    if far - s.safety_margin_m < near - s.berth_margin_m:
        return far, s.safety_margin_m
    return near, s.berth_margin_m


def _thin(ctx: _Context, pts: np.ndarray, from_yaw: float | None, from_margin: float,
          terminals: list[_Terminal], keep_share: float) -> tuple[list, list] | None:
    """Depth-first search for a chain of few waypoints along ``pts`` whose legs and turns fit.

    From a waypoint the candidates are the terminals and the path points ahead, farthest
    first; a candidate is taken when the leg's sweep keeps the safety margin, the turn at the
    waypoint keeps its margin and (for a terminal) the turn onto the berth heading keeps the
    terminal's.  At most ``BRANCHES`` path points are tried from each waypoint (the farthest
    that fits, then ones half and a quarter as far); dead ends are remembered by point and
    incoming heading (10 deg bins).  A nearer point taken because a farther one's turn did not
    fit is an alignment waypoint."""
    s = ctx.s
    pts = _resample(pts, RESAMPLE_SHIP_LENGTHS * s.length_m)
    budget = [MAX_EXPANSIONS]
    n = len(pts)
    term_xy = np.array([t.xy for t in terminals])
    n_term = len(terminals)
    failed: set[tuple[int, int | None]] = set()
    final_misses: set[tuple[int, int]] = set()
    # hull clearance of the unthinned path around each point (its centreline clearance less half beam)
    own = ctx.index.distances(shapely.points(pts)) - 0.5 * s.beam_m
    berth_xy = terminals[0].xy

    def note(xy: np.ndarray, shortfall: float, text) -> None:
        """Keep the closest miss; ``text`` builds its message only if a refusal needs it."""
        progress = -float(np.hypot(*(xy - berth_xy)))
        key = (round(progress, -1), shortfall)
        if key >= (round(ctx.miss.progress_m, -1), ctx.miss.shortfall_m):
            ctx.miss.progress_m, ctx.miss.shortfall_m, ctx.miss.text = progress, shortfall, text

    def search(i: int, yaw_in: float | None, margin_i: float, margin_name: str):
        ctx.check_time("hull-aware thinning")
        key = (i, None if yaw_in is None else int(round(math.degrees(wrap_angle(yaw_in)) / 10.0)))
        if key in failed:
            return None
        last = n - 2 if s.thin_waypoints else min(i + 1, n - 2)
        inner = np.arange(last, i, -1)  # path points ahead, farthest first (pts[-1] is a terminal)
        cand_xy = np.vstack([term_xy, pts[inner]]) if len(inner) else term_xy
        headings = _heading(pts[i], cand_xy)
        leg = np.empty(len(cand_xy))
        need = np.empty(len(cand_xy))
        leg[:n_term], need[:n_term] = _terminal_pairs_clear(ctx, np.broadcast_to(pts[i], (n_term, 2)), terminals)
        if len(inner):
            leg[n_term:] = ctx.leg_clear(pts[i], pts[inner])
            # a leg that skips path points keeps a share of their clearance (up to the cap): thinning
            # may cut corners in open water but not pull the route to the side of a narrow passage
            skipped = np.minimum.accumulate(own[i + 1:last + 1])[::-1] if last > i else np.zeros(0)
            skipped = np.minimum(skipped, own[i])
            keep = np.minimum(keep_share * skipped, s.safety_margin_m + s.thin_clearance_cap_m)
            need[n_term:] = np.maximum(keep, s.safety_margin_m)
        ok = leg >= need
        if not ok.any():
            c = int(np.argmax(leg - need))
            a_xy, b_xy, room, want = pts[i], cand_xy[c], leg[c], need[c]
            note(pts[i], room - want, lambda: _leg_text(ctx, a_xy, b_xy, room, want))
        order = np.nonzero(ok)[0]
        fits = _turns_that_fit(ctx, pts[i], yaw_in, headings[order], margin_i)
        missed = order[~fits]
        if len(missed) and -float(np.hypot(*(pts[i] - berth_xy))) >= ctx.miss.progress_m - 10.0:
            c = missed[0]  # the nearest miss, for the refusal
            tc = float(ctx.turn_clear(pts[i], yaw_in, headings[c])[0])
            args = (pts[i], yaw_in, cand_xy[c], tc, margin_i, margin_name)
            note(pts[i], tc - margin_i, lambda args=args: _turn_text(ctx, *args))
        tried_inner: list[int] = []
        farthest_ok: int | None = None
        for c in order[fits]:
            if c < n_term:
                t = terminals[c]
                if t.final_yaw is None:
                    return [(t.xy, t.kind)]
                if _final_turn_fits(ctx, t, float(headings[c])):
                    return [(t.xy, t.kind)]
                # the miss, for a refusal's message: once per terminal and degree of heading, and
                # only where it could be the closest miss (its sweep costs more than the search step)
                seen_key = (int(c), int(round(math.degrees(float(headings[c])))))
                if seen_key in final_misses or (round(-float(np.hypot(*(t.xy - berth_xy))), -1)
                                                < round(ctx.miss.progress_m, -1)):
                    continue
                final_misses.add(seen_key)
                fc = float(ctx.turn_clear(t.xy, headings[c], t.final_yaw)[0])
                args = (t.xy, float(headings[c]), None, fc, t.margin_m, t.margin_name)
                note(t.xy, fc - t.margin_m, lambda args=args, t=t: _turn_text(ctx, *args, final_yaw=t.final_yaw,
                                                                              what=f"{t.kind} point"))
                continue
            j = int(inner[c - n_term])
            if farthest_ok is None:
                farthest_ok = j
            elif len(tried_inner) >= BRANCHES or j - i > (farthest_ok - i) / (2 ** len(tried_inner)):
                continue  # after the farthest, only ones about half and a quarter as far
            if budget[0] <= 0 or ctx.expansions_left <= 0:
                break
            budget[0] -= 1
            ctx.expansions_left -= 1
            tried_inner.append(j)
            rest = search(j, float(headings[c]), s.safety_margin_m, "safety_margin_m")
            if rest is not None:
                kind = "voronoi" if j == farthest_ok else "alignment"
                return [(pts[j], kind), *rest]
        failed.add(key)
        return None

    chain = search(0, from_yaw, from_margin, "berth_margin_m")
    if chain is None:
        return None
    return [pts[0], *[p for p, _ in chain]], ["start", *[k for _, k in chain]]


def _merge_collinear(ctx: _Context, points: list, kinds: list) -> tuple[list, list]:
    """Drop inner waypoints where the route goes straight on (under 1 deg), when the merged leg
    keeps the safety margin: the same water, fewer places to slow down for."""
    pts, ks = list(points), list(kinds)
    k = 1
    while k < len(pts) - 1:
        if ks[k] in ("voronoi", "alignment"):
            a, b = _heading(pts[k - 1], pts[k])[0], _heading(pts[k], pts[k + 1])[0]
            if abs(wrap_angle(float(b - a))) < math.radians(1.0) and \
                    float(ctx.leg_clear(pts[k - 1], pts[k + 1])[0]) >= ctx.s.safety_margin_m:
                del pts[k], ks[k]
                continue
        k += 1
    return pts, ks


def _leg_text(ctx: _Context, a: np.ndarray, b: np.ndarray, clear: float, need: float) -> str:
    area = leg_sweeps(ctx.hull, a, b, _heading(a, b))[0]
    s = ctx.s
    if abs(need - s.berth_margin_m) < 1e-9:
        why = "berth_margin_m: within slow_zone_m of the berth"
    elif abs(need - s.safety_margin_m) < 1e-9:
        why = "safety_margin_m"
    else:
        why = "safety_margin_m, and thin_keep_clearance_share of the clearance of the path it shortens"
    return (f"the leg from {describe(a)} to {describe(b)} leaves the hull {clear:.1f} m from {ctx.where(area)}; "
            f"it needs {need:.1f} m ({why})")


def _turn_text(ctx: _Context, pivot: np.ndarray, yaw_in: float, to_xy: np.ndarray | None, clear: float,
               need: float, margin_name: str, final_yaw: float | None = None, what: str | None = None) -> str:
    yaw_out = float(_heading(pivot, to_xy)[0]) if to_xy is not None else float(final_yaw)
    turn = math.degrees(abs(wrap_angle(yaw_out - yaw_in)))
    parts, _ = turn_sweep_parts(ctx.hull, pivot, yaw_in, yaw_out)
    area = shapely.union_all(parts)
    onto = f"onto the leg to {describe(to_xy)}" if to_xy is not None else "onto the berth heading"
    where = what or "waypoint"
    return (f"the turn of {turn:.0f} deg at the {where} {describe(pivot)} {onto} sweeps the hull to {clear:.1f} m "
            f"from {ctx.where(area)}; it needs {need:.1f} m ({margin_name}; a full turn there needs "
            f"{ctx.hull.turn_radius_m + need:.0f} m of room around the pivot)")


def _via_turning_point(ctx: _Context, graph: _VoronoiGraph, start_xy: np.ndarray, start_yaw: float,
                       terminals: list[_Terminal], modes: tuple[_PathMode, ...] = PATH_MODES,
                       start_margin_m: float | None = None) -> tuple[list, list] | tuple[None, None]:
    """Route through an open-water point where any turn fits: start -> T (any heading) -> terminals."""
    s = ctx.s
    room = ctx.hull.turn_radius_m + s.safety_margin_m
    big = np.nonzero(graph.node_clearance >= room)[0]
    if not len(big):
        return None, None
    xy = graph.vertices[graph.nodes[big]]
    goal = np.mean([t.xy for t in terminals], axis=0)
    detour = np.hypot(*(xy - start_xy).T) + np.hypot(*(xy - goal).T)
    tried: list[np.ndarray] = []
    for c in np.argsort(detour):
        if len(tried) >= s.turning_candidates:
            break
        t = xy[c]
        if any(np.linalg.norm(t - p) < 0.5 * s.length_m for p in tried):
            continue  # candidates at least half a ship length apart
        tried.append(t)
        ctx.check_time("search for a turning point")
        pivot = _Terminal(t, None, s.safety_margin_m, "safety_margin_m", "turning")
        margin = s.berth_margin_m if start_margin_m is None else start_margin_m
        first, k1 = _plan_segment(ctx, graph, start_xy, start_yaw, margin, [pivot], modes)
        if first is None:
            continue
        second, k2 = _plan_segment(ctx, graph, t, None, s.safety_margin_m, terminals, modes)
        if second is None:
            continue
        return [*first, *second[1:]], [*k1, *k2[1:]]
    return None, None


def _refusal(ctx: _Context, graph: _VoronoiGraph) -> str:
    s = ctx.s
    if ctx.miss.text is not None:
        return (f"no route fits the hull: {ctx.miss.text()}; no alignment waypoint, other route or turning point "
                "fits either: move the start or berth, lower the margin named, change approach_distance_m "
                "(or the berth's approach)")
    return (f"berth unreachable: no route with clearance >= {s.required_clearance_m:.1f} m (half beam "
            f"{0.5 * s.beam_m:.1f} m + safety_margin_m {s.safety_margin_m:.1f} m) connects the start to the berth "
            f"approach ({graph.kept_edges} Voronoi edges are that clear)")


def _measure(ctx: _Context, pts: list[np.ndarray], start_yaw: float, berth_yaw: float,
             has_approach: bool) -> tuple[float, tuple[float, float]]:
    """Least hull-sweep clearance of the route's legs and turns (start turn included) and where."""
    p = np.array(pts)
    yaws = _heading(p[:-1], p[1:])
    legs = leg_sweeps(ctx.hull, p[:-1], p[1:], yaws)
    yaw_before = np.concatenate([[start_yaw], yaws[:-1]])
    parts, owner = turn_sweep_parts(ctx.hull, p[:-1], yaw_before, yaws)
    areas = np.concatenate([legs, parts])
    d = ctx.index.distances(areas)
    k = int(np.argmin(d))
    where = ctx.index.nearest(areas[k]).obstacle_xy
    return float(d[k]), where


def route_sweep_areas(route: Route, settings: PlannerSettings) -> list[tuple[str, shapely.Geometry, float]]:
    """(kind, area, turn in rad) of every turn and leg of a planned route, approach included,
    then the hull at the berth: for figures and for checking a plan independently."""
    hull = settings.hull
    p = route.points
    yaws = [float(v) for v in _heading(p[:-1], p[1:])]
    for i, w in enumerate(route.waypoints):
        if w.leg_yaw_rad is not None:
            yaws[i] = w.leg_yaw_rad
    out: list[tuple[str, shapely.Geometry, float]] = []
    before = route.start_yaw_rad
    for i in range(len(p) - 1):
        parts, _ = turn_sweep_parts(hull, p[i], before, yaws[i])
        out.append(("turn", shapely.union_all(parts), wrap_angle(yaws[i] - before)))
        out.append(("leg", leg_sweeps(hull, p[i], p[i + 1], np.array([yaws[i]]))[0], 0.0))
        before = yaws[i]
    out.append(("berth", hull_at(hull, p[-1][0], p[-1][1], route.waypoints[-1].yaw_rad), 0.0))
    return out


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


def _with_yaw(harbour: HarbourMap, pts: list[np.ndarray], kinds: list[str], berth: tuple[float, float, float],
              s: PlannerSettings, has_approach: bool) -> list[Waypoint]:
    """Waypoints after the start, each with its yaw; the approach point and the berth take the berth's."""
    waypoints = []
    for i in range(1, len(pts) - 1):
        into, out = pts[i] - pts[i - 1], pts[i + 1] - pts[i]
        yaw_in, yaw_out = math.atan2(into[1], into[0]), math.atan2(out[1], out[0])
        if kinds[i] in ("entry", "turning") or abs(wrap_angle(yaw_out - yaw_in)) > TANGENT_TURN_LIMIT_RAD:
            yaw = yaw_out  # turned at the pivot before the next leg
        else:
            tangent = math.atan2(into[1] + out[1], into[0] + out[0])
            yaw = tangent if s.yaw_mode == "tangent" else _bound_slope(harbour, pts[i], tangent)
        if kinds[i] == "entry":
            yaw = berth[2]
        waypoints.append(Waypoint(float(pts[i][0]), float(pts[i][1]), wrap_angle(yaw), kinds[i]))
    if has_approach:
        waypoints.append(Waypoint(float(pts[-1][0]), float(pts[-1][1]), wrap_angle(berth[2]), "approach"))
        waypoints.append(Waypoint(float(berth[0]), float(berth[1]), wrap_angle(berth[2]), "berth",
                                  leg_yaw_rad=wrap_angle(berth[2])))
    else:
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
