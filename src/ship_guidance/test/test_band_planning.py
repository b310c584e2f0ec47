"""Band planning on large maps (issue 21, item 3): a coarse route first, the fine Voronoi graph
only in a band around it, the whole map when the band holds no route.  One planner, one set of
checks: the band never refuses a berth the whole map plans.  Small maps with the band forced
(``band_above_samples``); no timing here (bench/route_planning.py measures the large maps)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import LineString, box

import ship_guidance.voronoi_planner as planner
from gnc_testkit import CONFIG
from ship_gnc_common.stack_config import node_defaults
from ship_guidance.harbour_generator import generate
from ship_guidance.harbour_map import HarbourMap, Origin, map_from_geojson
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.settings import planner_settings
from ship_guidance.voronoi_planner import PlanningError, plan_route, route_sweep_areas

L, B = 180.0, 28.0
PARAMS = node_defaults("guidance", CONFIG / "ship_gnc.yaml")


def ferry(**overrides):
    return planner_settings({**PARAMS, **overrides}, B, "test", L)


def sweeps_keep(harbour: HarbourMap, route, settings) -> float:
    """The least clearance of every turn and leg sweep of the route (the berth pose left out)."""
    areas = [a for kind, a, _ in route_sweep_areas(route, settings) if kind != "berth"]
    return float(ObstacleIndex(harbour).distances(np.array(areas, dtype=object)).min())


def slotted_wall() -> HarbourMap:
    """A 6 km wall between start and berth, pierced by an 80 m slot with two right-angle bends:
    the slot is the shortest centreline path (the coarse route) but a 180 m hull cannot turn in
    it; the only route goes round an end of the wall, 3 km from the slot."""
    slot = LineString([(0.0, -500.0), (0.0, 0.0), (400.0, 0.0), (400.0, 500.0)]).buffer(40.0, join_style="mitre")
    wall = box(-3000.0, -300.0, 3000.0, 300.0).difference(slot)
    return HarbourMap(land=wall, quays=[], origin=Origin(60.0, 25.0), source="slotted wall")


START, BERTH = (0.0, -1500.0, math.pi / 2), (400.0, 1500.0, math.pi / 2)


@pytest.mark.slow
def test_a_band_without_a_route_falls_back_to_the_whole_map(monkeypatch):
    harbour = slotted_wall()
    bands = []
    real = planner._VoronoiGraph

    class Spy(real):
        def __init__(self, ctx, start, berth, band=None, arc_table=False):
            bands.append(band)
            super().__init__(ctx, start, berth, band, arc_table)

    monkeypatch.setattr(planner, "_VoronoiGraph", Spy)
    banded = plan_route(harbour, START, BERTH, ferry(band_above_samples=1, band_half_width_m=400.0))
    tried = [b for b in bands if b is not None]
    assert tried, "the band was not tried"
    assert tried[0].contains(shapely.Point(200.0, 0.0)) and not tried[0].intersects(box(2900, -400, 3100, 400))
    assert banded.planned_in == "full map"
    assert max(abs(w.x_m) for w in banded.waypoints) > 3000.0  # round an end of the wall, not through the slot
    # the fallback is the whole map's planner itself: the same route as with the band off
    full = plan_route(harbour, START, BERTH, ferry(band_above_samples=0))
    assert full.planned_in == "full map"
    assert [(w.x_m, w.y_m, w.kind) for w in banded.waypoints] == [(w.x_m, w.y_m, w.kind) for w in full.waypoints]


@pytest.mark.slow
def test_a_refusal_in_a_band_is_the_whole_maps_refusal():
    wall = box(-3000.0, -300.0, 3000.0, 300.0).difference(
        LineString([(0.0, -500.0), (0.0, 0.0), (400.0, 0.0), (400.0, 500.0)]).buffer(40.0, join_style="mitre"))
    closed = HarbourMap(land=shapely.union_all([wall, box(-3000, -300, -2000, 5000), box(2000, -300, 3000, 5000),
                                                box(-3000, 4000, 3000, 5000)]),
                        quays=[], origin=Origin(60.0, 25.0), source="closed")  # the berth's side is an enclosure
    with pytest.raises(PlanningError) as banded:  # no turning points: the same refusal, sooner
        plan_route(closed, START, BERTH, ferry(band_above_samples=1, band_half_width_m=400.0, turning_candidates=0))
    with pytest.raises(PlanningError) as full:
        plan_route(closed, START, BERTH, ferry(band_above_samples=0, turning_candidates=0))
    assert str(banded.value) == str(full.value)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_generated_harbours_plan_in_a_band_with_every_check_kept(seed):
    g = generate(seed)
    assert g.feasible  # seeds 0-3 are feasible kinds (harbour_generator: seed % 12 == 11 is not)
    harbour = map_from_geojson(g.geojson, f"generated {seed}")
    base = dataclasses.replace(ferry(), approach=g.approach, approach_distance_m=g.approach_length_m)
    full = plan_route(harbour, g.start, g.berth, dataclasses.replace(base, band_above_samples=0))
    banded = plan_route(harbour, g.start, g.berth, dataclasses.replace(base, band_above_samples=1,
                                                                       band_half_width_m=600.0))
    assert full.planned_in == "full map"
    assert banded.planned_in in ("band", "full map")
    for route in (full, banded):
        assert route.hull_clearance_m >= base.berth_margin_m - 1e-9
        assert sweeps_keep(harbour, route, base) >= base.berth_margin_m - 1e-9
    assert banded.length_m <= 1.5 * full.length_m


def test_small_maps_do_not_plan_in_a_band():
    g = generate(0)
    harbour = map_from_geojson(g.geojson, "generated 0")
    assert planner.boundary_samples_estimate(harbour, 10.0) < ferry().band_above_samples
    route = plan_route(harbour, g.start, g.berth, dataclasses.replace(ferry(), approach=g.approach,
                                                                     approach_distance_m=g.approach_length_m))
    assert route.planned_in == "full map"


def test_band_sampling_covers_the_boundary_inside_it():
    """Every boundary point inside the sampled area lies within one spacing of a sample (the
    bound the ridge clearances rely on)."""
    harbour = slotted_wall()
    area = box(-500.0, -600.0, 900.0, 600.0)
    samples = planner.sample_boundaries(harbour, 10.0, area)
    assert len(samples) and area.buffer(1e-6).contains(shapely.multipoints(samples))
    probe = shapely.get_coordinates(shapely.segmentize(harbour.land.boundary.intersection(area), 1.0))
    d, _ = cKDTree(samples).query(probe)
    assert d.max() <= 10.0 + 1e-6
