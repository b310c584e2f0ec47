"""Vessel files: loaded in SI, and every kind of bad file refused naming the file and key."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gnc_testkit import CONFIG
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import load_yaml_text
from ship_gnc_common.stack_config import check_known, flatten, node_defaults
from ship_gnc_model.vessel import load_vessel

FERRY = (CONFIG / "vessels" / "ropax_ferry.yaml").read_text()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "vessel.yaml"
    path.write_text(text)
    return path


def test_supply_vessel_matches_mss_supply_m(supply):
    # M = m diag(1,1,L) M'' diag(1,1,L) with supply.m's Mbis, m = 6e6 kg, L = 76.2 m
    assert supply.mass_matrix[0, 0] == pytest.approx(1.1274 * 6e6)
    assert supply.mass_matrix[1, 2] == pytest.approx(-0.0744 * 6e6 * 76.2)
    assert supply.mass_matrix[2, 2] == pytest.approx(0.1278 * 6e6 * 76.2**2)
    g_over_l = math.sqrt(9.8 / 76.2)
    assert supply.damping_matrix[2, 1] == pytest.approx(-0.0041 * 6e6 * g_over_l * 76.2)
    assert supply.damping_matrix[2, 2] == pytest.approx(0.0308 * 6e6 * g_over_l * 76.2**2)


def test_ferry_is_the_bis_scaled_supply_vessel(ferry, supply):
    # Same non-dimensional matrices: the time constants scale by sqrt(L_ferry / L_supply).
    ratio = ferry.linear_time_constants_s / supply.linear_time_constants_s
    assert np.allclose(ratio, math.sqrt(180.0 / 76.2), rtol=1e-9)
    assert np.array_equal(ferry.thrusters.max_force, [4e6, 1e6, 4e8])  # thesis 4.4


def test_units_are_converted(ferry):
    assert ferry.mass_kg == 25_000_000.0  # given in t
    assert ferry.thrusters.max_rate[2] == 20e6  # given in MN*m/s


def test_yaml_reads_exponents_without_sign_as_numbers():
    assert load_yaml_text("a: 6e6\nb: 3.6e3\nc: 1.0e-3\nd: 1e+2", "x") == {
        "a": 6e6, "b": 3600.0, "c": 1e-3, "d": 100.0}


def test_yaml_never_constructs_objects():
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_yaml_text("a: !!python/object/apply:os.system ['true']", "x.yaml")


@pytest.mark.parametrize(("edit", "key", "problem"), [
    (("  mass: {value: 25000, unit: t}\n", ""), "vessel.mass", "missing key"),
    (("  mass: {value: 25000, unit: t}\n", "  mass: {value: 25000, unit: t}\n  masss: 1\n"),
     "vessel.masss", "unknown key"),
    (("length: {value: 180.0, unit: m}", "length: {value: 180.0, unit: kg}"),
     "vessel.length", "is a mass unit, expected a length unit"),
    (("length: {value: 180.0, unit: m}", "length: {value: 180.0, unit: furlong}"),
     "vessel.length", "unknown unit"),
    (("length: {value: 180.0, unit: m}", "length: {value: -180.0, unit: m}"), "vessel.length", "must be > 0"),
    (("    - [1.1274, 0.0, 0.0]", "    - [-1.1274, 0.0, 0.0]"), "vessel.mass_matrix_bis",
     "not positive definite"),
    (("    - [0.0, 1.8902, -0.0744]", "    - [0.0, 1.8902, 0.5]"), "vessel.mass_matrix_bis", "not symmetric"),
    (("    - [0.0358, 0.0, 0.0]", "    - [-0.0358, 0.0, 0.0]"), "vessel.damping_matrix_bis", "not dissipative"),
    (("radius_of_gyration_z: {value: 45.0, unit: m}", "radius_of_gyration_z: {value: 90.0, unit: m}"),
     "vessel.rigid_body", "negative added mass"),
    (("min: {value: [-4.0, -1.0, -400.0]", "min: {value: [4.0, -1.0, -400.0]"),
     "vessel.thrusters.min", "min must be below max"),
    (("max: {value: [4.0, 1.0, 400.0], unit: [MN, MN, MN*m]}", "max: {value: [4.0, 1.0], unit: [MN, MN]}"),
     "vessel.thrusters.max", "expected a list of 3 numbers"),
    (("time_constants: {value: [8.0, 8.0, 8.0], unit: s}", "time_constants: {value: [8.0, .nan, 8.0], unit: s}"),
     "vessel.thrusters.time_constants[1]", "not finite"),
])
def test_bad_vessel_file_names_file_and_key(tmp_path, edit, key, problem):
    old, new = edit
    assert old in FERRY, old
    path = write(tmp_path, FERRY.replace(old, new, 1))
    with pytest.raises(ConfigError) as info:
        load_vessel(path)
    assert info.value.key == key
    assert problem in info.value.problem
    assert str(path) in str(info.value)


def test_missing_vessel_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_vessel(tmp_path / "nope.yaml")


def test_stack_defaults_flatten_to_ros_parameter_names():
    defaults = node_defaults("plant", CONFIG / "ship_gnc.yaml")
    assert defaults["start_pose.yaw_enu_deg"] == 90.0
    assert defaults["noise.enabled"] is False
    assert flatten({"a": {"b": {"c": 1}}, "d": 2}) == {"a.b.c": 1, "d": 2}


def test_unknown_parameter_is_refused_by_name():
    with pytest.raises(ConfigError, match="'step_period'"):
        check_known({"step_period": 1.0, "use_sim_time": True}, {"step_period_s": 10.0}, "params")
