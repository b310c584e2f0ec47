"""A valid island of many vertices (issue 18: 150,000 inside the 200,000 limit did not plan in
300 s): exact hull distances through ``ObstacleIndex`` (boundary chains in an STRtree) against
the whole-polygon distance it replaced, and planning's CPU time or its refusal (a land over
``planning_simplify_above_vertices`` is planned on its conservative outline: its vertex count
is printed).

    .venv/bin/python bench/large_island.py [vertices ...]     (default 5000 20000 150000)

Ratios are measured in the same run (the machine is shared: absolute times are noisy).
"""

from __future__ import annotations

import json
import math
import random
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely

REPO = Path(__file__).resolve().parents[1]
for pkg in (REPO / "src").iterdir():
    sys.path.insert(0, str(pkg))

from ship_gnc_common.errors import ConfigError  # noqa: E402
from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_guidance.hull_sweep import ObstacleIndex  # noqa: E402
from ship_guidance.mission import build_mission  # noqa: E402
from ship_guidance.scenario import load_scenario  # noqa: E402
from ship_guidance.voronoi_planner import PlanningError  # noqa: E402


def write_island(n: int, folder: Path) -> Path:
    """A wobbly round island of ``n`` vertices (radius ~1.5 km), a start and a berth at sea."""
    rng = random.Random(1)
    ring = []
    for k in range(n):
        a = 2.0 * math.pi * k / n
        r = 1500.0 + 30.0 * math.sin(40.0 * a) + rng.uniform(-0.5, 0.5)
        ring.append([r * math.cos(a), r * math.sin(a) - 3000.0])
    ring.append(ring[0])
    doc = {"type": "FeatureCollection", "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}},
           "features": [{"type": "Feature", "properties": {"kind": "land", "name": "big island"},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}}]}
    (folder / f"island_{n}.geojson").write_text(json.dumps(doc))
    scenario = folder / f"island_{n}.yaml"
    scenario.write_text(f"""scenario:
  name: island_{n}
  map: island_{n}.geojson
  vessel: ropax_ferry
  start: {{x_east_m: -2500.0, y_north_m: -6000.0, heading_nautical_deg: 0.0}}
  berth: {{x_east_m: 2500.0, y_north_m: 0.0, heading_nautical_deg: 0.0}}
  guidance: {{approach_distance_m: 0.0}}
  limits: {{time_s: 5000.0}}
""")
    return scenario


def main(counts: list[int]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            scenario = write_island(n, Path(tmp))
            harbour = load_scenario(scenario).harbour
            rng = np.random.default_rng(0)
            hulls = np.array([shapely.box(x, y, x + 30.0, y + 180.0) for x, y in
                              zip(rng.uniform(-3000, 3000, 300), rng.uniform(-6000, 0, 300))], dtype=object)
            index = ObstacleIndex(harbour)
            t = time.process_time()
            chained = index.distances(hulls)
            chained_s = time.process_time() - t
            t = time.process_time()
            whole = shapely.distance(harbour.land, hulls)
            whole_s = time.process_time() - t
            assert np.array_equal(chained, whole)
            defaults = node_defaults("guidance")
            outline = harbour.for_planning(float(defaults["planning_simplify_m"]),
                                           int(defaults["planning_simplify_above_vertices"]))
            planned_on = ("as loaded" if outline is harbour else
                          f"on its outline of {shapely.get_num_coordinates(outline.land)} vertices")
            t = time.process_time()
            try:
                mission = build_mission({**node_defaults("guidance"), "scenario": str(scenario)}, "bench")
                verdict = f"planned ({len(mission.route.waypoints)} waypoints)"
            except (PlanningError, ConfigError) as exc:
                verdict = f"refused: {str(exc).split(': ', 2)[-1][:90]}"
            plan_s = time.process_time() - t
            print(f"{n:7d} vertices: 300 hull distances {chained_s * 1e3:7.1f} ms CPU (whole polygon "
                  f"{whole_s * 1e3:7.1f} ms, x{whole_s / max(chained_s, 1e-9):.1f}); load + plan "
                  f"{plan_s:5.1f} s CPU: {verdict}, {planned_on}", flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [5000, 20000, 150000])
