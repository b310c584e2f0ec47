"""Guidance's step object without ROS: every per-step rule directly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_testkit import CONFIG
from ship_gnc_common import frames
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_common.stamps import TIME_MAX_NS
from ship_guidance.guidance_step import GuidanceBlock, PoseInput, TwistInput
from ship_guidance.mission import build_mission

S = 1_000_000_000
TOL = 30 * S


@pytest.fixture(scope="module")
def mission():
    return build_mission({**node_defaults("guidance", CONFIG / "ship_gnc.yaml"), "scenario": "south_harbour"}, "test")


def all_numbers_finite(values: dict[str, str]) -> bool:
    """Every value that reads as a number is finite ('nan', 'inf' read as numbers)."""
    numbers = []
    for text in values.values():
        try:
            numbers.append(float(text))
        except ValueError:
            continue
    return all(math.isfinite(v) for v in numbers)


def pose_at(stamp_ns, x, y, yaw, frame="map"):
    return PoseInput(stamp_ns, frame, frames.pose_enu_to_ned(x, y, yaw))


def start_pose(mission, stamp_ns):
    x, y, yaw = mission.scenario.start
    return pose_at(stamp_ns, x, y, yaw)


def test_a_repeated_stamp_gets_the_same_reference_and_advances_nothing(mission):
    block = GuidanceBlock(mission, TOL)
    first = block.step_pose(start_pose(mission, 0), 0)
    again = block.step_pose(pose_at(0, 1e5, 1e5, 0.0), 0)  # same stamp, other content: a repeat
    assert again.repeat and np.array_equal(again.eta_ref, first.eta_ref)
    assert block.last_pose == tuple(float(v) for v in mission.scenario.start)


def test_stale_future_and_out_of_range_stamps_are_rejected_and_never_become_the_step(mission):
    block = GuidanceBlock(mission, TOL)
    assert block.step_pose(start_pose(mission, 20 * S), 20 * S) is not None
    assert block.step_pose(start_pose(mission, 10 * S), 20 * S) is None
    assert block.step_pose(start_pose(mission, 1000 * S), 30 * S) is None
    assert block.step_pose(start_pose(mission, TIME_MAX_NS + 1), 30 * S) is None
    assert block.step_pose(start_pose(mission, -1), 30 * S) is None
    assert dict(block.rejected) == {"pose_stale": 1, "pose_future": 1, "pose_out_of_range": 2}
    # the next real step is served: the future stamp did not become the reference time
    out = block.step_pose(start_pose(mission, 30 * S), 30 * S)
    assert out is not None and out.stamp_ns == 30 * S and not out.repeat
    # within the tolerance is accepted (the clock may lag the step it is told about)
    assert block.step_pose(start_pose(mission, 50 * S), 30 * S) is not None


def test_non_finite_and_wrong_frame_poses_are_rejected(mission):
    block = GuidanceBlock(mission, TOL)
    assert block.step_pose(PoseInput(0, "map", np.array([math.nan, 0.0, 0.0])), 0) is None
    assert block.step_pose(start_pose(mission, 0).__class__(0, "odom", np.zeros(3)), 0) is None
    assert dict(block.rejected) == {"pose_non_finite": 1, "pose_wrong_frame": 1}
    assert block.last_reference is None


@pytest.mark.parametrize("value", [1e308, -1e308, 1.7e308])
def test_a_finite_huge_pose_never_gives_a_non_finite_reference_or_diagnostic(mission, value):
    block = GuidanceBlock(mission, TOL)
    out = block.step_pose(pose_at(0, value, value, 0.0), 0)
    assert out is not None and np.all(np.isfinite(out.eta_ref))
    assert all_numbers_finite(block.diagnostics())


def test_start_up_diagnostics_are_finite(mission):
    values = GuidanceBlock(mission, TOL).diagnostics()
    assert math.isfinite(float(values["distance_to_go_m"]))
    assert values["mission_state"] == "underway"


def test_docked_is_stamped_with_the_sim_time_the_criterion_was_met(mission):
    block = GuidanceBlock(mission, TOL)
    block.switcher.active = len(block.switcher.waypoints) - 1  # on the final leg
    berth = block.switcher.waypoints[-1]
    hold_s = block.switcher.docking.hold_s
    states = []
    for k in range(10):
        stamp = (100 + 10 * k) * S
        block.step_pose(pose_at(stamp, berth.x_m + 1.0, berth.y_m, berth.yaw_rad), stamp)
        # a twist of another step is ignored
        assert block.step_twist(TwistInput(stamp + 1, "base_link", np.zeros(3))) is None
        changed = block.step_twist(TwistInput(stamp, "base_link", np.array([0.05, 0.0, 0.0])))
        if changed is not None:
            states.append(changed)
    assert len(states) == 1 and states[0].state == "docked"
    assert states[0].since_s == pytest.approx(100 + math.ceil(hold_s / 10) * 10)
    assert block.mission_state is states[0]


def test_twist_rules(mission):
    block = GuidanceBlock(mission, TOL)
    block.step_pose(start_pose(mission, 0), 0)
    assert block.step_twist(TwistInput(0, "base_link", np.array([math.nan, 0, 0]))) is None
    assert block.step_twist(TwistInput(0, "map", np.zeros(3))) is None
    assert dict(block.rejected) == {"twist_non_finite": 1, "twist_wrong_frame": 1}


def test_a_thrust_need_is_judged_by_guidance_at_the_needs_own_step(mission):
    """The need of step k arriving after guidance answered step k + 1 (as it may under load)
    is judged against step k's pose and active waypoint, as in the direct run; a need of a
    step guidance never answered is refused and counted (one step's need confirms the abort
    here: how many in a row it takes is test_trust_inputs.py's)."""
    from dataclasses import replace

    from ship_guidance.safety import SafetyMonitor, safety_settings

    def block():
        settings = safety_settings(node_defaults("guidance", CONFIG / "ship_gnc.yaml"), "test", mission.scenario)
        settings = replace(settings, abort_confirm_steps=1)
        v = mission.vessel
        safety = SafetyMonitor(settings, mission.scenario.harbour, mission.route.waypoints, v.length_m, v.beam_m,
                               np.array(v.thrusters.min_force), np.array(v.thrusters.max_force), v.damping_matrix)
        return GuidanceBlock(mission, TOL, safety=safety)

    wps = mission.route.waypoints
    need = np.array(mission.vessel.thrusters.max_force, dtype=float) * np.array([0.0, 0.99, 0.0])
    early, late = block(), block()
    for b in (early, late):
        b.switcher.active = len(wps) - 1  # on the berth leg: the need is checked
        b.step_pose(pose_at(10 * S, wps[-2].x_m, wps[-2].y_m, wps[-2].yaw_rad), 10 * S)
    on_time = early.step_thrust_need(need, 10 * S)  # before step 20: as the direct run orders it
    late.step_pose(pose_at(20 * S, wps[-1].x_m, wps[-1].y_m, wps[-1].yaw_rad), 20 * S)
    after = late.step_thrust_need(need, 10 * S)  # after guidance moved on to step 20
    assert on_time is not None and after is not None and on_time.stamp_ns == after.stamp_ns == 10 * S
    assert early.safety.aborted.stand_off == late.safety.aborted.stand_off  # from step 10's pose
    other = block()
    other.step_pose(start_pose(mission, 10 * S), 10 * S)
    assert other.step_thrust_need(need, 5 * S) is None and other.rejected["thrust_need_no_step"] == 1


def test_a_twist_before_its_pose_is_judged_for_its_own_step(mission):
    block = GuidanceBlock(mission, TOL)
    block.switcher.active = len(block.switcher.waypoints) - 1
    berth = block.switcher.waypoints[-1]
    changes = []
    for k in range(10):
        stamp = (100 + 10 * k) * S
        assert block.step_twist(TwistInput(stamp, "base_link", np.array([0.05, 0.0, 0.0]))) is None  # pose not yet
        block.step_pose(pose_at(stamp, berth.x_m + 1.0, berth.y_m, berth.yaw_rad), stamp)
        changed = block.step_held_twist()
        if changed is not None:
            changes.append(changed)
    in_order = GuidanceBlock(mission, TOL)  # the same steps, twist after pose
    in_order.switcher.active = len(in_order.switcher.waypoints) - 1
    for k in range(10):
        stamp = (100 + 10 * k) * S
        in_order.step_pose(pose_at(stamp, berth.x_m + 1.0, berth.y_m, berth.yaw_rad), stamp)
        in_order.step_twist(TwistInput(stamp, "base_link", np.array([0.05, 0.0, 0.0])))
    assert len(changes) == 1 and changes[0] == in_order.mission_state
    assert block.step_held_twist() is None  # judged once
