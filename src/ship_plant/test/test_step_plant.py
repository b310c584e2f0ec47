"""The plant's step object without ROS: the lockstep protocol and the output guard."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_testkit import CONFIG
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.dynamics import ShipModel
from ship_plant.command_gate import Rejection
from ship_plant.plant_step import CommandInput, PlantBlock, PlantDiverged
from ship_plant.settings import plant_settings

S = 1_000_000_000


def block_with(ferry, **overrides):
    params = {**node_defaults("plant", CONFIG / "ship_gnc.yaml"), **overrides}
    cfg = plant_settings(params, "test")
    return PlantBlock(cfg, ShipModel(ferry, cfg.model))


def test_only_a_command_stamped_for_the_due_step_is_accepted(ferry):
    block = block_with(ferry)
    out = block.measure()
    assert out.stamp_ns == 0 and block.first_command_pending
    assert block.offer_command(CommandInput(10 * S, "base_link", np.array([1e6, 0, 0]))) is Rejection.WRONG_STEP
    assert block.offer_command(CommandInput(0, "map", np.array([1e6, 0, 0]))) is Rejection.WRONG_FRAME
    assert block.offer_command(CommandInput(0, "base_link", np.array([math.nan, 0, 0]))) is Rejection.NON_FINITE
    assert block.offer_command(CommandInput(0, "base_link", np.zeros(3), planar_finite=False)) is Rejection.NON_FINITE
    assert not block.command_received
    assert block.offer_command(CommandInput(0, "base_link", np.array([1e6, 0, 0]))) is None
    assert block.command_received and not block.first_command_pending
    block.finish_step()
    assert block.sim_ns == 10 * S and block.missed_steps == 0 and not block.command_received
    assert block.measure().measurement.nu_true[0] > 0.0  # the command was integrated


def test_a_step_without_a_valid_command_is_missed_and_the_last_command_held(ferry):
    block = block_with(ferry, command_timeout_s=25.0)
    block.measure()
    block.offer_command(CommandInput(0, "base_link", np.array([1e6, 0, 0])))
    block.finish_step()
    block.measure()
    assert "first_missed_step_s" not in block.diagnostics()[1]  # none missed yet
    block.finish_step()  # no command for t = 10 s
    assert block.missed_steps == 1 and np.array_equal(block.hold.current(block.sim_ns), [1e6, 0, 0])
    block.finish_step()  # nor for t = 20 s: the first miss stays the one named
    assert block.diagnostics()[1]["first_missed_step_s"] == "10.000"
    assert block.diagnostics()[1]["missed_steps"] == "2"
    block.finish_step()  # 40 s since the last valid command: beyond the 25 s timeout
    assert np.array_equal(block.hold.current(block.sim_ns), np.zeros(3)) and block.hold.timed_out


def test_same_commands_give_the_same_run_bit_for_bit(ferry):
    runs = []
    for _ in range(2):
        block = block_with(ferry, **{"noise.enabled": True, "current.speed_mps": 0.5})
        for k in range(5):
            block.measure()
            block.offer_command(CommandInput(k * 10 * S, "base_link", np.array([1e6, 1e5, 1e7])))
            block.finish_step()
        runs.append(block.measure().measurement)
    assert np.array_equal(runs[0].eta, runs[1].eta) and np.array_equal(runs[0].eta_true, runs[1].eta_true)


def test_a_diverged_plant_is_never_measured(ferry):
    block = block_with(ferry)
    block.sim.x[3] = math.inf
    with pytest.raises(PlantDiverged, match="not finite at t = 0.0 s"):
        block.measure()


def test_realtime_ticks_measure_when_a_step_falls_due_and_gate_by_age(ferry):
    block = block_with(ferry, clock_mode="realtime", step_period_s=1.0, integration_dt_s=0.5)
    assert block.tick() is None
    out = block.tick()
    assert out is not None and out.stamp_ns == S
    assert block.offer_command(CommandInput(2 * S, "base_link", np.zeros(3))) is Rejection.FUTURE
    assert block.offer_command(CommandInput(0, "base_link", np.zeros(3))) is None  # 1 s old: within max age


def test_sim_time_never_passes_the_time_range(ferry):
    from ship_gnc_common.stamps import TIME_MAX_NS

    block = block_with(ferry)
    block.sim_ns = TIME_MAX_NS - 5 * S
    with pytest.raises(PlantDiverged, match="Time range"):
        block.finish_step()
