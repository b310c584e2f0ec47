"""A large valid island (issue 18): the obstacle index answers the exact distances of the
whole polygons from short boundary chains, and the long-line boundary sampling gives GEOS's
points.  No timing here (bench/large_island.py measures the speed-up)."""

from __future__ import annotations

import math
import os
import random
import time

import numpy as np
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
