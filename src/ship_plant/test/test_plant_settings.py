"""Plant parameters: the defaults validate, and bad values are refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_testkit import CONFIG
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_plant.command_gate import CommandGate, CommandHold, Rejection
from ship_plant.settings import plant_settings


@pytest.fixture()
def defaults():
    return node_defaults("plant", CONFIG / "ship_gnc.yaml")


def test_defaults_are_valid_and_start_pose_is_converted(defaults):
    cfg = plant_settings(defaults, "test")
    assert cfg.clock_mode == "lockstep"
    assert math.isclose(cfg.start_eta[2], 0.0, abs_tol=1e-12)  # ROS yaw 90 deg = heading north
    assert not cfg.noise.enabled


@pytest.mark.parametrize(("key", "value", "problem"), [
    ("clock_mode", "fast", "must be one of"),
    ("step_period_s", 0.0, "must be > 0"),
    ("integration_dt_s", 20.0, "must not exceed"),
    ("integration_dt_s", 0.3, "whole multiple"),
    ("command_timeout_s", -1.0, "must be > 0"),
    ("noise.position_sigma_m", -0.5, "must be >= 0"),
    ("bias.force_north_n", math.inf, "must be finite"),
    ("base_frame", " ", "must not be empty"),
])
def test_bad_values_are_named(defaults, key, value, problem):
    defaults[key] = value
    with pytest.raises(ConfigError) as info:
        plant_settings(defaults, "params")
    assert info.value.key == key and problem in info.value.problem


def test_gate_rejects_and_counts_each_reason():
    gate = CommandGate("base_link")
    ok = np.array([1.0, 2.0, 3.0])
    assert gate.check("base_link", 10, ok, True, step_ns=10) is None
    assert gate.check("base_link", 10, np.array([math.nan, 0, 0]), True, step_ns=10) is Rejection.NON_FINITE
    assert gate.check("base_link", 10, ok, False, step_ns=10) is Rejection.NON_FINITE
    assert gate.check("map", 10, ok, True, step_ns=10) is Rejection.WRONG_FRAME
    assert gate.check("base_link", 9, ok, True, step_ns=10) is Rejection.WRONG_STEP
    assert gate.check("base_link", 11, ok, True, now_ns=10, max_age_ns=5) is Rejection.FUTURE
    assert gate.check("base_link", 1, ok, True, now_ns=10, max_age_ns=5) is Rejection.STALE
    assert gate.accepted == 1 and sum(gate.rejected.values()) == 6


def test_hold_keeps_the_last_command_until_the_timeout():
    hold = CommandHold(timeout_ns=100)
    assert np.array_equal(hold.current(0), np.zeros(3))
    hold.accept(np.array([1.0, 0, 0]), 50)
    assert hold.current(149)[0] == 1.0 and not hold.timed_out
    assert np.array_equal(hold.current(150), np.zeros(3)) and hold.timed_out


def test_missing_parameter_is_named(defaults):
    del defaults["wind.from_deg"]
    with pytest.raises(ConfigError) as info:
        plant_settings(defaults, "params")
    assert info.value.key == "wind.from_deg" and "missing" in info.value.problem
