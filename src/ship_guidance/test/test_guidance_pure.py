"""Guidance without ROS: maps, Voronoi planning (property tests), switching, scenarios."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import LineString, Point, box
from shapely.ops import nearest_points

from gnc_testkit import CONFIG
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.hull import leg_sweeps, turn_sweep_parts
from ship_guidance.harbour_map import Origin, load_map, map_from_geojson, project_wgs84
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.scenario import load_scenario
from ship_guidance.settings import planner_settings
from ship_guidance.switcher import DockingCriterion, WaypointSwitcher, lookahead_reference, tolerance_schedule
from ship_guidance.voronoi_planner import PlanningError, Waypoint, plan_route, route_sweep_areas

FERRY_BEAM = 28.0
PARAMS = node_defaults("guidance", CONFIG / "ship_gnc.yaml")


FERRY_LENGTH = 180.0


def planner(length_m: float = 0.0, **overrides):
    """Planner settings for the ferry's beam; ``length_m`` 0: a hull one beam long (the default
    of planner_settings), 180: the ferry."""
    params = {**PARAMS, **overrides}
    return planner_settings(params, FERRY_BEAM, "test", length_m)


def geojson(features, frame="local"):
    features = json.loads(json.dumps(features))  # plain JSON lists, as a file would give
    return {"type": "FeatureCollection", "ship_gnc": {"frame": frame, "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
            "features": features}


def land(geom, name="island"):
    return {"type": "Feature", "properties": {"kind": "land", "name": name}, "geometry": shapely.geometry.mapping(geom)}


def test_south_harbour_route_threads_kustaanmiekka_with_margin():
    scenario = load_scenario(CONFIG / "scenarios" / "south_harbour.yaml")
    route = plan_route(scenario.harbour, scenario.start, scenario.berth, planner())
    required = 0.5 * FERRY_BEAM + PARAMS["safety_margin_m"]
    # the route passes between Suomenlinna and Vallisaari (the strait is at x = -40 .. 40 m)
    line = LineString([scenario.start[:2], *[(w.x_m, w.y_m) for w in route.waypoints]])
    strait = box(-40.0, -250.0, 40.0, 250.0)
    assert line.intersects(strait)
    passage = scenario.harbour.clearance(line.intersection(strait))
    print(f"\nSouth Harbour: minimum route clearance {route.min_clearance_m:.1f} m, in the Kustaanmiekka strait "
          f"{passage:.1f} m; needed {required:.1f} m (half beam {0.5 * FERRY_BEAM:.0f} m + margin)")
    assert route.min_clearance_m >= required and passage >= required
    assert route.hull_clearance_m >= PARAMS["safety_margin_m"]  # the hull's sweeps, not only the centreline
    assert [w.kind for w in route.waypoints][-2:] == ["approach", "berth"]


# --- hull-fitting routes found without the planner ----------------------------------------------
def _leg_clear(index: ObstacleIndex, s, a, b) -> float:
    yaw = math.atan2(b[1] - a[1], b[0] - a[0])
    return float(index.distances(leg_sweeps(s.hull, np.asarray(a), np.asarray(b), np.array([yaw])))[0])


def _turn_clear(index: ObstacleIndex, s, pivot, yaw_from: float, yaw_to: float) -> float:
    parts, _ = turn_sweep_parts(s.hull, np.asarray(pivot), yaw_from, yaw_to)
    return float(index.distances(parts).min())


def chain_fits(index: ObstacleIndex, chain: list[np.ndarray], start_yaw: float, berth_yaw: float, s) -> bool:
    """Whether the route start -> ... -> approach point ``chain`` fits the hull: every leg's
    sweep and every turn keep the safety margin, the start turn (at rest) the berth margin,
    and the turn at the approach point onto the berth heading the safety margin."""
    chain = [p for k, p in enumerate(chain) if k == 0 or np.hypot(*(p - chain[k - 1])) > 1e-6]
    before, margin = start_yaw, s.berth_margin_m
    for a, b in zip(chain, chain[1:]):
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        if _turn_clear(index, s, a, before, yaw) < margin or _leg_clear(index, s, a, b) < s.safety_margin_m:
            return False
        before, margin = yaw, s.safety_margin_m
    return _turn_clear(index, s, chain[-1], before, berth_yaw) >= s.safety_margin_m


def witness_route(harbour, start, berth, s) -> list | None:
    """A route that fits the hull, built without the planner, or None: start -> (a point
    ``2 * pad`` out along the away-from-land direction) -> corners of the land's bounding box
    grown by ``pad`` (full-turn radius + safety margin + 1 m, so any turn fits there and any
    leg along the ring clears by the safety margin) -> (the same escape point) -> approach
    point, sailed ahead.  Every leg and turn is checked with the hull sweeps and the planner's
    margins (the safety margin; the berth margin for the start turn and the approach leg,
    whose sweep covers the hull at the berth).  Its existence proves a route exists."""
    index = ObstacleIndex(harbour)
    heading = np.array([math.cos(berth[2]), math.sin(berth[2])])
    approach = np.asarray(berth[:2], dtype=float) - s.approach_distance_m * heading
    origin = np.asarray(start[:2], dtype=float)
    if harbour.is_on_land(*approach) or _leg_clear(index, s, approach, berth[:2]) < s.berth_margin_m:
        return None
    pad = s.hull.turn_radius_m + s.safety_margin_m + 1.0
    x0, y0, x1, y1 = harbour.land.bounds
    ring = [np.array(c) for c in ((x0 - pad, y0 - pad), (x1 + pad, y0 - pad), (x1 + pad, y1 + pad),
                                  (x0 - pad, y1 + pad))]

    def escapes(q: np.ndarray) -> list[np.ndarray]:
        p = nearest_points(harbour.land, Point(*q))[0]
        away = q - np.array([p.x, p.y])
        norm = float(np.hypot(*away))
        return [q, q + 2.0 * pad * away / norm] if norm > 1e-9 else [q]

    def fits(chain: list[np.ndarray]) -> bool:
        return chain_fits(index, chain, start[2], berth[2], s)

    walks = [[]] + [[ring[(i + step * k) % 4] for k in range(n + 1)]
                    for i, n, step in itertools.product(range(4), range(4), (1, -1))]
    for walk in walks:
        for out, into in itertools.product(escapes(origin), escapes(approach)):
            chain = [origin, out, *walk, into, approach]
            if fits(chain):
                return chain
    return None


def assert_route_fits_the_hull(harbour, route, s) -> None:
    """Measured independently of the planner's search: every leg and turn of the route and
    the berth pose keep the berth margin, every leg keeps the hull's half beam + safety margin
    of centreline clearance up to the approach point, and every turn after the start and every
    leg beyond the slow zone keep the safety margin."""
    pts = route.points
    legs = np.hypot(*np.diff(pts, axis=0).T)
    to_berth = np.concatenate([np.cumsum(legs[::-1])[::-1], [0.0]])
    for k, (kind, area, turn) in enumerate(route_sweep_areas(route, s)):
        clear = harbour.clearance(area)
        assert clear >= s.berth_margin_m - 1e-6, (kind, k, clear)
        if kind == "turn" and k > 0 and abs(turn) >= math.radians(1.0):
            assert clear >= s.safety_margin_m - 1e-6, (kind, k, clear)
        if kind == "leg" and to_berth[k // 2 + 1] > s.slow_zone_m + 1e-6:
            assert clear >= s.safety_margin_m - 1e-6, (kind, k, clear)
    for a, b in list(zip(pts, pts[1:]))[:-1]:
        assert harbour.clearance(LineString([a, b])) >= s.required_clearance_m - 1e-6


@st.composite
def island_maps(draw):
    """Random rectangular islands in a 3 km square, and a start and berth in free water."""
    islands = []
    for _ in range(draw(st.integers(1, 5))):
        x, y = draw(st.floats(-1200, 1200)), draw(st.floats(-1200, 1200))
        w, h = draw(st.floats(50, 500)), draw(st.floats(50, 500))
        islands.append(box(x, y, x + w, y + h))
    return islands


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(island_maps(), st.floats(0, 2 * math.pi))
def test_random_maps_plan_whenever_a_hull_fitting_route_exists(islands, berth_yaw):
    """Whenever a route that fits the hull exists (shown by :func:`witness_route`, built
    without the planner), the planner plans one, and it fits the hull (measured)."""
    harbour = map_from_geojson(geojson([land(g, f"i{k}") for k, g in enumerate(islands)]), "random")
    start, berth = (-1500.0, -1500.0, 0.0), (1600.0, 1600.0, berth_yaw)
    s = planner(approach_distance_m=100.0)
    union = harbour.land  # as loaded (on the map grid): raw denormal corners upset GEOS
    assume(union.distance(Point(berth[:2])) >= 150 and union.distance(Point(start[:2])) >= 150)
    assume(witness_route(harbour, start, berth, s) is not None)  # a route exists: no refusal is right
    route = plan_route(harbour, start, berth, s)
    assert_route_fits_the_hull(harbour, route, s)
    pts = [start[:2], *[(w.x_m, w.y_m) for w in route.waypoints]]
    assert harbour.clearance(LineString([pts[-2], pts[-1]])) >= s.berth_clearance_m - 1e-6
    assert pts[-1] == berth[:2]  # connected from start to berth
    remaining = [sum(math.dist(p, q) for p, q in zip(pts[i:], pts[i + 1:])) for i in range(len(pts))]
    assert all(a > b for a, b in zip(remaining, remaining[1:]))  # every waypoint makes progress


@pytest.mark.parametrize("thin", [True, False])
@pytest.mark.parametrize("berth_yaw", [1.4, 1.5, 1.6])
def test_single_island_near_the_straight_line_plans(thin, berth_yaw):
    """Regression (found by the property test): one 50 m island at (124, 0), start (-1500,
    -1500), berth (1600, 1600) at yaw 1.5 rad was refused ("the leg from (-1360, -1360) to
    (1593, 1500) leaves the hull 5.7 m from the obstacle"): the straight link from the start
    to the approach point passes the island with the berth clearance (half beam + berth
    margin) but not the safety margin, the path was only that link, and so was every retry."""
    harbour = map_from_geojson(geojson([land(box(124, 0, 174, 50))]), "one island")
    start, berth = (-1500.0, -1500.0, 0.0), (1600.0, 1600.0, berth_yaw)
    s = planner(approach_distance_m=100.0, thin_waypoints=thin)
    assert witness_route(harbour, start, berth, s) is not None
    route = plan_route(harbour, start, berth, s)
    assert_route_fits_the_hull(harbour, route, s)
    assert route.hull_clearance_m >= s.safety_margin_m
    assert (route.waypoints[-1].x_m, route.waypoints[-1].y_m) == berth[:2]


def test_start_off_a_lagoon_wall_links_to_the_water_beyond_its_nearest_vertices():
    """Found by a stress run: the start lies 41 m off the wall of a lagoon whose 178 m gap
    leads to the berth; its 12 nearest Voronoi vertices all lie inside the lagoon, behind the
    wall, and were the only ones tried, so the planner said "berth unreachable".  A route
    through the gap on its axis fits (checked here without the planner)."""
    half, wall, gap, gx = 388.0, 62.0, 178.0, 140.0
    ring = box(-half - wall, -half - wall, half + wall, half + wall).difference(box(-half, -half, half, half))
    ring = ring.difference(box(gx - 0.5 * gap, -half - wall - 1.0, gx + 0.5 * gap, -half + 1.0))
    harbour = map_from_geojson(geojson([land(ring, "lagoon")]), "lagoon")
    s = planner(approach_distance_m=100.0)
    start, berth = (-250.3, -491.1, 1.12), (323.7, 17.0, -0.147)
    approach = np.array(berth[:2]) - 100.0 * np.array([math.cos(berth[2]), math.sin(berth[2])])
    room = s.hull.turn_radius_m + s.safety_margin_m + 1.0
    through_the_gap = [np.array(start[:2]), np.array([gx, -half - wall - room]), np.array([gx, -half + room]),
                       approach]
    assert chain_fits(ObstacleIndex(harbour), through_the_gap, start[2], berth[2], s)
    assert harbour.clearance(Point(*start[:2])) < 50.0  # close to the wall, as found
    route = plan_route(harbour, start, berth, s)
    assert_route_fits_the_hull(harbour, route, s)
    assert LineString(route.points).intersects(box(gx - 0.5 * gap, -half - wall, gx + 0.5 * gap, -half))


def _off_box(rect, side: int, along: float, distance: float) -> np.ndarray:
    """The point ``distance`` out from side ``side`` (0 south, 1 east, 2 north, 3 west) of
    ``rect``, at fraction ``along`` of that side: exactly ``distance`` from the rectangle."""
    x0, y0, x1, y1 = rect.bounds
    foot = [(x0 + along * (x1 - x0), y0), (x1, y0 + along * (y1 - y0)), (x0 + along * (x1 - x0), y1),
            (x0, y0 + along * (y1 - y0))][side]
    normal = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)][side]
    return np.array(foot) + distance * np.array(normal)


@st.composite
def single_island_scenes(draw):
    """One rectangular island in open water; the approach point and the start each at least
    the full-turn room (+ 1 m) off it, at random sides, distances and headings, the berth on
    a random heading from the approach point.  Half the time the island is moved so that a
    corner lies a few tens of metres beside the straight line from the start to the approach
    point (where the false refusals were)."""
    hull_length = draw(st.sampled_from([0.0, FERRY_LENGTH]))
    s = planner(hull_length, approach_distance_m=100.0 if hull_length == 0.0 else 360.0)
    pad = s.hull.turn_radius_m + s.safety_margin_m + 1.0
    w, h = draw(st.floats(30, 600)), draw(st.floats(30, 600))
    rect = box(-0.5 * w, -0.5 * h, 0.5 * w, 0.5 * h)
    approach = _off_box(rect, draw(st.integers(0, 3)), draw(st.floats(0, 1)), draw(st.floats(pad, pad + 800)))
    origin = _off_box(rect, draw(st.integers(0, 3)), draw(st.floats(0, 1)), draw(st.floats(pad, pad + 2500)))
    apart = float(np.hypot(*(approach - origin)))
    if draw(st.booleans()) and apart > 1.0:  # the island's corner beside the straight line start -> approach
        d = (approach - origin) / apart
        side = draw(st.sampled_from([-1.0, 1.0]))
        normal = side * np.array([-d[1], d[0]])
        beside = origin + draw(st.floats(0.2, 0.8)) * (approach - origin) + draw(st.floats(5, 80)) * normal
        corner = np.array([(-0.5 * w if normal[0] > 0 else 0.5 * w), (-0.5 * h if normal[1] > 0 else 0.5 * h)])
        rect = affinity.translate(rect, *(beside - corner))  # the rest of it away from the line
    yaw = draw(st.floats(-math.pi, math.pi))
    berth_xy = approach + s.approach_distance_m * np.array([math.cos(yaw), math.sin(yaw)])
    start = (float(origin[0]), float(origin[1]), draw(st.floats(-math.pi, math.pi)))
    return rect, start, (float(berth_xy[0]), float(berth_xy[1]), yaw), s


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(single_island_scenes())
def test_single_island_in_open_water_always_plans(scene):
    """One convex island in open water, start and approach point with room for any turn off
    it, the approach leg clear: a route exists (turn at the start, sail straight away from the
    island, round it far out, in along the outward line to the approach point, turn there);
    :func:`witness_route` builds it.  The planner must plan, hull-clear, for any berth heading."""
    rect, start, berth, s = scene
    harbour = map_from_geojson(geojson([land(rect)]), "one island")
    pad = s.hull.turn_radius_m + s.safety_margin_m + 1.0
    approach = np.asarray(berth[:2]) - s.approach_distance_m * np.array([math.cos(berth[2]), math.sin(berth[2])])
    assume(harbour.land.distance(Point(*approach)) >= pad and harbour.land.distance(Point(*start[:2])) >= pad)
    index = ObstacleIndex(harbour)
    assume(_leg_clear(index, s, approach, berth[:2]) >= s.berth_margin_m)  # the berth's own approach is free
    assert witness_route(harbour, start, berth, s) is not None  # the construction's claim, checked
    route = plan_route(harbour, start, berth, s)
    assert_route_fits_the_hull(harbour, route, s)
    assert (route.waypoints[-1].x_m, route.waypoints[-1].y_m) == pytest.approx(berth[:2])


def test_vertices_a_denormal_apart_do_not_break_the_clearance():
    """Found by the property test: an island corner at y = 5e-324 next to one at 0 made
    GEOS's distance divide by zero; maps are snapped to a millimetre grid when loaded."""
    import warnings

    islands = [shapely.Polygon([(50, 5e-324), (50, 50), (0, 50), (0, 5e-324)]), box(0, 0, 50, 50)]
    harbour = map_from_geojson(geojson([land(g, f"i{k}") for k, g in enumerate(islands)]), "denormal")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        route = plan_route(harbour, (-1500.0, -1500.0, 0.0), (1600.0, 1600.0, 0.0), planner(approach_distance_m=100.0))
    assert route.min_clearance_m >= planner().required_clearance_m


def test_enclosed_berth_is_reported_unreachable():
    ring = box(-300, -300, 300, 300).difference(box(-200, -200, 200, 200))
    harbour = map_from_geojson(geojson([land(ring, "lagoon wall")]), "enclosed")
    with pytest.raises(PlanningError, match="unreachable"):
        plan_route(harbour, (-1000.0, 0.0, 0.0), (0.0, 0.0, 0.0), planner(approach_distance_m=50.0))


def test_start_on_land_and_berth_in_the_hull_margin_are_refused():
    harbour = map_from_geojson(geojson([land(box(0, 0, 100, 100))]), "one island")
    with pytest.raises(PlanningError, match="start .* is on land"):
        plan_route(harbour, (50.0, 50.0, 0.0), (500.0, 500.0, 0.0), planner())
    with pytest.raises(PlanningError, match="berth .* less than"):
        plan_route(harbour, (-500.0, -500.0, 0.0), (110.0, 50.0, 0.0), planner(approach_distance_m=0.0))


@pytest.mark.parametrize(("mutate", "needle"), [
    (lambda d: d.update(features=[]), "empty"),
    (lambda d: d["ship_gnc"].pop("frame"), "ship_gnc.frame"),
    (lambda d: d["features"][0]["geometry"]["coordinates"][0].pop(), "not closed"),
    (lambda d: d["features"][0]["geometry"].update(coordinates=[[[0, 0], [100, 100], [100, 0], [0, 100], [0, 0]]]),
     "Self-intersection"),
    (lambda d: d["features"][0]["geometry"].update(type="Circle"), "unsupported geometry"),
])
def test_bad_maps_are_refused_naming_the_feature(tmp_path, mutate, needle):
    doc = geojson([land(box(0, 0, 100, 100), "Test Island")])
    mutate(doc)
    path = tmp_path / "bad.geojson"
    path.write_text(json.dumps(doc))
    with pytest.raises(ConfigError) as info:
        load_map(path)
    assert needle in str(info.value)
    if "features[" in info.value.key:
        assert "Test Island" in info.value.key


def test_wgs84_map_projects_to_metres_and_osm_style_land_tags_load():
    ring = [[25.0, 60.0], [25.01, 60.0], [25.01, 60.005], [25.0, 60.005], [25.0, 60.0]]
    doc = geojson([{"type": "Feature", "properties": {"natural": "coastline", "name": "Osm Land"},
                    "geometry": {"type": "Polygon", "coordinates": [ring]}},
                   {"type": "Feature", "properties": {"highway": "road"},
                    "geometry": {"type": "LineString", "coordinates": [[25.0, 60.0], [25.1, 60.1]]}}], frame="wgs84")
    harbour = map_from_geojson(doc, "osm", land_property="natural", land_values=("coastline",), ignore=("highway",))
    x0, y0, x1, y1 = harbour.land.bounds
    assert abs(x0) < 1e-6 and abs(y0) < 1e-6
    assert x1 == pytest.approx(0.01 * math.pi / 180 * 6394209 * math.cos(math.radians(60.0)), rel=1e-3)
    assert y1 == pytest.approx(0.005 * math.pi / 180 * 6383.6e3, rel=2e-3)
    assert project_wgs84(25.0, 60.0, Origin(60.0, 25.0)) == (0.0, 0.0)


def switcher(waypoints, position_tol, yaw_tol=math.pi):
    docking = DockingCriterion(5.0, math.radians(5.0), 0.2, 30.0)
    n = len(waypoints) - 1
    return WaypointSwitcher(waypoints, (0.0, 0.0), [position_tol] * n, [yaw_tol] * n, docking)


def test_switcher_advances_one_waypoint_at_a_time_and_docks_after_the_hold():
    wps = [Waypoint(100.0, 0.0, 0.0, "voronoi"), Waypoint(200.0, 0.0, 0.0, "approach"),
           Waypoint(300.0, 0.0, 0.0, "berth")]
    sw = switcher(wps, 10.0)
    assert sw.update(0.0, 50.0, 0.0, 0.0, 1.0).active_index == 0
    assert sw.update(10.0, 95.0, 0.0, 0.0, 1.0).switched and sw.active == 1
    sw.update(20.0, 199.0, 0.0, 0.0, 1.0)
    assert sw.active == 2
    assert not sw.update(30.0, 298.0, 0.0, 0.0, 0.1).docked  # within 5 m, slow, but not yet held
    assert sw.update(60.0, 298.5, 0.0, 0.0, 0.1).docked
    assert sw.switches == 2


def test_large_tolerance_does_not_take_the_next_waypoint_as_reached():
    """Thesis ch. 5: with a tolerance larger than the spacing, the neighbour's area already
    contains the ship when it switches; it must not be skipped on the spot."""
    wps = [Waypoint(20.0, 0.0, 0.0, "voronoi"), Waypoint(40.0, 0.0, 0.0, "voronoi"),
           Waypoint(60.0, 0.0, 0.0, "berth")]
    sw = switcher(wps, 50.0)
    sw.update(0.0, 19.0, 0.0, 0.0, 1.0)
    assert sw.active == 1
    for t in range(1, 5):  # the ship stays where it is: it is still nearer the previous waypoint
        sw.update(float(t), 19.0, 0.0, 0.0, 1.0)
    assert sw.active == 1
    sw.update(10.0, 31.0, 0.0, 0.0, 1.0)  # once past the midpoint it counts
    assert sw.active == 2


def test_a_ship_lined_up_on_the_next_leg_past_the_waypoint_has_reached_it():
    """A corner (east, then north-east): a ship at rest 5.6 m past it on the next leg's line,
    on that leg's heading, is outside the 5 m area but already on the next leg, and switches
    (before, it sat there until the time limit: the reference restarted at the clamped leg
    end every step).  Off the line, before the corner, or off the heading it does not."""
    ne = math.radians(45.0)
    wps = [Waypoint(100.0, 0.0, ne, "entry"), Waypoint(200.0, 100.0, ne, "approach"),
           Waypoint(300.0, 200.0, ne, "berth")]
    past = (100.0 + 5.6 * math.cos(ne), 5.6 * math.sin(ne))
    side = (past[0] + 6.0 * math.cos(ne + math.pi / 2), past[1] + 6.0 * math.sin(ne + math.pi / 2))
    before = (100.0 - 5.6 * math.cos(ne), -5.6 * math.sin(ne))  # on the next leg's line, short of the corner
    for (x, y), yaw, switches in [(side, ne, False), (before, ne, False), (past, ne + math.radians(4.0), False),
                                  (past, ne, True)]:
        sw = switcher(wps, 5.0, yaw_tol=math.radians(3.0))
        assert math.hypot(x - 100.0, y) > 5.0  # outside the area itself every time
        assert sw.update(0.0, x, y, yaw, 0.0).switched is switches, ((x, y), yaw)
    assert sw.active == 1


def test_yaw_tolerance_is_part_of_the_convex_area():
    wps = [Waypoint(100.0, 0.0, 0.0, "voronoi"), Waypoint(300.0, 0.0, 0.0, "berth")]
    sw = switcher(wps, 10.0, yaw_tol=math.radians(10.0))
    sw.update(0.0, 100.0, 0.0, math.radians(30.0), 1.0)
    assert sw.active == 0
    sw.update(1.0, 100.0, 0.0, math.radians(5.0), 1.0)
    assert sw.active == 1


def test_tolerance_schedule_shrinks_towards_the_berth():
    schedule = tolerance_schedule([35.0, 30.0, 25.0, 20.0], 7)
    assert schedule[0] == 35.0 and schedule[-1] == 20.0
    assert all(a >= b for a, b in zip(schedule, schedule[1:]))


def test_lookahead_reference_stays_on_the_leg_and_ends_at_the_waypoint():
    wp = Waypoint(1000.0, 0.0, 1.0, "voronoi")
    x, y, yaw = lookahead_reference((0.0, 0.0), wp, 100.0, 30.0, 200.0)
    assert (x, y, yaw) == (300.0, 0.0, 0.0)
    assert lookahead_reference((0.0, 0.0), wp, 900.0, 0.0, 200.0) == (1000.0, 0.0, 1.0)


def test_scenario_headings_are_nautical_and_bad_keys_are_named(tmp_path):
    scenario = load_scenario(CONFIG / "scenarios" / "open_water_step.yaml")
    assert scenario.berth[2] == pytest.approx(math.radians(40.0))  # nautical 50 deg = ROS yaw 40 deg
    text = (CONFIG / "scenarios" / "open_water_step.yaml").read_text()
    text = text.replace("../maps/open_water.geojson", str(CONFIG / "maps" / "open_water.geojson"))
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("heading_nautical_deg: 50.0", "yaw_deg: 50.0"))
    with pytest.raises(ConfigError, match="nautical"):
        load_scenario(bad)
    bad.write_text(text.replace("vessel: ropax_ferry", "vessel: ropax_ferry\n  tide: high"))
    with pytest.raises(ConfigError, match="scenario.tide"):
        load_scenario(bad)
    bad.write_text(text.replace("open_water.geojson", "nowhere.geojson"))
    with pytest.raises(ConfigError, match="does not exist"):
        load_scenario(bad)
