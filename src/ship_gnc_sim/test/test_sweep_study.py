"""Sweep study files: expansion into cases, seeded draws, presets, and one-line refusals
(pure: nothing runs)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from ship_gnc_common.errors import ConfigError
from ship_gnc_sim.sweep_study import RangeSpec, case_id, deep_merge, load_study

REPO = Path(__file__).resolve().parents[3]  # src/<package>/test/ -> the repository
SCENARIO = str(REPO / "config" / "scenarios" / "open_water_step.yaml")
PRESETS = REPO / "config" / "studies" / "presets.yaml"


def study_file(tmp_path: Path, body: dict, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"sweep": {"name": "t", "scenario": SCENARIO, **body}}, sort_keys=False))
    return path


def load(tmp_path: Path, body: dict):
    return load_study(study_file(tmp_path, body), PRESETS)


def test_grid_is_the_product_of_its_axes_and_each_value_lands_in_its_section(tmp_path):
    study = load(tmp_path, {"base": {"limits": {"time_s": 500.0}},
                            "grid": {"current_speed_mps": [0.0, 0.5, 1.0],
                                     "current_toward_deg": {"start": 0.0, "stop": 270.0, "step": 90.0},
                                     "wind_from_deg": [90.0], "noise_seed": [3, 4]}})
    assert len(study.cases) == 3 * 4 * 1 * 2
    assert study.axes == ("current_speed_mps", "current_toward_deg", "wind_from_deg", "noise_seed")
    combos = {(c.values["current_speed_mps"], c.values["current_toward_deg"], c.values["noise_seed"])
              for c in study.cases}
    assert combos == set(itertools.product([0.0, 0.5, 1.0], [0.0, 90.0, 180.0, 270.0], [3, 4]))
    for case in study.cases:
        d = case.overrides["disturbances"]
        assert d["current"] == {"speed_mps": case.values["current_speed_mps"],
                                "set_toward_deg": case.values["current_toward_deg"]}
        assert d["wind"] == {"from_deg": 90.0}
        assert d["seed"] == case.values["noise_seed"] and d["noise"] == {"enabled": True}
        assert case.overrides["limits"] == {"time_s": 500.0}
        assert case.case_id == case_id(case.scenario, case.overrides)
    assert len({c.case_id for c in study.cases}) == len(study.cases)
    assert [c.index for c in study.cases] == list(range(len(study.cases)))


def test_presets_named_cases_and_dotted_axes(tmp_path):
    study = load(tmp_path, {
        "presets": {"weights": {"heavy": {"mpc": {"scaled.position_per_m": 5.0}}}},
        "cases": [{"name": "calm"}, {"name": "biased", "disturbances": {"bias": {"force_east_n": 1.0e5}}}],
        "grid": {"switching": ["cv1", "cv3"], "weights": ["Qf2", "heavy"], "guidance.safety_margin_m": [8.0]}})
    assert len(study.cases) == 2 * 2 * 2
    assert study.axes[0] == "case"
    by = {(c.values["case"], c.values["switching"], c.values["weights"]): c.overrides for c in study.cases}
    biased = by[("biased", "cv3", "Qf2")]
    assert biased["disturbances"] == {"bias": {"force_east_n": 1.0e5}}
    assert biased["guidance"] == {"tolerance_preset": "cv3", "safety_margin_m": 8.0}
    assert biased["mpc"]["weights_preset"] == "thesis" and len(biased["mpc"]["thesis.q_terminal"]) == 9
    assert by[("calm", "cv1", "heavy")]["mpc"] == {"scaled.position_per_m": 5.0}
    assert "disturbances" not in by[("calm", "cv1", "heavy")]


def test_draws_are_seeded_in_range_and_keep_their_values_when_the_study_grows(tmp_path):
    axes = {"current_speed_mps": {"uniform": [0.2, 0.8]}, "noise_seed": {"integers": [5, 9]},
            "vessel": {"choice": ["ropax_ferry", "supply_vessel"]}}
    small = load(tmp_path, {"random": {"draws": 20, "seed": 7, "axes": axes}})
    again = load(tmp_path, {"random": {"draws": 20, "seed": 7, "axes": axes}})
    grown = load(tmp_path, {"random": {"draws": 50, "seed": 7, "axes": axes}})
    other = load(tmp_path, {"random": {"draws": 20, "seed": 8, "axes": axes}})
    assert [c.case_id for c in small.cases] == [c.case_id for c in again.cases]
    assert [c.case_id for c in small.cases] == [c.case_id for c in grown.cases[:20]]
    assert {c.case_id for c in small.cases}.isdisjoint(c.case_id for c in other.cases)
    for case in grown.cases:
        assert 0.2 <= case.values["current_speed_mps"] <= 0.8
        assert case.values["noise_seed"] in range(5, 10)
        assert case.overrides["vessel"] == case.values["vessel"]
    assert {c.values["vessel"] for c in grown.cases} == {"ropax_ferry", "supply_vessel"}
    assert len({c.values["noise_seed"] for c in grown.cases}) > 1


def test_draws_cross_the_grid(tmp_path):
    study = load(tmp_path, {"grid": {"estimator": [False, True]},
                            "random": {"draws": 5, "axes": {"wind_speed_mps": {"uniform": [0.0, 20.0]}}}})
    assert len(study.cases) == 10
    winds = [c.values["wind_speed_mps"] for c in study.cases]
    assert winds[:5] == winds[5:]  # the same draws under each grid value
    assert [c.overrides["navigation"]["estimator.enabled"] for c in study.cases] == [False] * 5 + [True] * 5


@pytest.mark.parametrize("body, key, words", [
    ({"grid": {"current_speed_mps": [0.5, 7.0]}}, "sweep.grid.current_speed_mps", "[0, 5] m/s"),
    ({"grid": {"current_toward_deg": [-10.0]}}, "sweep.grid.current_toward_deg", "[0, 360]"),
    ({"grid": {"noise_seed": [1.5]}}, "sweep.grid.noise_seed", "an integer in [0, 2147483647]"),
    ({"grid": {"noise_seed": [True]}}, "sweep.grid.noise_seed", "an integer"),
    ({"grid": {"wind_speed_mps": ["fast"]}}, "sweep.grid.wind_speed_mps", "a number in [0, 60] m/s"),
    ({"grid": {"estimator": ["yes"]}}, "sweep.grid.estimator", "true or false"),
    ({"grid": {"switching": ["cv9"]}}, "sweep.grid.switching", "unknown preset 'cv9' (known switching: cv1"),
    ({"grid": {"current_speed": [0.1]}}, "sweep.grid.current_speed", "unknown axis"),
    ({"grid": {"current_speed_mps": {"start": 0.0, "stop": 1.0}}}, "sweep.grid.current_speed_mps",
     "exactly one of 'step'"),
    ({"random": {"draws": 0, "axes": {"wind_speed_mps": {"uniform": [0.0, 1.0]}}}}, "sweep.random", "'draws'"),
    ({"random": {"draws": 3, "axes": {"wind_speed_mps": {"uniform": [0.0, 99.0]}}}},
     "sweep.random.axes.wind_speed_mps", "[0, 60] m/s"),
    ({"random": {"draws": 3, "axes": {"wind_speed_mps": {"uniform": [5.0, 1.0]}}}},
     "sweep.random.axes.wind_speed_mps", "high must be >= low"),
    ({"random": {"draws": 3, "axes": {"wind_speed_mps": {"gauss": [5.0, 1.0]}}}},
     "sweep.random.axes.wind_speed_mps.gauss", "Extra inputs"),
    ({"grid": {"current_speed_mps": [0.1]}, "random": {"draws": 2, "axes": {"current_speed_mps":
                                                                             {"uniform": [0, 1]}}}},
     "sweep.random.axes.current_speed_mps", "also in the grid"),
    ({"grid": {"current_speed_mps": [0.1, 0.1]}}, "sweep", "are the same case"),
    ({"base": {"weather": {}}, "grid": {"estimator": [True]}}, "sweep.base.weather", "unknown section"),
    ({"cases": [{"name": "a"}, {"name": "a"}]}, "sweep.cases[1].name", "two cases are named 'a'"),
    ({"cases": [{"name": "a", "disturbance": {}}]}, "sweep.cases[0].disturbance", "unknown section"),
    ({"colour": "red", "grid": {"estimator": [True]}}, "sweep.colour", "Extra inputs"),
    ({}, "sweep", "give named 'cases'"),
])
def test_a_bad_study_is_refused_in_one_line_naming_file_key_and_range(tmp_path, body, key, words):
    path = study_file(tmp_path, body)
    with pytest.raises(ConfigError) as err:
        load_study(path, PRESETS)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: key '{key}")
    assert words in message


def test_an_unknown_scenario_is_refused(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"sweep": {"name": "t", "scenario": "no_such_harbour",
                                              "grid": {"estimator": [True]}}}))
    with pytest.raises(ConfigError, match="sweep.scenario"):
        load_study(path, PRESETS)


@settings(max_examples=60, deadline=None)
@given(start=st.floats(-50.0, 50.0), span=st.floats(0.0, 100.0), step=st.floats(0.011, 30.0))
def test_a_range_includes_its_ends_and_steps_evenly(start, span, step):
    # steps from 0.011: at most 100 / 0.011 + 1 = 9092 values, inside the range's limit of 10,000
    # (sweep_study.MAX_RANGE_VALUES: a finer step is refused at the check, one line naming it)
    values = RangeSpec(start=start, stop=start + span, step=step).values()
    assert values[0] == start
    assert values[-1] <= start + span + 1e-6
    assert start + span - values[-1] < step * (1 + 1e-9) + 1e-9
    assert all(math.isclose(b - a, step, rel_tol=1e-9, abs_tol=1e-9) for a, b in zip(values, values[1:]))


@pytest.mark.slow
@given(st.recursive(st.dictionaries(st.sampled_from("abc"), st.integers(), max_size=3),
                    lambda inner: st.dictionaries(st.sampled_from("abcd"), inner, max_size=3), max_leaves=8),
       st.dictionaries(st.sampled_from("abcd"), st.integers(), max_size=3))
def test_deep_merge_keeps_every_key_and_extra_wins(base, extra):
    merged = deep_merge(base, extra)
    assert set(merged) == set(base) | set(extra)
    for key, value in extra.items():
        assert merged[key] == value
    for key in set(base) - set(extra):
        assert merged[key] == base[key]


def test_deep_merge_replaces_poses_whole():
    base = {"start": {"x_east_m": 1.0, "y_north_m": 2.0, "heading_nautical_deg": 0.0}}
    pose = {"lat_deg": 60.1, "lon_deg": 24.9, "heading_nautical_deg": 90.0}
    assert deep_merge(base, {"start": pose}) == {"start": pose}
    assert deep_merge({"disturbances": {"current": {"speed_mps": 1.0}}},
                      {"disturbances": {"current": {"set_toward_deg": 90.0}}}) == \
        {"disturbances": {"current": {"speed_mps": 1.0, "set_toward_deg": 90.0}}}


def test_every_shipped_sweep_study_loads():
    shipped = [p for p in sorted((REPO / "config" / "studies").glob("*.yaml"))
               if "sweep" in (yaml.safe_load(p.read_text()) or {})]
    assert {p.stem for p in shipped} >= {"south_harbour_envelope", "south_harbour_cases", "open_water_quick"}
    for path in shipped:
        study = load_study(path, PRESETS)
        assert study.cases and len({c.case_id for c in study.cases}) == len(study.cases)
