"""Corrupted scenario, map, vessel and study files: refused before any node starts, in one
line naming the file, the key and the accepted range; never a traceback, a hang, or a wrong
acceptance.  The corpus (tools/file_corpus.py) is generated here from the repository's
files; most cases run through ``ship-gnc run``'s check path in process (one worker, bounded
time per case), a few through the real command and a node's own start-up."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from file_corpus import (
    ALIAS_BOMB,
    BASE_MAP_FILE,
    CONFIG,
    Counts,
    _base_scenario,
    _yaml_text,
    build_corpus,
    format_counts,
    run_corpus,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ship_gnc_common.errors import ConfigError

SHIP_GNC = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"
MIN_CASES = 170


@pytest.mark.slow
def test_the_corrupted_file_corpus_is_refused_cleanly(tmp_path):
    cases = build_corpus()
    damaged = [c for c in cases if c.valid is False]
    assert len(damaged) >= MIN_CASES
    assert {c.kind for c in damaged} == {"scenario", "map", "vessel", "study"}
    results = run_corpus(cases, tmp_path)
    counts = Counts.of(results)
    print("\n" + format_counts("corrupted files", counts))
    wrong = [f"{r.case.name}: {r.wrong}: {r.message[-300:]}" for r in results if r.wrong]
    assert not wrong, "\n".join(wrong)
    assert counts.tracebacks == counts.hangs == counts.accepted_wrongly == counts.multi_line == 0
    # every refusal is one line that names the damaged file
    assert all(r.outcome == "refused" for r in results if r.case.valid is False)
    assert all(r.outcome == "accepted" for r in results if r.case.valid)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _scenario(tmp_path: Path, **edits) -> Path:
    doc = _base_scenario(BASE_MAP_FILE)
    for dotted, value in edits.items():
        node = doc["scenario"]
        *head, last = dotted.split("__")
        for part in head:
            node = node.setdefault(part, {})
        node[last] = value
    return _write(tmp_path, "scenario.yaml", _yaml_text(doc))


def _bad_map(tmp_path: Path) -> Path:
    doc = json.loads(Path(BASE_MAP_FILE).read_text())
    island = next(f for f in doc["features"] if f["geometry"]["type"] == "Polygon")
    island["geometry"]["coordinates"] = None  # must not make the island vanish
    path = _write(tmp_path, "map.geojson", json.dumps(doc))
    return _write(tmp_path, "scenario.yaml", _yaml_text(_base_scenario(str(path))))


@pytest.mark.graph
@pytest.mark.parametrize(("make", "needle"), [
    (lambda t: _write(t, "scenario.yaml", ALIAS_BOMB), "aliases"),
    (lambda t: _scenario(t, disturbances__seed=1.5), "scenario.disturbances.seed"),
    (lambda t: _scenario(t, start__x_east_m=1.0e7), "200000"),
    (lambda t: _scenario(t, guidance={"sample_spacing_m": 1.0e-6}), "limit of 100000"),
    (lambda t: _scenario(t, disturbances__current={"speed_mps": float("nan")}), "[0, 10] m/s"),
    (_bad_map, "coordinates"),
])
def test_the_real_command_refuses_in_one_line_before_any_node_starts(tmp_path, make, needle):
    scenario = make(tmp_path)
    started = time.monotonic()
    done = subprocess.run([str(SHIP_GNC), "run", str(scenario), "--out", str(tmp_path / "run")],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], done.stderr
    assert "Traceback" not in done.stdout + done.stderr
    assert not (tmp_path / "run").exists()  # nothing was started, not even the run directory
    assert time.monotonic() - started < 60.0


@pytest.mark.graph
def test_a_node_refuses_the_same_files_at_its_own_start_up(tmp_path, leased_domain):
    """The guidance node loads the scenario itself, the plant checks its own disturbances, the
    MPC loads its vessel: each refuses at its own start-up, in one line, exit 2."""
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(leased_domain)}
    scenario = _scenario(tmp_path, limits={"time_s": True})
    ferry = (CONFIG / "vessels" / "ropax_ferry.yaml").read_text()
    vessel = _write(tmp_path, "vessel.yaml", ferry.replace("- [0.0358, 0.0, 0.0]", "- [1.0e300, 0.0, 0.0]", 1))
    lib = Path(sys.prefix) / "lib"
    for argv, needle in (
            ([str(lib / "ship_guidance" / "guidance_node"), "--ros-args", "-p", f"scenario:={scenario}"],
             "scenario.limits.time_s"),
            ([str(lib / "ship_plant" / "plant_node"), "--ros-args", "-p", "current.speed_mps:=1.0e30"],
             "current.speed_mps"),
            ([str(lib / "ship_mpc" / "mpc_node"), "--ros-args", "-p", f"vessel:={vessel}"],
             "vessel.damping_matrix_bis[0][0]")):
        done = subprocess.run(argv, capture_output=True, text=True, timeout=120, env=env)
        assert done.returncode == 2, done.stderr
        lines = [line for line in done.stderr.strip().splitlines() if "refusing to start" in line]
        assert len(lines) == 1 and needle in lines[0], done.stderr
        assert "Traceback" not in done.stderr


def test_an_alias_bomb_is_refused_while_it_is_composed():
    from ship_gnc_common.safe_yaml import load_yaml_text

    assert len(ALIAS_BOMB) < 800  # ~10^9 values once expanded
    started = time.monotonic()
    with pytest.raises(ConfigError, match="aliases"):
        load_yaml_text(ALIAS_BOMB, "bomb.yaml")
    assert time.monotonic() - started < 5.0
    assert load_yaml_text("a: &a [1, 2]\nb: *a\n", "small.yaml") == {"a": [1, 2], "b": [1, 2]}  # a few are fine


def test_map_speed_zones_are_polygons_with_their_limit(tmp_path):
    from shapely.geometry import Polygon

    from ship_guidance.harbour_map import load_map

    doc = json.loads(Path(BASE_MAP_FILE).read_text())
    ring = [[-3000, -3000], [3000, -3000], [3000, 3000], [-3000, 3000], [-3000, -3000]]
    doc["features"] += [
        {"type": "Feature", "properties": {"name": "harbour", "max_speed_mps": 3},
         "geometry": {"type": "Polygon", "coordinates": [ring]}},
        {"type": "Feature", "properties": {"name": "basins", "max_speed_mps": 1.5},
         "geometry": {"type": "MultiPolygon", "coordinates": [[[[0, 0], [10, 0], [10, 10], [0, 0]]],
                                                              [[[20, 0], [30, 0], [30, 10], [20, 0]]]]}}]
    harbour = load_map(_write(tmp_path, "zones.geojson", json.dumps(doc)))
    before = len(load_map(BASE_MAP_FILE).speed_zones)  # the map's own zones come first, in file order
    assert [limit for _, limit in harbour.speed_zones[before:]] == [3.0, 1.5, 1.5]
    assert all(isinstance(zone, Polygon) and isinstance(limit, float) for zone, limit in harbour.speed_zones)
    assert harbour.speed_zones[before][0].area == pytest.approx(6000.0**2)
    assert load_map(CONFIG / "maps" / "open_water.geojson").speed_zones == ()


def test_berth_approach_overrides_and_astern_thrust_are_loaded(tmp_path):
    from ship_gnc_model.vessel import load_vessel
    from ship_guidance.scenario import load_scenario

    scenario = load_scenario(_scenario(tmp_path, berth__approach="astern", berth__approach_length_m=400,
                                       mpc={"weights_preset": "thesis", "thesis": {"stage_factor": 1}},
                                       plant={"model.thruster_rate_limit": True}))
    assert (scenario.berth_approach, scenario.approach_length_m) == ("astern", 400.0)
    assert scenario.mpc_overrides == {"weights_preset": "thesis", "thesis.stage_factor": 1.0}
    assert scenario.plant_overrides == {"model.thruster_rate_limit": True}
    default = load_scenario(CONFIG / "scenarios" / "south_harbour.yaml")
    assert (default.berth_approach, default.approach_length_m) == ("ahead", None)
    ferry = load_vessel(CONFIG / "vessels" / "ropax_ferry.yaml")
    assert 0.0 < ferry.astern_max_force_n <= -ferry.thrusters.min_force[0]
    assert ferry.astern_max_force_n == pytest.approx(2.6e6)


def test_the_run_check_names_the_scenario_key_of_a_bad_override(tmp_path):
    from ship_gnc_run.stack import check_run_inputs

    with pytest.raises(ConfigError) as info:
        check_run_inputs(_scenario(tmp_path, plant={"integration_dt_s": 0.0}))
    assert info.value.key == "scenario.plant.integration_dt_s" and "scenario.yaml" in info.value.source
    with pytest.raises(ConfigError) as info:
        check_run_inputs(_scenario(tmp_path, guidance={"safety_margin_m": -1.0}))
    assert info.value.key == "scenario.guidance.safety_margin_m"
    stack = check_run_inputs(_scenario(tmp_path, mpc={"horizon_steps": 25}))
    assert stack.mpc_overrides["horizon_steps"] == 25 and stack.mpc["horizon_steps"] == 25


# strings from letters that no YAML resolver reads as a number, bool or null (a written
# "1e3" is the number 1000 to YAML 1.2, which this loader follows)
ANY_VALUE = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30), st.booleans(),
                      st.none(), st.text(alphabet="xyz", max_size=5), st.lists(st.integers(), max_size=2))


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(ANY_VALUE, st.floats(-1e6, 1e6), st.floats(0.0, 1e6))
def test_a_number_field_accepts_exactly_the_finite_numbers_in_its_range(value, lo, width):
    from ship_gnc_common.schemas import number_check

    hi = lo + width
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    expected = is_number and math.isfinite(float(value)) and lo <= float(value) <= hi
    try:
        got = number_check(lo, hi, "m")(value)
    except ValueError as exc:
        assert not expected, f"{value!r} refused in [{lo}, {hi}]: {exc}"
        assert "\n" not in str(exc) and "m" in str(exc)  # one line, naming the range and unit
    else:
        assert expected and got == float(value) and isinstance(got, float)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=ANY_VALUE)
def test_a_scenario_current_is_accepted_exactly_in_its_range(tmp_path, value):
    from ship_guidance.scenario import load_scenario

    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    expected = is_number and math.isfinite(float(value)) and 0.0 <= float(value) <= 10.0
    path = _scenario(tmp_path, disturbances__current={"speed_mps": value})
    try:
        scenario = load_scenario(path)
    except ConfigError as exc:
        assert not expected, str(exc)
        assert exc.key == "scenario.disturbances.current.speed_mps" and "[0, 10] m/s" in exc.problem
    else:
        assert expected and scenario.plant_overrides["current.speed_mps"] == float(value)
