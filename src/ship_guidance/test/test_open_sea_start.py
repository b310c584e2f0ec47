"""Starts anywhere at sea (issue 21, item 4): no extent rule; a start far out gets an open-sea
leg to the map; only a start on land or inside an obstacle is refused.  No ROS."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
import yaml
from shapely.geometry import LineString, box

from gnc_testkit import CONFIG
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_guidance.harbour_map import map_from_geojson
from ship_guidance.planner_limits import voronoi_points
from ship_guidance.scenario import load_scenario
from ship_guidance.settings import planner_settings
from ship_guidance.voronoi_planner import PlanningError, plan_route, route_sweep_areas, sea_join

L, B = 180.0, 28.0
PARAMS = node_defaults("guidance", CONFIG / "ship_gnc.yaml")


def ferry(**overrides):
    return planner_settings({**PARAMS, **overrides}, B, "test", L)


def harbour_doc():
    """A shore with a basin, and an island off it (local metres)."""
    shore = box(-2000.0, 0.0, 2000.0, 1500.0).difference(box(-60.0, -1.0, 60.0, 700.0))
    island = box(800.0, -900.0, 1100.0, -600.0)
    feats = [{"type": "Feature", "properties": {"kind": "land", "name": n}, "geometry": shapely.geometry.mapping(g)}
             for n, g in (("shore", shore), ("island", island))]
    return json.loads(json.dumps({"type": "FeatureCollection",
                                  "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
                                  "features": feats}))


BERTH = (0.0, 500.0, math.pi / 2)  # in the basin, bow to its end


@pytest.mark.parametrize("start", [(0.0, -2500.0, 0.3),  # 1.6 km beyond the features' bounds: planned directly
                                   (-7000.0, -4000.0, 0.3),  # 5 km beyond them: planned directly
                                   (-30000.0, -40000.0, 2.0),  # 50 km out: an open-sea leg first
                                   (45000.0, 300.0, -1.0)])
def test_a_start_anywhere_at_sea_plans_and_every_sweep_keeps_the_margin(start):
    harbour = map_from_geojson(harbour_doc(), "harbour")
    s = ferry()
    route = plan_route(harbour, start, BERTH, s)
    join = sea_join(harbour, np.array(start[:2]), np.array(BERTH[:2]), s.frame_padding_m)
    if join is None:
        assert route.waypoints[0].kind != "sea"
    else:
        first = route.waypoints[0]
        assert first.kind == "sea" and (first.x_m, first.y_m) == pytest.approx(tuple(join))
        # the open-sea leg stays frame_padding_m clear of every feature
        assert harbour.clearance(LineString([start[:2], join])) >= s.frame_padding_m - 1e-6
    for kind, area, _ in route_sweep_areas(route, s):  # independent of the planner's own measure
        assert harbour.clearance(area) >= s.berth_margin_m - 1e-6, kind
    assert route.waypoints[-1].kind == "berth"


def test_the_planners_work_does_not_grow_with_the_distance_out():
    harbour = map_from_geojson(harbour_doc(), "harbour")
    near = voronoi_points(harbour, (-8000.0, -9000.0), BERTH, 10.0, 1000.0)
    far = voronoi_points(harbour, (-150000.0, -190000.0), BERTH, 10.0, 1000.0)
    assert far == near


@pytest.mark.parametrize(("start", "needle"), [((0.0, 1200.0, 0.0), "start (0, 1200) is on land"),
                                               ((950.0, -750.0, 0.0), "start (950, -750) is on land")])
def test_a_start_on_land_or_inside_an_obstacle_is_refused_naming_it(start, needle):
    with pytest.raises(PlanningError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        plan_route(map_from_geojson(harbour_doc(), "harbour"), start, BERTH, ferry())


def _scenario(tmp_path, start: dict) -> object:
    (tmp_path / "harbour.geojson").write_text(json.dumps(harbour_doc()))
    doc = {"scenario": {"name": "far", "map": "harbour.geojson", "vessel": "ropax_ferry",
                        "start": {**start, "heading_nautical_deg": 10.0},
                        "berth": {"x_east_m": 0.0, "y_north_m": 500.0, "heading_nautical_deg": 0.0}}}
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_scenario_start_50_km_out_loads_and_one_beyond_the_coordinate_range_is_named(tmp_path):
    scenario = load_scenario(_scenario(tmp_path, {"x_east_m": -50000.0, "y_north_m": -20000.0}))
    assert scenario.start[:2] == (-50000.0, -20000.0)
    with pytest.raises(ConfigError, match=r"scenario\.start\.x_east_m"):
        load_scenario(_scenario(tmp_path, {"x_east_m": -250000.0, "y_north_m": 0.0}))
    # geodetic: 3 degrees of latitude north of the origin is ~334 km: beyond the projection's range
    with pytest.raises(ConfigError, match=r"scenario\.start\.lat_deg.*accepted range"):
        load_scenario(_scenario(tmp_path, {"lat_deg": 63.0, "lon_deg": 25.0}))
