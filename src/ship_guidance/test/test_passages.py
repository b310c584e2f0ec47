"""Passages sized to the ship (issue 21, item 5): the free width across the route, the speed
schedule that slows the ship where it is under speed.narrow_width_beams and keeps a clearance
that grows with speed, and the least passage width (passage.min_width_beams): a route round a
narrower passage, or a refusal naming it. No ROS."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, box

from ship_guidance.harbour_map import map_from_geojson
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.mission import too_narrow
from ship_guidance.passages import clearance_speed_limits, free_widths, side_distances
from ship_guidance.speed_schedule import SpeedSchedule, SpeedScheduleSettings

B, L = 28.0, 180.0


def canal(width_m: float):
    """Two banks 600 m long either side of x = 0, ``width_m`` apart; open water north and south."""
    banks = [box(-1000.0, -300.0, -0.5 * width_m, 300.0), box(0.5 * width_m, -300.0, 1000.0, 300.0)]
    feats = [{"type": "Feature", "properties": {"kind": "land", "name": f"bank {k}"},
              "geometry": shapely.geometry.mapping(g)} for k, g in enumerate(banks)]
    doc = {"type": "FeatureCollection", "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
           "features": feats}
    return map_from_geojson(json.loads(json.dumps(doc)), "canal")


@pytest.mark.parametrize("width", [60.0, 70.0, 120.0, 300.0])
def test_free_width_across_a_canal_is_its_width_and_open_water_is_the_reach(width):
    index = ObstacleIndex(canal(width))
    xy = np.array([(0.0, 0.0), (10.0, 200.0), (0.0, -1000.0)])
    w = free_widths(index, xy, np.full(3, np.pi / 2), 400.0)
    assert w[0] == pytest.approx(width) and w[1] == pytest.approx(width)
    assert w[2] == pytest.approx(800.0)  # beyond the canal: the reach both ways
    assert free_widths(index, np.array([(-500.0, 0.0)]), np.array([0.0]), 400.0)[0] == 0.0  # on land


@pytest.mark.parametrize(("width", "slowed"), [(70.0, True), (120.0, False)])
def test_the_schedule_slows_the_ship_in_a_passage_under_three_beams(width, slowed):
    index = ObstacleIndex(canal(width))
    pts = np.array([(0.0, -3000.0), (0.0, 3000.0), (0.0, 5000.0)])
    cfg = SpeedScheduleSettings()
    sch = SpeedSchedule(pts, cfg, L, (), None, lambda xy, h: side_distances(index, xy, h, 2 * 3 * B), B)
    in_canal = sch.limit_at(3000.0)  # the canal's middle (y = 0)
    before = sch.limit_at(1500.0)  # 1.2 km short of it: open water
    assert before == pytest.approx(cfg.cruise_mps)
    if slowed:
        assert in_canal <= cfg.narrow_mps + 1e-12 and sch.narrow_m == pytest.approx(600.0, abs=2 * cfg.grid_m)
    else:
        assert in_canal == pytest.approx(cfg.cruise_mps) and sch.narrow_m == 0.0


@pytest.mark.parametrize(("offset", "k"), [(0.0, 0.12), (80.0, 0.12), (60.0, 0.12), (80.0, 0.0), (80.0, 0.3)])
def test_the_clearance_to_the_nearer_bank_grows_with_speed(offset, k):
    """A 200 m canal (over three beams: no narrows cap), the route ``offset`` m east of its middle:
    in the canal the limit is the speed whose clearance k * beam * v fills the room to the bank."""
    index = ObstacleIndex(canal(200.0))
    pts = np.array([(offset, -3000.0), (offset, 3000.0), (offset, 5000.0)])
    cfg = SpeedScheduleSettings(clearance_beams_per_mps=k)
    sch = SpeedSchedule(pts, cfg, L, (), None, lambda xy, h: side_distances(index, xy, h, 400.0), B)
    room = 100.0 - offset - 0.5 * B  # hull side to the east bank
    want = min(cfg.cruise_mps, room / (k * B)) if k > 0 else cfg.cruise_mps
    assert sch.limit_at(3000.0) == pytest.approx(want)
    assert sch.limit_at(1500.0) == pytest.approx(cfg.cruise_mps)  # open water
    assert (sch.clearance_limited_m > 0.0) == (want < cfg.cruise_mps)


def test_clearance_speed_limits_rise_with_the_room():
    sides = np.array([(20.0, 300.0), (30.0, 30.0), (14.0, 50.0), (0.0, 0.0)])
    v = clearance_speed_limits(sides, B, 0.12)
    assert v.tolist() == pytest.approx([6.0 / 3.36, 16.0 / 3.36, 0.0, 0.0])
    assert np.isinf(clearance_speed_limits(sides, B, 0.0)).all()


def walled_basin(canal_m: float, bypass_m: float | None) -> dict:
    """Open sea south; a land mass (y -300..3000) holding a basin (y 300..2500) whose only ways in
    are a straight canal ``canal_m`` wide at x = 0 and, if given, a bypass ``bypass_m`` wide at x = 1500."""
    land = box(-3000.0, -300.0, 3000.0, 3000.0).difference(box(-1000.0, 300.0, 2000.0, 2500.0))
    land = land.difference(box(-0.5 * canal_m, -400.0, 0.5 * canal_m, 400.0))
    if bypass_m is not None:
        land = land.difference(box(1500.0 - 0.5 * bypass_m, -400.0, 1500.0 + 0.5 * bypass_m, 400.0))
    return {"type": "FeatureCollection", "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
            "features": [{"type": "Feature", "properties": {"kind": "land", "name": "land"},
                          "geometry": json.loads(json.dumps(shapely.geometry.mapping(land)))}]}


def mission_planner(mission):
    """The planner settings the mission planned with (config defaults, its vessel)."""
    from gnc_testkit import CONFIG
    from ship_gnc_common.stack_config import node_defaults
    from ship_guidance.settings import planner_settings

    params = node_defaults("guidance", CONFIG / "ship_gnc.yaml")
    return planner_settings(params, mission.vessel.beam_m, "test", mission.vessel.length_m)


def basin_mission(tmp_path, canal_m: float, bypass_m: float | None, **guidance):
    import yaml

    from gnc_testkit import CONFIG
    from ship_gnc_common.stack_config import node_defaults
    from ship_guidance.mission import build_mission

    (tmp_path / "basin.geojson").write_text(json.dumps(walled_basin(canal_m, bypass_m)))
    doc = {"scenario": {"name": "basin", "map": "basin.geojson", "vessel": "ropax_ferry",
                        "start": {"x_east_m": 0.0, "y_north_m": -1500.0, "heading_nautical_deg": 0.0},
                        "berth": {"x_east_m": 0.0, "y_north_m": 1500.0, "heading_nautical_deg": 0.0},
                        **({"guidance": guidance} if guidance else {})}}
    (tmp_path / "basin.yaml").write_text(yaml.safe_dump(doc))
    params = node_defaults("guidance", CONFIG / "ship_gnc.yaml")
    return build_mission({**params, "scenario": str(tmp_path / "basin.yaml")}, "test")


@pytest.mark.slow
def test_a_canal_under_the_least_width_is_avoided_by_the_bypass(tmp_path):
    mission = basin_mission(tmp_path, 1.9 * B, 150.0)
    route = mission.route
    assert max(w.x_m for w in route.waypoints) > 1400.0  # through the bypass at x = 1500, not the 53 m canal
    land = shapely.geometry.shape(walled_basin(1.9 * B, 150.0)["features"][0]["geometry"])
    assert not LineString(route.points).intersects(land)  # the real map: the closure only added an obstacle
    narrow = too_narrow(ObstacleIndex(mission.scenario.harbour), route, mission_planner(mission), 2.0)
    assert narrow is None


@pytest.mark.slow
@pytest.mark.parametrize("width_beams", [1.9, 1.6])
def test_a_canal_under_the_least_width_with_no_way_round_is_refused_naming_it(tmp_path, width_beams):
    from ship_gnc_common.errors import ConfigError

    with pytest.raises(ConfigError) as refused:
        basin_mission(tmp_path, width_beams * B, None)
    text = str(refused.value)
    assert re.search(r"passage at \(-?0, ", text) and f"{width_beams * B:.0f} m wide" in text, text


def test_a_canal_over_the_least_width_plans_through_it(tmp_path):
    mission = basin_mission(tmp_path, 2.3 * B, None)
    assert max(abs(w.x_m) for w in mission.route.waypoints) < 1.0  # straight through the canal
    assert mission.speed_schedule.limit_at(1500.0) <= SpeedScheduleSettings().narrow_mps + 1e-12  # < 3 beams


def test_the_least_width_rule_can_be_switched_off(tmp_path):
    mission = basin_mission(tmp_path, 1.9 * B, None, **{"passage.min_width_beams": 0.0})
    assert max(abs(w.x_m) for w in mission.route.waypoints) < 1.0
