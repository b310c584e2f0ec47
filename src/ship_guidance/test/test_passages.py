"""Passages sized to the ship (issue 21, item 5): the free width across the route, and the speed
schedule that slows the ship where it is under speed.narrow_width_beams. No ROS."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from ship_guidance.harbour_map import map_from_geojson
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.passages import free_widths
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
    sch = SpeedSchedule(pts, cfg, L, (), None, lambda xy, h: free_widths(index, xy, h, 2 * 3 * B), B)
    in_canal = sch.limit_at(3000.0)  # the canal's middle (y = 0)
    before = sch.limit_at(1500.0)  # 1.2 km short of it: open water
    assert before == pytest.approx(cfg.cruise_mps)
    if slowed:
        assert in_canal <= cfg.narrow_mps + 1e-12 and sch.narrow_m == pytest.approx(600.0, abs=2 * cfg.grid_m)
    else:
        assert in_canal == pytest.approx(cfg.cruise_mps) and sch.narrow_m == 0.0
