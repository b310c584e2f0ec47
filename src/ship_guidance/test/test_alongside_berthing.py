"""Alongside berthing (issue 21, item 1): the pre-berth point abeam, the lateral leg with the
heading held, the side to the quay, the speed schedule sideways. No ROS."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import yaml

from gnc_testkit import CONFIG
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.hull import HullShape, hull_at, leg_sweeps
from ship_guidance.berthing import BerthingSettings, heading_into_current, plan_berthing, quay_side
from ship_guidance.harbour_generator import HullSpec, generate
from ship_guidance.harbour_map import map_from_geojson
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.mission import build_mission
from ship_guidance.quay_generator import ALONGSIDE_KINDS, generate_alongside
from ship_guidance.settings import guidance_settings, planner_settings
from ship_guidance.speed_schedule import LateralLeg, SpeedSchedule, SpeedScheduleSettings
from ship_guidance.voronoi_planner import route_sweep_areas

L, B = 180.0, 28.0
PARAMS = node_defaults("guidance", CONFIG / "ship_gnc.yaml")
HULL = HullShape(L, B)


def ferry(**overrides):
    return planner_settings({**PARAMS, **overrides}, B, "test", L)


def berthing() -> BerthingSettings:
    return guidance_settings(PARAMS, "test").berthing


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("kind", ALONGSIDE_KINDS)
def test_alongside_berths_plan_a_lateral_leg_from_abeam_with_the_heading_held(kind, seed):
    g, _ = generate_alongside(seed, HullSpec(), kind)
    harbour = map_from_geojson(g.geojson, "generated")
    s, b = ferry(), berthing()
    route = plan_berthing(harbour, g.start, g.berth, s, b)
    assert route.manoeuvre == "alongside" and route.lateral
    pre, berth = route.waypoints[-2], route.waypoints[-1]
    assert (berth.x_m, berth.y_m, berth.yaw_rad) == pytest.approx(g.berth)
    # abeam: the pre-berth point lies standoff_beams beams from the berth, square to its heading
    d = np.array([pre.x_m - berth.x_m, pre.y_m - berth.y_m])
    assert np.hypot(*d) == pytest.approx(b.standoff_beams * B)
    assert abs(d @ np.array([math.cos(berth.yaw_rad), math.sin(berth.yaw_rad)])) < 1e-6
    assert pre.yaw_rad == pytest.approx(berth.yaw_rad) and berth.leg_yaw_rad == pytest.approx(berth.yaw_rad)
    # the side to the quay: the quay lies on the side the pre-berth point does not
    port = np.array([-math.sin(berth.yaw_rad), math.cos(berth.yaw_rad)])
    assert route.berth_side == ("starboard" if d @ port > 0 else "port")
    index = ObstacleIndex(harbour)
    berth_clear = float(index.distances(np.array([hull_at(HULL, *g.berth)]))[0])
    lateral = leg_sweeps(HULL, np.array([pre.x_m, pre.y_m]), np.array(g.berth[:2]), np.array([berth.yaw_rad]))[0]
    lateral_clear = harbour.clearance(lateral)
    assert lateral_clear >= s.berth_margin_m - 1e-6
    if kind in ("quay_wall", "river"):  # nothing beside the lateral path: the wall comes closest at the berth
        assert lateral_clear == pytest.approx(berth_clear, abs=1e-6)
    for what, area, _ in route_sweep_areas(route, s):  # every phase, measured independently of the planner
        assert harbour.clearance(area) >= s.berth_margin_m - 1e-6, what


def test_quay_side_names_the_side_facing_the_wall():
    g, _ = generate_alongside(0, HullSpec(), "quay_wall")
    index = ObstacleIndex(map_from_geojson(g.geojson, "generated"))
    found = quay_side(index, L, B, g.berth, B)
    reverse = (g.berth[0], g.berth[1], g.berth[2] + math.pi)
    other = quay_side(index, L, B, reverse, B)
    assert found.side in ("port", "starboard") and {found.side, other.side} == {"port", "starboard"}
    assert math.isinf(max(found.port_m, found.starboard_m))  # open water on the other side
    far = (g.berth[0] + 400.0 * math.sin(g.berth[2]), g.berth[1] - 400.0 * math.cos(g.berth[2]), g.berth[2])
    assert quay_side(index, L, B, far, B).side is None or far == g.berth


@pytest.mark.parametrize("kind", ["basin_end", "basin_end_astern"])
def test_berths_in_a_basin_keep_the_line_approach(kind):
    g = generate(3, HullSpec(), kind)
    harbour = map_from_geojson(g.geojson, "generated")
    s = dataclasses.replace(ferry(), approach=g.approach, approach_distance_m=g.approach_length_m)
    route = plan_berthing(harbour, g.start, g.berth, s, berthing())
    assert route.manoeuvre == "line" and not route.lateral


def test_the_lateral_leg_is_slow_sideways_and_stopped_at_the_pre_berth_point():
    pts = np.array([(0.0, -2000.0), (0.0, -42.0), (0.0, 0.0)])  # ... pre-berth point, then 42 m sideways
    lat = LateralLeg(stop_mps=0.1, lateral_mps=0.15, final_mps=0.08, final_distance_m=10.0)
    sch = SpeedSchedule(pts, SpeedScheduleSettings(), L, (), lat)
    assert sch.lateral_from_m == pytest.approx(1958.0)
    assert sch.limit_at(1958.0) <= lat.stop_mps + 1e-12
    for s_m in np.linspace(1958.0, 2000.0, 43):
        surge, sway = sch.limits(s_m)
        assert surge <= lat.stop_mps + 1e-12 and sway <= lat.lateral_mps + 1e-12
        if s_m >= 2000.0 - lat.final_distance_m:
            assert sway <= lat.final_mps + 1e-12
    surge, sway = sch.limits(500.0)  # under way: the surge schedule, the sway capped by it
    assert surge > 1.0 and sway == pytest.approx(min(SpeedScheduleSettings().sway_max_mps, surge))


def _scenario(tmp_path, g, side=None, current=None) -> str:
    (tmp_path / "m.geojson").write_text(json.dumps(g.geojson))
    doc = g.scenario("m.geojson")
    if side is not None:
        doc["scenario"]["berth"]["side"] = side
    if current is not None:
        doc["scenario"]["disturbances"] = {"current": current}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(path)


def test_the_berth_side_key_turns_the_heading_and_either_heads_into_the_current(tmp_path):
    g, _ = generate_alongside(0, HullSpec(), "quay_wall")
    params = {**PARAMS, "scenario": _scenario(tmp_path, g)}
    given = build_mission(params, "test")
    side = given.route.berth_side
    other = "port" if side == "starboard" else "starboard"
    params["scenario"] = _scenario(tmp_path, g, side=other)
    turned = build_mission(params, "test")
    assert turned.route.berth_side == other
    assert abs(math.remainder(turned.route.waypoints[-1].yaw_rad - g.berth[2], 2 * math.pi)) == pytest.approx(math.pi)
    # either: into a current setting along the berth heading, the ship lies heading the other way
    toward_nautical = math.degrees(math.pi / 2 - g.berth[2]) % 360.0
    params["scenario"] = _scenario(tmp_path, g, side="either", current={"speed_mps": 0.5,
                                                                         "set_toward_deg": toward_nautical})
    into = build_mission(params, "test").route.waypoints[-1].yaw_rad
    assert math.cos(into - g.berth[2]) < -0.99
    assert heading_into_current(0.0, 0.0) == pytest.approx(math.pi) and heading_into_current(0.0, math.pi) == 0.0


def test_a_named_side_without_a_quay_abeam_is_refused_naming_the_key(tmp_path):
    g = generate(0, HullSpec(), "basin_end")
    far = dataclasses.replace(g, berth=(g.start[0] + 500.0, g.start[1], 0.0))
    with pytest.raises(ConfigError, match=r"scenario\.berth\.side"):
        build_mission({**PARAMS, "scenario": _scenario(tmp_path, far, side="port")}, "test")


@pytest.mark.parametrize(("key", "value"), [("berthing.lateral_final_mps", 0.3), ("berthing.standoff_beams", 9.0),
                                            ("berthing.manoeuvre", "sideways"), ("berthing.stop_mps", 0.0)])
def test_bad_berthing_parameters_are_refused_naming_the_key(key, value):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        guidance_settings({**PARAMS, key: value}, "test")


@pytest.mark.parametrize(("key", "value"), [("side", "left"), ("manoeuvre", "sideways"), ("side", None)])
def test_bad_berth_keys_are_refused_naming_the_key(tmp_path, key, value):
    from ship_guidance.scenario import load_scenario

    g, _ = generate_alongside(0, HullSpec(), "quay_wall")
    path = _scenario(tmp_path, g)
    with open(path) as f:
        doc = yaml.safe_load(f)
    doc["scenario"]["berth"][key] = value
    with open(path, "w") as f:
        yaml.safe_dump(doc, f)
    with pytest.raises(ConfigError, match=rf"scenario\.berth\.{key}"):
        load_scenario(path)
