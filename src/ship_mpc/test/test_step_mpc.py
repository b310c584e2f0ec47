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


# --- lockstep: guidance's inputs only for the step they name ------------------------------------
def box(half_m=400.0):
    """A corridor (map ENU) around the origin, where nav() puts the ship."""
    return np.array([[-half_m, -half_m], [half_m, -half_m], [half_m, half_m], [-half_m, half_m]])


@pytest.fixture
def exact(ferry):
    """Lockstep on the set-point preset: the corridor's and the speed limit's rules alone (following
    a trajectory, a state waits for its reference path too: its own test below)."""
    settings = controller_settings(ferry, reference_mode="setpoint")
    return MpcBlock(MpcController(ferry, settings), 30 * S, 30 * S, match_exact=True)


def test_lockstep_answers_a_state_with_its_own_steps_corridor_and_speed_limit_only(exact):
    from ship_mpc.mpc_step import Stamped

    for stamp, half in ((0, 300.0), (TS, 350.0)):  # step 0's and (early, as under load) step 1's
        assert exact.offer("corridor", Stamped(stamp, box(half)), 0)
        assert exact.offer("speed_limit", Stamped(stamp, np.array([1.0 + stamp / TS, 0.5])), 0)
    first = exact.inputs(nav(0).nav, None)
    assert first.corridor.stamp_ns == 0 and first.speed_limit.stamp_ns == 0  # not the newest: its own step's
    assert exact.step(first, 0).rejected is None
    second = exact.inputs(nav(TS).nav, None)
    assert second.corridor.stamp_ns == TS and second.speed_limit.value[0] == 2.0
    # outside lockstep the newest answers (its age judged at the step)
    latest = MpcBlock(exact.controller, 30 * S, 30 * S)
    for stamp in (0, TS):
        latest.offer("corridor", Stamped(stamp, box()), 0)
    assert latest.inputs(nav(0).nav, None).corridor.stamp_ns == TS


def test_lockstep_a_state_waits_for_its_steps_input_and_a_missing_one_is_lost_not_taken_from_another_step(exact):
    from ship_mpc.mpc_step import Stamped

    assert not exact.waiting(0)  # nothing from guidance yet: no guidance to wait for
    exact.offer("corridor", Stamped(0, box()), 0)
    assert exact.step(exact.inputs(nav(0).nav, None), 0).rejected is None
    assert exact.waiting(TS) and not exact.waiting(0)  # a corridor came before, step 1's not yet; 0 is a repeat
    exact.offer("corridor", Stamped(TS, box()), TS)
    assert not exact.waiting(TS)
    assert exact.step(exact.inputs(nav(TS).nav, None), TS).rejected is None
    # step 2's never came (the state was answered when a newer one arrived): lost, not step 1's
    answer = exact.step(exact.inputs(nav(2 * TS).nav, None), 2 * TS)
    assert answer.rejected == "corridor_lost"


def test_lockstep_a_corridor_for_no_step_it_can_answer_is_refused_counted_and_never_waited_on(exact):
    from ship_mpc.mpc_step import Stamped

    exact.offer("corridor", Stamped(0, box()), 0)
    exact.step(exact.inputs(nav(0).nav, None), 0)
    assert not exact.offer("corridor", Stamped(TS // 2, box()), TS)  # between two steps
    assert not exact.offer("corridor", Stamped(1000 * TS, box()), TS)  # far beyond the clock
    assert exact.rejected["corridor_no_step"] == 2
    assert not exact.offer("corridor", Stamped(-TS, box()), TS)  # before the step answered
    assert exact.rejected["corridor_out_of_order"] == 1
    assert exact.waiting(TS)  # step 1 still waits for step 1's corridor, for nothing refused
    exact.offer("corridor", Stamped(TS, box()), TS)
    assert not exact.waiting(TS) and exact.inputs(nav(TS).nav, None).corridor.stamp_ns == TS


def test_lockstep_following_a_trajectory_a_state_waits_for_its_steps_reference_path(ferry):
    """guidance sends the reference path after the reference (off the loop's critical path):
    once anything came from guidance, a state waits for its own step's path too."""
    from ship_mpc.mpc_step import Stamped

    block = MpcBlock(MpcController(ferry, controller_settings(ferry, reference_mode="trajectory")), 30 * S, 30 * S,
                     match_exact=True)
    assert not block.waiting(0)  # no guidance: nothing to wait for (a fixed-reference experiment)
    block.offer("speed_limit", Stamped(0, np.array([2.0, 0.5])), 0)
    assert block.waiting(0)  # guidance is there: its step-0 path has not come yet
    path = np.column_stack([np.arange(21) * 10.0, np.linspace(0.0, 100.0, 21), np.zeros(21), np.zeros(21)])
    block.offer("reference_path", Stamped(0, path), 0)
    assert not block.waiting(0)
    assert block.inputs(nav(0).nav, None).reference_path.stamp_ns == 0
    # guidance known to be there (the node saw the path's publisher): the very first state waits too
    first = MpcBlock(MpcController(ferry, controller_settings(ferry, reference_mode="trajectory")), 30 * S, 30 * S,
                     match_exact=True, guidance_expected=True)
    assert first.waiting(0)
    first.offer("reference_path", Stamped(0, path), 0)
    assert not first.waiting(0)
    # on the set-point preset no path is waited for
    assert not MpcBlock(MpcController(ferry, controller_settings(ferry, reference_mode="setpoint")), 30 * S, 30 * S,
                        match_exact=True, guidance_expected=True).waiting(0)
