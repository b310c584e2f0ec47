"""Guidance without ROS: maps, Voronoi planning (property tests), switching, scenarios."""

from __future__ import annotations

import json
import math

import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from conftest import CONFIG
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_guidance.harbour_map import Origin, load_map, map_from_geojson, project_wgs84
from ship_guidance.scenario import load_scenario
from ship_guidance.settings import planner_settings
from ship_guidance.switcher import DockingCriterion, WaypointSwitcher, lookahead_reference, tolerance_schedule
from ship_guidance.voronoi_planner import PlanningError, Waypoint, plan_route

FERRY_BEAM = 28.0
PARAMS = node_defaults("guidance", CONFIG / "ship_gnc.yaml")


def planner(**overrides):
    params = {**PARAMS, **overrides}
    return planner_settings(params, FERRY_BEAM, "test")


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


@st.composite
def island_maps(draw):
    """Random rectangular islands in a 3 km square, and a start and berth in free water."""
    islands = []
    for _ in range(draw(st.integers(1, 5))):
        x, y = draw(st.floats(-1200, 1200)), draw(st.floats(-1200, 1200))
        w, h = draw(st.floats(50, 500)), draw(st.floats(50, 500))
        islands.append(box(x, y, x + w, y + h))
    return islands


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(island_maps(), st.floats(0, 2 * math.pi))
def test_random_maps_route_keeps_the_clearance_and_makes_progress(islands, berth_yaw):
    harbour = map_from_geojson(geojson([land(g, f"i{k}") for k, g in enumerate(islands)]), "random")
    start, berth = (-1500.0, -1500.0, 0.0), (1600.0, 1600.0, berth_yaw)
    s = planner(approach_distance_m=100.0)
    union = harbour.land  # as loaded (on the map grid): raw denormal corners upset GEOS
    assume(union.distance(Point(berth[:2])) >= 150 and union.distance(Point(start[:2])) >= 150)
    try:
        route = plan_route(harbour, start, berth, s)
    except PlanningError as exc:
        # a refusal names its cause and place: unreachable, a pose too close to an obstacle, or
        # the leg or turn the hull does not fit (with its room and need).  The last can be a false
        # refusal: hypothesis found one island of 50 m x 50 m at (124, 0) with the berth yaw 1.5 rad
        # refused though a route around it exists (known planner limit, see the README).
        msg = str(exc)
        assert "unreachable" in msg or "from an obstacle" in msg or (
            "no route fits the hull" in msg and "from the obstacle at (" in msg and "it needs" in msg)
        return
    pts = [start[:2], *[(w.x_m, w.y_m) for w in route.waypoints]]
    for a, b in list(zip(pts, pts[1:]))[:-1]:  # every leg up to the approach point
        assert harbour.clearance(LineString([a, b])) >= s.required_clearance_m - 1e-6  # measured, not assumed
    assert harbour.clearance(LineString([pts[-2], pts[-1]])) >= s.berth_clearance_m - 1e-6
    assert pts[-1] == berth[:2]  # connected from start to berth
    remaining = [sum(math.dist(p, q) for p, q in zip(pts[i:], pts[i + 1:])) for i in range(len(pts))]
    assert all(a > b for a, b in zip(remaining, remaining[1:]))  # every waypoint makes progress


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
    harbour = map_from_geojson(doc, "osm", land_property="natural", land_values=("coastline",))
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
