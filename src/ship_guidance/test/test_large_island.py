"""A large valid island (issue 18): the obstacle index answers the exact distances of the
whole polygons from short boundary chains, and the long-line boundary sampling gives GEOS's
points.  No timing here (bench/large_island.py measures the speed-up)."""

from __future__ import annotations

import math
import os
import random
import time

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon, box

import ship_guidance.voronoi_planner as planner
from ship_guidance.harbour_map import HarbourMap, Origin
from ship_guidance.hull_sweep import ObstacleIndex, boundary_chains

SEED = int(os.environ.get("ISLAND_SEED", time.time_ns() % 2**32))


def island(rng: random.Random, n: int) -> Polygon:
    """A star-shaped island of ``n`` vertices with a lagoon (a hole)."""
    wobble = rng.uniform(5.0, 80.0)
    ring = [((900.0 + wobble * math.sin(17 * a) + rng.uniform(-2, 2)) * math.cos(a),
             (900.0 + wobble * math.sin(17 * a) + rng.uniform(-2, 2)) * math.sin(a))
            for a in np.linspace(0.0, 2 * math.pi, n, endpoint=False)]
    return Polygon(ring, [box(-100, -100, 100, 100).exterior.coords[::-1]])


def test_chains_hold_every_segment_once():
    line = LineString([(i, (-1) ** i) for i in range(100)])
    chains = boundary_chains([line], size=16)
    assert sum(len(c.coords) - 1 for c in chains) == len(line.coords) - 1
    assert shapely.get_coordinates(chains[0])[-1].tolist() == shapely.get_coordinates(chains[1])[0].tolist()


def test_the_index_gives_the_whole_polygons_distances_exactly():
    rng = random.Random(SEED)
    print(f"ISLAND_SEED={SEED}")
    land = island(rng, rng.randint(2000, 6000))
    quay = LineString([(1200.0, 0.0), (1200.0, rng.uniform(50, 400))])
    harbour = HarbourMap(land=land, quays=[quay], origin=Origin(60.0, 25.0), source="island")
    index = ObstacleIndex(harbour)
    areas = []
    for _ in range(200):  # afloat, on land, in the lagoon, across the shore
        x, y, a = rng.uniform(-1500, 1500), rng.uniform(-1500, 1500), rng.uniform(-math.pi, math.pi)
        areas.append(shapely.affinity.rotate(box(x - 90, y - 15, x + 90, y + 15), a, use_radians=True))
    got = index.distances(np.array(areas, dtype=object))
    want = [harbour.clearance(area) for area in areas]
    assert got.tolist() == want
    assert any(d == 0.0 for d in want) and any(d > 0.0 for d in want)


def test_long_lines_are_sampled_where_geos_samples_them(monkeypatch):
    rng = random.Random(SEED + 1)
    land = island(rng, 3000)
    harbour = HarbourMap(land=land, quays=[], origin=Origin(60.0, 25.0), source="island")
    geos = planner.sample_boundaries(harbour, 10.0)
    monkeypatch.setattr(planner, "LONG_LINE_VERTICES", 100)  # the arc-length path for this island
    table = planner.sample_boundaries(harbour, 10.0)
    assert geos.shape == table.shape
    assert np.max(np.abs(geos - table)) < 1e-6


# ---- a land of very many vertices is planned on its conservative outline (issue 18) ----------

def _write_big_island(folder, n: int, rng: random.Random):
    """A wobbly round island of ``n`` vertices (radius ~1.5 km, sub-metre jitter: a surveyed
    shore), a start south of it and a berth east of it at sea: bench/large_island.py's case."""
    import json

    phase, jitter = rng.uniform(0.0, math.tau), rng.uniform(0.2, 0.6)
    ring = []
    for k in range(n):
        a = math.tau * k / n
        r = 1500.0 + 30.0 * math.sin(40.0 * a + phase) + rng.uniform(-jitter, jitter)
        ring.append([r * math.cos(a), r * math.sin(a) - 3000.0])
    ring.append(ring[0])
    doc = {"type": "FeatureCollection", "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
           "features": [{"type": "Feature", "properties": {"kind": "land", "name": "big island"},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}}]}
    (folder / "island.geojson").write_text(json.dumps(doc))
    scenario = folder / "island.yaml"
    scenario.write_text("""scenario:
  name: big_island
  map: island.geojson
  vessel: ropax_ferry
  start: {x_east_m: -2500.0, y_north_m: -6000.0, heading_nautical_deg: 0.0}
  berth: {x_east_m: 2500.0, y_north_m: 0.0, heading_nautical_deg: 0.0}
  guidance: {approach_distance_m: 0.0}
  limits: {time_s: 5000.0}
""")
    return scenario


def test_a_150000_vertex_island_plans_on_an_outline_that_contains_it(tmp_path):
    from ship_gnc_common.stack_config import node_defaults
    from ship_guidance.mission import build_mission
    from ship_guidance.scenario import load_scenario

    rng = random.Random(SEED + 2)
    print(f"ISLAND_SEED={SEED}")
    scenario = _write_big_island(tmp_path, 150_000, rng)
    params = node_defaults("guidance")
    tol, above = float(params["planning_simplify_m"]), int(params["planning_simplify_above_vertices"])
    harbour = load_scenario(scenario).harbour
    assert shapely.get_num_coordinates(harbour.land) > above
    outline = harbour.for_planning(tol, above)
    assert outline is not harbour and outline.land.covers(harbour.land)  # conservative: contains the land
    assert shapely.get_num_coordinates(outline.land) < shapely.get_num_coordinates(harbour.land) / 20
    mission = build_mission({**params, "scenario": str(scenario)}, "test")
    assert mission.scenario.harbour.digest == harbour.digest  # the mission keeps the map as loaded
    assert shapely.get_num_coordinates(mission.scenario.harbour.land) == shapely.get_num_coordinates(harbour.land)
    route = LineString([(w.x_m, w.y_m) for w in mission.route.waypoints])
    # planned on a superset of the land: the true clearance is at least what the planner measured
    assert route.distance(harbour.land) >= mission.route.min_clearance_m - 1e-6
    assert mission.route.min_clearance_m >= 0.5 * mission.vessel.beam_m + float(params["safety_margin_m"]) - 1e-6


def test_small_maps_are_planned_as_loaded(ferry):
    from gnc_testkit import CONFIG
    from ship_gnc_common.stack_config import node_defaults
    from ship_guidance.scenario import load_scenario

    params = node_defaults("guidance")
    harbour = load_scenario(CONFIG / "scenarios" / "south_harbour.yaml").harbour
    assert harbour.for_planning(float(params["planning_simplify_m"]),
                                int(params["planning_simplify_above_vertices"])) is harbour


def test_the_outline_always_contains_the_land():
    from ship_guidance.harbour_map import conservative_outline

    rng = random.Random(SEED + 3)
    for _ in range(8):  # each island: an outline and its shore measured every half metre
        # star-shaped (one radius per vertex: valid, as every loaded map's land is) with a lagoon
        n, wobble, jitter = rng.randint(500, 4000), rng.uniform(5.0, 80.0), rng.uniform(0.0, 3.0)
        radii = [900.0 + wobble * math.sin(17 * a) + rng.uniform(-jitter, jitter)
                 for a in np.linspace(0.0, 2 * math.pi, n, endpoint=False)]
        ring = [(r * math.cos(a), r * math.sin(a)) for r, a in zip(radii, np.linspace(0.0, 2 * math.pi, n,
                                                                                      endpoint=False))]
        land = Polygon(ring, [box(-100, -100, 100, 100).exterior.coords[::-1]])
        assert land.is_valid
        tol = rng.choice([0.01, 0.3, 1.0, 3.0])
        outline = conservative_outline(land, tol)
        assert outline is not None and outline.covers(land), (SEED, tol)
        # and it adds at most a few tolerances of water to the land (it may fill a notch narrower than that)
        shore = shapely.points(shapely.get_coordinates(shapely.segmentize(outline.boundary, max(tol, 0.5))))
        assert float(shapely.distance(shore, land).max()) <= 3.5 * tol + 0.01, (SEED, tol)


def test_a_simplify_tolerance_beyond_a_quarter_of_the_margins_is_refused():
    from ship_gnc_common.errors import ConfigError
    from ship_gnc_common.stack_config import node_defaults
    from ship_guidance.settings import planner_settings

    params = {**node_defaults("guidance"), "planning_simplify_m": 1.01}  # berth_margin_m 4 m: at most 1 m
    with pytest.raises(ConfigError) as err:
        planner_settings(params, 28.0, "test", 180.0)
    assert err.value.key == "planning_simplify_m" and "quarter" in err.value.problem
