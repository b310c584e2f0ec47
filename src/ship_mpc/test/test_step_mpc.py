"""The MPC's step object without ROS: every per-step rule directly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ship_gnc_common.nav_state import NavState, unpack
from ship_gnc_common.stamps import TIME_MAX_NS
from ship_gnc_sim.experiments import controller_settings
from ship_mpc.controller import MpcController
from ship_mpc.mpc_step import MpcBlock, MpcInput

S = 1_000_000_000
TS = 10 * S


@pytest.fixture
def block(ferry):
    return MpcBlock(MpcController(ferry, controller_settings(ferry)), 30 * S, 30 * S)


def nav(stamp_ns, ref=(50.0, 10.0, 0.1), thrust=(0.0, 0.0, 0.0)):
    state = np.zeros(18)
    state[15:18] = thrust
    return MpcInput(NavState(state, np.array(ref, dtype=float), np.zeros(3), stamp_ns))


def test_a_repeat_gets_the_same_command_and_solves_nothing(block):
    first = block.step(nav(0), 0)
    again = block.step(nav(0, ref=(-500.0, 0.0, 0.0)), 0)
    assert first.step is not None and again.repeat and np.array_equal(first.u, again.u)
    assert block.status_counts["optimal"] == 1


def test_a_future_stamp_is_refused_unanswered_and_the_real_steps_go_on(block):
    block.step(nav(0), 0)
    assert block.step(nav(1000 * S), TS) is None
    assert block.rejected["future"] == 1 and block.last_stamp_ns == 0
    for k in range(1, 5):  # every real step after it is answered by a solve
        answer = block.step(nav(k * TS), k * TS)
        assert answer is not None and answer.step is not None and answer.rejected is None


def test_stale_and_out_of_range_stamps_are_refused(block):
    block.step(nav(2 * TS), 2 * TS)
    assert block.step(nav(TS), 2 * TS) is None
    assert block.step(nav(TIME_MAX_NS + 1), 2 * TS) is None
    assert dict(block.rejected) == {"stale": 1, "out_of_range": 1}


def test_a_state_beyond_time_range_from_the_wire_is_refused_not_a_crash(block):
    data = np.zeros(26)
    data[-2] = 1e12  # seconds: far past int32
    decoded = unpack(data)
    assert block.step(MpcInput(decoded), 0) is None and block.rejected["out_of_range"] == 1


def test_too_old_or_non_finite_states_hold_the_last_safe_command_once_then_zero(block):
    good = block.step(nav(0), 0)
    assert np.any(good.u != 0)
    old = block.step(nav(TS), TS + 31 * S)  # 31 s old against the clock
    assert old.rejected == "stale" and np.array_equal(old.u, good.u)
    bad = MpcInput(NavState(np.full(18, math.nan), np.zeros(3), np.zeros(3), 2 * TS))
    second = block.step(bad, 2 * TS)
    assert second.rejected == "non_finite" and np.array_equal(second.u, np.zeros(3))
    back = block.step(nav(3 * TS), 3 * TS)
    assert back.rejected is None and back.step is not None


def test_a_spacing_other_than_ts_is_named_and_answered_with_the_fallback(block):
    block.step(nav(0), 0)
    wrong = block.step(nav(S), S)  # a 1 s plant against a 10 s MPC
    assert wrong.rejected == "spacing" and block.rejected["spacing"] == 1
    assert "1 s apart" in block.last_problem and "Ts is 10 s" in block.last_problem
    assert block.step(nav(S + TS), S + TS).rejected is None  # spacing right again: solved


def test_the_output_guard_zeroes_a_non_finite_command(block):
    assert np.array_equal(block._guard(np.array([1.0, math.inf, 0.0])), np.zeros(3))
    assert block.non_finite_outputs == 1
    values = block.diagnostics()
    assert values["non_finite_outputs"] == "1"


def test_malformed_messages_are_counted(block):
    block.reject_malformed("navigation/state must have 26 elements")
    assert block.rejected["malformed"] == 1 and "26 elements" in block.last_problem


def test_the_output_guard_keeps_every_command_inside_the_thruster_limits(block, monkeypatch):
    import dataclasses

    s = block.controller.settings
    solve = block.controller.step

    def overshooting(state, ref, *args, **kwargs):  # a controller answer far past the limits
        step = solve(state, ref, *args, **kwargs)
        return dataclasses.replace(step, u=np.array([1e3, -1e3, 1e3]) * s.u_max)

    monkeypatch.setattr(block.controller, "step", overshooting)
    for k in range(3):
        answer = block.step(nav(k * TS), k * TS)
        assert np.array_equal(answer.u, [s.u_max[0], s.u_min[1], s.u_max[2]])
    assert block.clipped_outputs == 3 and block.diagnostics()["clipped_outputs"] == "3"
