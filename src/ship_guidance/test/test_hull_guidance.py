"""Hull-aware planning, speed schedule and generated harbours (issue 8), without ROS."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon, box

from gnc_testkit import CONFIG
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.hull import HullShape, hull_at, leg_sweeps, turn_sweep_parts
from ship_guidance.harbour_generator import HullSpec, generate
from ship_guidance.harbour_map import map_from_geojson
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.mission import build_mission
from ship_guidance.settings import guidance_settings, planner_settings
from ship_guidance.speed_schedule import SpeedSchedule, SpeedScheduleSettings
from ship_guidance.switcher import lookahead_reference
from ship_guidance.voronoi_planner import PlanningError, Waypoint, plan_route, route_sweep_areas

L, B = 180.0, 28.0
PARAMS = node_defaults("guidance", CONFIG / "ship_gnc.yaml")
HULL = HullShape(L, B)


def ferry(**overrides):
    return planner_settings({**PARAMS, **overrides}, B, "test", L)


def geojson(land=(), quays=()):
    feats = [{"type": "Feature", "properties": {"kind": "land", "name": f"land {k}"},
              "geometry": shapely.geometry.mapping(g)} for k, g in enumerate(land)]
    feats += [{"type": "Feature", "properties": {"kind": "quay", "name": f"quay {k}"},
               "geometry": shapely.geometry.mapping(q)} for k, q in enumerate(quays)]
    return json.loads(json.dumps({"type": "FeatureCollection",
                                  "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
                                  "features": feats}))


def assert_hull_clear(harbour, route, s):
    """Measured here, independently of the planner: every leg and turn of the route (the
    approach leg and the berth pose too) keeps the berth margin; every turn after the start
    and every leg farther from the berth than the slow zone keeps the safety margin."""
    areas = route_sweep_areas(route, s)
    pts = route.points
    legs = np.hypot(*np.diff(pts, axis=0).T)
    to_berth = np.concatenate([np.cumsum(legs[::-1])[::-1], [0.0]])  # from each point, along the route
    for k, (kind, area, turn) in enumerate(areas):
        clear = harbour.clearance(area)
        assert clear >= s.berth_margin_m - 1e-6, (kind, k, clear)
        point = k // 2  # turn at point i, then the leg from point i
        if kind == "turn" and k > 0 and abs(turn) >= math.radians(1.0):
            assert clear >= s.safety_margin_m - 1e-6, (kind, k, clear, math.degrees(turn))
        if kind == "leg" and to_berth[point + 1] > s.slow_zone_m + 1e-6:
            assert clear >= s.safety_margin_m - 1e-6, (kind, k, clear)


# --- the swept areas --------------------------------------------------------------------------
def test_leg_sweep_covers_every_pose_along_the_leg_and_no_more():
    a, b, yaw = np.array([10.0, -5.0]), np.array([310.0, 95.0]), 0.3
    area = leg_sweeps(HULL, a, b, np.array([yaw]))[0]
    poses = [hull_at(HULL, *(a + t * (b - a)), yaw) for t in np.linspace(0, 1, 51)]
    union = shapely.union_all(poses)
    assert area.buffer(1e-6).covers(union)
    assert area.area <= union.area * 1.01  # the convex hull of the end poses: the same area


@pytest.mark.parametrize("turn_deg", [5.0, 51.0, 120.0, 180.0, -180.0, -90.0])
def test_turn_sweep_covers_the_rotating_hull_within_a_few_percent(turn_deg):
    pivot, start = np.array([100.0, 200.0]), 0.7
    parts, owner = turn_sweep_parts(HULL, pivot, start, start + math.radians(turn_deg))
    area = shapely.union_all(parts)
    poses = shapely.union_all([hull_at(HULL, *pivot, start + a)
                               for a in np.linspace(0.0, math.radians(turn_deg), 400)])
    assert area.buffer(1e-6).covers(poses)  # conservative: the arcs lie inside the parts
    assert area.hausdorff_distance(poses) <= 0.012 * L  # ... by at most ~2 m for the ferry
    assert (owner == 0).all()


# --- berths the old planner refused ----------------------------------------------------------
def wall_harbour(offset_m):
    """A 1500 m wall along y = 0 (land to the north) with a quay on its face; open sea south."""
    wall = box(-750.0, 0.0, 750.0, 60.0)
    quay = LineString([(-750.0, 0.0), (750.0, 0.0)])
    return map_from_geojson(geojson([wall], [quay]), "wall"), -offset_m


@pytest.mark.parametrize("start_yaw", [0.0, math.pi])
def test_berth_alongside_a_wall_plans_either_way_round(start_yaw):
    """Issue 8: an approach point a few metres off a wall was never linked ('berth unreachable')
    and a 180 deg turn onto the berth heading was refused; now the ship runs in along the wall."""
    s = ferry()
    harbour, y = wall_harbour(0.5 * B + s.berth_margin_m + 4.0)
    berth = (-500.0, y, 0.0)  # heading east along the wall, 250 m from its west end
    start = (1500.0, -1200.0, start_yaw)  # east of the berth: it sails west, turns round, runs in east
    route = plan_route(harbour, start, berth, s)
    assert [w.kind for w in route.waypoints][-2:] == ["approach", "berth"]
    approach = route.waypoints[-2]
    assert approach.x_m == pytest.approx(berth[0] - s.approach_distance_m) and approach.y_m == pytest.approx(y)
    assert_hull_clear(harbour, route, s)
    # the last turn before the berth line happens where any turn fits, not beside the wall
    assert route.approach_hull_clearance_m >= s.berth_margin_m


def test_berth_at_the_end_of_a_tight_basin():
    s = ferry()
    width = B + 2.0 * (s.safety_margin_m + 6.0)  # 64 m: 2.3 beams
    shore = box(-2000.0, 0.0, 2000.0, 1500.0).difference(box(-0.5 * width, -1.0, 0.5 * width, 500.0))
    harbour = map_from_geojson(geojson([shore]), "basin")
    berth = (0.0, 500.0 - 0.5 * L - s.berth_margin_m - 3.0, math.pi / 2)
    route = plan_route(harbour, (-900.0, -1500.0, 0.0), berth, s)
    assert_hull_clear(harbour, route, s)
    # the ship lines up outside the mouth: no waypoint inside the basin but the approach point
    inside = [w.kind for w in route.waypoints if w.y_m > 0.0]
    assert set(inside) <= {"approach", "berth"}


def test_astern_approach_puts_the_approach_point_ahead_of_the_berth():
    s = ferry(approach="astern", approach_distance_m=600.0)
    shore = box(-2000.0, 0.0, 2000.0, 1500.0).difference(box(-40.0, -1.0, 40.0, 400.0))
    harbour = map_from_geojson(geojson([shore]), "basin")
    berth = (0.0, 300.0, -math.pi / 2)  # bow out, stern to the basin end
    route = plan_route(harbour, (500.0, -1500.0, math.pi / 2), berth, s)
    approach, last = route.waypoints[-2], route.waypoints[-1]
    assert (approach.x_m, approach.y_m) == pytest.approx((0.0, -300.0))  # 600 m ahead, outside the mouth
    assert last.leg_yaw_rad == pytest.approx(-math.pi / 2)  # the last leg keeps the berth heading: stern first
    assert_hull_clear(harbour, route, s)
    # the lookahead reference on that leg keeps the berth heading though it moves towards +y
    x, y, yaw = lookahead_reference((approach.x_m, approach.y_m), last, 0.0, -200.0, 80.0)
    assert y > -200.0 and yaw == pytest.approx(-math.pi / 2)


# --- refusals that name the place ------------------------------------------------------------
@pytest.mark.slow
def test_a_turn_without_room_is_refused_naming_turn_place_room_need_and_parameter():
    """A dead-end channel too narrow to turn in, with the berth heading out of it: arriving
    bow first the ship would have to turn 180 deg inside."""
    s = ferry()
    width = B + 2.0 * (s.safety_margin_m + 4.0)
    shore = box(-2000.0, 0.0, 2000.0, 2000.0).difference(box(-0.5 * width, -1.0, 0.5 * width, 1500.0))
    harbour = map_from_geojson(geojson([shore]), "dead end")
    with pytest.raises(PlanningError) as info:
        plan_route(harbour, (0.0, -1200.0, math.pi / 2), (0.0, 700.0, -math.pi / 2), s)
    text = str(info.value)
    print(f"\n{text}")
    assert "turn of" in text and "deg at the" in text  # which turn, where
    assert "m from the obstacle at" in text and "needs" in text  # room and need
    assert "margin_m" in text  # the parameter


def test_berth_approach_leg_into_land_names_the_leg_and_the_parameter():
    s = ferry(approach_distance_m=300.0)
    rock = box(-30.0, -400.0, 30.0, -350.0)  # on the approach line, between approach point and berth
    harbour = map_from_geojson(geojson([box(-750.0, 0.0, 750.0, 60.0), rock]), "rock")
    with pytest.raises(PlanningError, match="approach leg .* needs 4.0 m .*approach_distance_m"):
        plan_route(harbour, (0.0, -1500.0, 0.0), (0.0, -150.0, math.pi / 2), s)


def test_planning_time_budget_is_a_named_refusal():
    scenario_harbour, _ = wall_harbour(30.0)
    with pytest.raises(PlanningError, match="planning_time_budget_s"):
        plan_route(scenario_harbour, (1500.0, -1200.0, math.pi), (-500.0, -30.0, 0.0),
                   ferry(planning_time_budget_s=1e-4))


def test_the_planning_budget_is_the_planners_cpu_time_not_the_wall_clock(monkeypatch):
    """A loaded machine keeps the planner off its core for seconds (a 2 s dead-end refusal
    took 3 to 8.5 s of wall time under load, past the 5 s budget): the same work must give
    the same route or refusal.  Here the wall clock jumps a minute at every reading."""
    import itertools
    import time

    harbour, y = wall_harbour(30.0)
    start, berth = (1500.0, -1200.0, math.pi), (-500.0, y, 0.0)
    idle = plan_route(harbour, start, berth, ferry())
    readings = itertools.count(0.0, 60.0)
    monkeypatch.setattr(time, "perf_counter", lambda: next(readings))
    monkeypatch.setattr(time, "monotonic", lambda: next(readings))
    held_off = plan_route(harbour, start, berth, ferry())
    assert held_off.waypoints == idle.waypoints
    assert held_off.planning_time_s >= 60.0  # the jumping clock was read; the budget did not use it


def test_route_length_includes_the_first_leg():
    harbour, y = wall_harbour(30.0)
    start = (1500.0, -1200.0, math.pi)
    route = plan_route(harbour, start, (-500.0, y, 0.0), ferry())
    pts = [start[:2], *[(w.x_m, w.y_m) for w in route.waypoints]]
    assert route.length_m == pytest.approx(sum(math.dist(a, b) for a, b in zip(pts, pts[1:])))
    assert route.length_m > math.dist(start[:2], (route.waypoints[0].x_m, route.waypoints[0].y_m))


# --- speed schedule --------------------------------------------------------------------------
def test_speed_schedule_profile_braking_and_zones():
    cfg = SpeedScheduleSettings()
    pts = np.array([(0.0, 0.0), (3000.0, 0.0), (3000.0, 1000.0)])
    zone = (box(1000.0, -100.0, 1500.0, 100.0), 1.2)
    sch = SpeedSchedule(pts, cfg, L, [zone])
    total = 4000.0
    assert sch.total_m == pytest.approx(total)
    assert sch.limit_at(100.0) == pytest.approx(cfg.cruise_mps)
    assert sch.limit_at(1250.0) <= 1.2 + 1e-9  # inside the zone
    assert sch.limit_at(total - 3 * L + 1.0) <= cfg.near_berth_mps + 1e-9
    assert sch.limit_at(total - 49.0) <= cfg.final_mps + 1e-9
    assert sch.limit_at(total) <= cfg.arrival_mps + 1e-9
    # reachable: between grid points the limit never falls faster than the braking deceleration allows
    v2 = sch.limit ** 2
    assert np.all(v2[:-1] - v2[1:] <= 2 * cfg.deceleration_mps2 * np.diff(sch.s_grid) + 1e-9)
    # it slows down before the zone, not in it
    assert sch.limit_at(990.0) < cfg.cruise_mps
    # the limit ahead (contract 4) is never above the limit here
    assert all(sch.preview_limit(s) <= sch.limit_at(s) + 1e-12 for s in np.linspace(0, total, 97))
    assert sch.time_needed_s() > total / cfg.cruise_mps
    assert sch.sway_limit(0.2) == 0.2 and sch.sway_limit(5.0) == cfg.sway_max_mps


def test_speed_limited_lookahead_is_closer_at_lower_limits():
    wp = Waypoint(1000.0, 0.0, 0.0, "voronoi")
    far = lookahead_reference((0.0, 0.0), wp, 100.0, 0.0, 80.0, speed_limit_mps=2.5, lead_s=30.0)
    slow = lookahead_reference((0.0, 0.0), wp, 100.0, 0.0, 80.0, speed_limit_mps=0.3, lead_s=30.0)
    assert far[0] == pytest.approx(175.0) and slow[0] == pytest.approx(109.0)  # min(80, 2.5 * 30), 0.3 * 30


@pytest.mark.slow
def test_south_harbour_mission_schedule_zone_and_time_limit(tmp_path):
    mission = build_mission({**PARAMS, "scenario": str(CONFIG / "scenarios" / "south_harbour.yaml")}, "test")
    sch = mission.speed_schedule
    assert sch.total_m == pytest.approx(mission.route.length_m)
    # the harbour speed zone of the map (1.5 m/s north of y = 800) lowers the schedule there
    inside = [s for s, (x, y) in zip(sch.s_grid, sch.position(sch.s_grid)) if y > 820.0]
    assert inside and max(sch.limit_at(s) for s in inside) <= 1.5 + 1e-9
    assert mission.route.hull_clearance_m >= PARAMS["safety_margin_m"]
    # a given time limit shorter than the schedule needs is a warning; none given: derived
    text = (CONFIG / "scenarios" / "south_harbour.yaml").read_text().replace(
        "../maps/", str(CONFIG / "maps") + "/")
    short = tmp_path / "short.yaml"
    short.write_text(text.replace("time_s: 6000.0", "time_s: 600.0"))
    m = build_mission({**PARAMS, "scenario": str(short)}, "test")
    assert m.time_limit_s == 600.0 and any("shorter" in w and "limits.time_s" in w for w in m.warnings)
    free = tmp_path / "free.yaml"
    free.write_text(text.replace("  limits: {time_s: 6000.0}\n", ""))
    m = build_mission({**PARAMS, "scenario": str(free)}, "test")
    settings_ = guidance_settings(PARAMS, "test")
    need = m.speed_schedule.time_needed_s() + settings_.docking.hold_s
    assert m.time_limit_s == pytest.approx(settings_.time_limit_factor * need) and not m.warnings


# --- generated harbours (property) -----------------------------------------------------------
@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000), st.sampled_from(["basin_end", "basin_end_astern", "wall", "pier", "narrow_basin"]))
def test_generated_harbours_plan_hull_clear_or_refuse_naming_the_place(seed, kind):
    """Constructive: the generator knows whether the berth is feasible for these margins."""
    spec = HullSpec()
    g = generate(seed, spec, kind)
    harbour = map_from_geojson(g.geojson, f"generated {seed}")
    s = dataclasses.replace(ferry(), approach=g.approach, approach_distance_m=g.approach_length_m)
    if g.feasible:
        route = plan_route(harbour, g.start, g.berth, s)
        assert_hull_clear(harbour, route, s)
        assert math.dist((route.waypoints[-1].x_m, route.waypoints[-1].y_m), g.berth[:2]) < 1e-6
    else:
        with pytest.raises(PlanningError) as info:
            plan_route(harbour, g.start, g.berth, s)
        assert g.expected_refusal in str(info.value) and "berth_margin_m" in str(info.value)


def test_generator_is_seeded_and_keeps_islands_off_the_berth_line():
    a, b = generate(7), generate(7)
    assert a.geojson == b.geojson and a.start == b.start and a.berth == b.berth
    assert generate(8).geojson != a.geojson
    g = generate(3, kind="wall")
    harbour = map_from_geojson(g.geojson, "gen")
    islands = [shapely.geometry.shape(f["geometry"]) for f in g.geojson["features"]
               if f["properties"].get("name", "").startswith("island")]
    berth = shapely.Point(g.berth[:2])
    assert all(i.distance(berth) > 2 * HullSpec().turn_room_m for i in islands)
    assert not harbour.is_on_land(*g.start[:2]) and isinstance(harbour.land, (Polygon, shapely.MultiPolygon))


def test_guidance_step_gives_the_speed_limit_with_the_reference():
    from ship_gnc_common import frames
    from ship_guidance.guidance_step import GuidanceBlock, PoseInput

    mission = build_mission({**PARAMS, "scenario": str(CONFIG / "scenarios" / "south_harbour.yaml")}, "test")
    block = GuidanceBlock(mission, future_tolerance_ns=10**9)
    x, y, yaw = mission.scenario.start
    out = block.step_pose(PoseInput(0, "map", frames.pose_enu_to_ned(x, y, yaw)), 0)
    surge, sway = out.speed_limit_mps
    cfg = mission.settings
    assert surge == pytest.approx(mission.speed_schedule.preview_limit(0.0)) and surge <= cfg.speed.cruise_mps
    assert sway == pytest.approx(min(cfg.speed.sway_max_mps, surge))
    rx, ry, _ = frames.pose_ned_to_enu(out.eta_ref)
    assert math.dist((rx, ry), (x, y)) <= min(cfg.lookahead_m, surge * cfg.reference_lead_s) + 1.0
    again = block.step_pose(PoseInput(0, "map", frames.pose_enu_to_ned(x, y, yaw)), 0)
    assert again.repeat and again.speed_limit_mps == out.speed_limit_mps
    # near the berth, on the approach leg: the limit is the slow one
    berth = mission.route.waypoints[-1]
    block.switcher.active = len(mission.route.waypoints) - 1
    out = block.step_pose(PoseInput(10**10, "map", frames.pose_enu_to_ned(berth.x_m, berth.y_m + 40.0,
                                                                          berth.yaw_rad)), 10**10)
    assert out.speed_limit_mps[0] <= cfg.speed.final_mps + 1e-9
    # a finite but huge pose still gets a finite limit (nothing non-finite leaves guidance)
    huge = block.step_pose(PoseInput(2 * 10**10, "map", np.array([1e308, -1e308, 0.0])), 2 * 10**10)
    assert all(math.isfinite(v) and v > 0.0 for v in huge.speed_limit_mps)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 40))
def test_the_obstacle_index_gives_each_clearance_exactly(seed, count):
    """ObstacleIndex.distances (one vectorised query, the direct report's hull clearance)
    equals HarbourMap.clearance per geometry, hulls on land and afloat alike."""
    g = generate(seed)
    harbour = map_from_geojson(g.geojson, f"generated {seed}")
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = harbour.land.bounds
    hulls = [hull_at(HULL, rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-math.pi, math.pi))
             for _ in range(count)]
    each = [harbour.clearance(h) for h in hulls]
    assert ObstacleIndex(harbour).distances(np.array(hulls, dtype=object)).tolist() == each
