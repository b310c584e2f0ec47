"""The hull as flown stays in the water the route check swept (issue 21, item 2), calm: every
step's hull at the ground truth of a direct run lies within the safety margin of the union of
the checked areas (``route_sweep_areas``: legs, turns about the waypoints and the start, the
berth).  The cases are the ones that broke it: an alongside berth on a generated wall (the
reference outran the speed rows before the pre-berth point and the MPC yawed 17 degrees to
gain speed: 29.9 m outside), a start headed far off the first leg (turned while under way,
15-21 m outside) on a generated harbour and on an alongside quay.  bench/flown_vs_checked.py
runs the same check on more seeds and under a current."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
import yaml

from gnc_testkit import CONFIG
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.hull import hull_at
from ship_gnc_sim.direct import run_direct
from ship_guidance.harbour_generator import HullSpec, generate
from ship_guidance.hull_sweep import excess_outside
from ship_guidance.mission import build_mission
from ship_guidance.quay_generator import generate_alongside
from ship_guidance.settings import planner_settings
from ship_guidance.voronoi_planner import route_sweep_areas

pytestmark = pytest.mark.slow  # three direct dockings

HULL = HullSpec()


def flown_excess(g, tmp_path) -> tuple[str, np.ndarray, float]:
    """(outcome, excess per step, safety margin) of one generated case run direct."""
    (tmp_path / "map.geojson").write_text(json.dumps(g.geojson))
    scenario = tmp_path / "case.yaml"
    scenario.write_text(yaml.safe_dump(g.scenario("map.geojson"), sort_keys=False))
    guidance = {**node_defaults("guidance", CONFIG / "ship_gnc.yaml"), "scenario": str(scenario)}
    mission = build_mission(guidance, "test")
    result = run_direct(scenario)
    settings = planner_settings(guidance, HULL.beam_m, "test", HULL.length_m)
    checked = shapely.union_all([area for _, area, _ in route_sweep_areas(mission.route, settings)])
    hulls = np.array([hull_at(settings.hull, *pose) for pose in result.trace.truth], dtype=object)
    return result.outcome, excess_outside(checked, hulls), settings.safety_margin_m


def test_excess_outside_measures_the_farthest_corner():
    square = shapely.box(0.0, 0.0, 10.0, 10.0)
    hulls = np.array([shapely.box(1.0, 1.0, 2.0, 2.0), shapely.box(8.0, 8.0, 13.0, 9.0)], dtype=object)
    assert np.allclose(excess_outside(square, hulls), [0.0, 3.0])


@pytest.mark.parametrize("case", ["generated 0", "generated 1", "alongside 0"])
def test_the_flown_hull_stays_within_the_margin_of_the_checked_water(tmp_path, case):
    kind, seed = case.split()
    g = generate(int(seed)) if kind == "generated" else generate_alongside(int(seed), HULL, None, 0.0)[0]
    outcome, excess, margin = flown_excess(g, tmp_path)
    assert outcome == "docked", outcome
    worst = int(np.argmax(excess))
    assert excess[worst] <= margin, f"{case}: the hull {excess[worst]:.1f} m outside the checked water at step {worst}"
