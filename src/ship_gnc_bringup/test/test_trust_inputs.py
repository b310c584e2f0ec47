"""Inputs checked against the ship, outcomes from the run's own judgement, parameters bounded
by physics (issue 18, items 2-4 and 6), without ROS.

Each named attack of the issue is a case here, and seeded generators (a seed from the clock,
printed; ``TRUST_SEED=<n>`` replays) draw new corridors, claims and parameter values each run,
so the rules are tested rather than the examples.
"""

from __future__ import annotations

import math
import os
import random
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from gnc_testkit import REPO
from ship_gnc_bringup.run_end import RunEnd
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.nav_state import NavState
from ship_gnc_common.param_specs import MAX_HORIZON_STEPS, SPECS
from ship_gnc_run.outcome import BerthCheck, HullJudge
from ship_gnc_sim.experiments import controller_settings
from ship_mpc.controller import MpcController
from ship_mpc.corridor_check import HULL_OUTSIDE_TOLERANCE_M
from ship_mpc.mpc_step import FALLBACK_STREAK_LIMIT, MpcBlock, MpcInput, Stamped

SEED = int(os.environ.get("TRUST_SEED", time.time_ns() % 2**32))
S = 1_000_000_000
TS = 10 * S


@pytest.fixture
def block(ferry):
    return MpcBlock(MpcController(ferry, controller_settings(ferry)), 30 * S, 30 * S)


def nav(stamp_ns, pose_b=(0.0, 0.0, 0.0)):
    state = np.zeros(18)
    state[9:12] = pose_b
    return NavState(state, np.array([50.0, 10.0, 0.1]), np.zeros(3), stamp_ns)


def square(cx, cy, half):
    """A square corridor (map ENU) centred at (cx east, cy north); the ship sits at the origin."""
    return np.array([[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half]])


# ---- item 3: a corridor must hold the ship's hull, a speed limit has a floor ----------------

def test_a_corridor_5_km_away_is_refused_and_named(block):
    far = Stamped(0, square(5000.0, 0.0, 300.0))
    answer = block.step(MpcInput(nav(0), corridor=far), 0)
    assert answer.rejected == "corridor_off_hull" and block.rejected["corridor_off_hull"] == 1
    assert block.last_off_hull_m > 4000.0
    near = Stamped(TS, square(0.0, 0.0, 400.0))
    answer = block.step(MpcInput(nav(TS), corridor=near), TS)
    assert answer.rejected is None and answer.step is not None


@pytest.mark.parametrize("case", range(40))
def test_generated_corridors_are_refused_exactly_when_they_miss_the_hull(ferry, case):
    rng = random.Random(SEED * 1000 + case)
    print(f"TRUST_SEED={SEED} case {case}")
    block = MpcBlock(MpcController(ferry, controller_settings(ferry)), 30 * S, 30 * S)
    half = rng.uniform(150.0, 800.0)
    distance = rng.choice([0.0, rng.uniform(0.0, 100.0), rng.uniform(half + 300.0, 1e5)])
    angle = rng.uniform(0.0, math.tau)
    corridor = square(distance * math.cos(angle), distance * math.sin(angle), half)
    answer = block.step(MpcInput(nav(0), corridor=Stamped(0, corridor)), 0)
    # the hull (ferry ~ 190 m x 30 m at the origin) lies within 100 m of the origin
    reach = math.hypot(0.5 * ferry.length_m, 0.5 * ferry.beam_m)
    inside = max(abs(distance * math.cos(angle)), abs(distance * math.sin(angle))) + reach <= half
    far = max(abs(distance * math.cos(angle)), abs(distance * math.sin(angle))) - half > \
        reach + HULL_OUTSIDE_TOLERANCE_M + ferry.beam_m
    if inside:
        assert answer.rejected is None, (distance, half)
    if far:
        assert answer.rejected == "corridor_off_hull", (distance, half)


def test_the_corridor_tolerance_is_the_mpc_parameter_with_its_config_default(ferry):
    """constraints.corridor_hull_tolerance_m / _beams (config defaults 10 m + 1 beam) decide:
    a corridor that cuts through the hull is refused at 0 m + 0 beams (how far the hull stands
    out is kept), accepted with a tolerance just above that distance, refused just below it;
    the parameter's range is refused beyond its ceiling."""
    from dataclasses import replace

    from ship_gnc_common.stack_config import node_defaults

    defaults = node_defaults("mpc")
    assert (defaults["constraints.corridor_hull_tolerance_m"], defaults["constraints.corridor_hull_tolerance_beams"]) \
        == (HULL_OUTSIDE_TOLERANCE_M, 1.0)
    settings = controller_settings(ferry)
    assert (settings.corridor_hull_tolerance_m, settings.corridor_hull_tolerance_beams) == (10.0, 1.0)
    corridor = Stamped(0, np.array([[-300.0, -300.0], [300.0, -300.0], [300.0, 30.0], [-300.0, 30.0]]))

    def answer(tolerance_m: float, beams: float = 0.0):
        mpc = MpcBlock(MpcController(ferry, replace(settings, corridor_hull_tolerance_m=tolerance_m,
                                                    corridor_hull_tolerance_beams=beams)), 30 * S, 30 * S)
        return mpc, mpc.step(MpcInput(nav(0), corridor=corridor), 0)

    mpc, first = answer(0.0)
    assert first.rejected == "corridor_off_hull"
    outside = mpc.last_off_hull_m
    assert 0.0 < outside < 200.0
    assert answer(outside + 0.5)[1].rejected is None
    assert answer(outside - 0.5)[1].rejected == "corridor_off_hull"
    beam = 2.0 * float(np.abs(settings.hull_points_body[:, 1]).max())  # a beam as the block measures it
    assert answer(0.0, (outside + 0.5) / beam)[1].rejected is None
    assert answer(0.0, (outside - 0.5) / beam)[1].rejected == "corridor_off_hull"
    for name, bad in (("constraints.corridor_hull_tolerance_m", 101.0),
                      ("constraints.corridor_hull_tolerance_beams", -1.0)):
        assert SPECS["mpc"][name].problem(bad), name


def test_a_corridor_or_speed_limit_older_than_the_answered_step_is_refused_not_waited_on(block):
    block.step(MpcInput(nav(5 * TS)), 5 * TS)
    held = Stamped(5 * TS, square(0.0, 0.0, 400.0))
    assert block.admit("corridor", None, held)
    assert not block.admit("corridor", held, Stamped(0, square(0.0, 0.0, 400.0)))  # stamped 0
    assert not block.admit("speed_limit", None, Stamped(0, np.array([1.0, 1.0])))
    assert block.rejected["corridor_out_of_order"] == 1 and block.rejected["speed_limit_out_of_order"] == 1
    assert block.admit("corridor", held, Stamped(6 * TS, square(0.0, 0.0, 400.0)))


@pytest.mark.parametrize("limit", [1e-300, 0.0, 0.009, -1.0, math.nan])
def test_a_speed_limit_below_the_floor_is_malformed(block, limit):
    answer = block.step(MpcInput(nav(0), speed_limit=Stamped(0, np.array([limit, 1.0]))), 0)
    assert answer.rejected in ("speed_limit_malformed", "speed_limit_non_finite")


def test_a_speed_limit_at_the_floor_is_a_limit(block):
    answer = block.step(MpcInput(nav(0), speed_limit=Stamped(0, np.array([0.01, 0.5]))), 0)
    assert answer.rejected is None


# ---- item 3: a thrust need stamped 0 does not skip the abort hold --------------------------

@pytest.fixture(scope="module")
def guidance():
    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import DirectSimulator

    return DirectSimulator(stack_parameters("south_harbour")).guidance


def test_a_thrust_need_stamped_0_or_beyond_physics_never_aborts(guidance):
    from ship_gnc_common.frames import pose_enu_to_ned
    from ship_guidance.guidance_step import PoseInput

    guidance.switcher.active = len(guidance.switcher.waypoints) - 1  # on the berth leg: needs are checked
    start = guidance.mission.scenario.start  # the step of 1000 s answered there: its needs are judged by it
    assert guidance.step_pose(PoseInput(1000 * S, "map", pose_enu_to_ned(*start)), 1000 * S) is not None
    huge = np.array(guidance.safety.u_max) * 0.99 * 2.0
    assert guidance.step_thrust_need(huge, 0) is None  # stamped 0: 1000 s before the step
    assert guidance.rejected["thrust_need_stale"] == 1
    assert guidance.step_thrust_need(np.array([1e300, 0.0, 0.0]), 1000 * S) is None
    assert guidance.rejected["thrust_need_out_of_range"] == 1
    assert guidance.mission_state.state == "underway"
    confirm = guidance.safety.settings.abort_confirm_steps
    assert confirm >= 2  # the default: one message cannot abort
    assert guidance.step_thrust_need(huge, 1000 * S) is None  # the same need, stamped with the step: one of `confirm`
    for k in range(1, confirm):  # the need on every step in a row: the abort
        t = (1000 + 10 * k) * S
        assert guidance.step_pose(PoseInput(t, "map", pose_enu_to_ned(*start)), t) is not None
        change = guidance.step_thrust_need(huge, t)
        assert (change is None) == (k < confirm - 1), k
    assert change.state == "aborted" and change.stamp_ns == t
    assert not guidance.abort_held(t + 1)


def test_one_foreign_thrust_need_per_step_never_aborts():
    """The fuzzer's attack on the block: needs of three limits, stamped with the steps, from
    a process that is not the MPC.  Where the MPC's own need of a step is within the share,
    the step does not ask for the abort (the two disagree); a step with no need breaks the
    streak; only `abort.confirm_steps` steps in a row whose every need asks for it abort."""
    from ship_gnc_common.frames import pose_enu_to_ned
    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import DirectSimulator
    from ship_guidance.guidance_step import PoseInput

    guidance = DirectSimulator(stack_parameters("south_harbour")).guidance
    start = guidance.mission.scenario.start
    huge, calm = np.array(guidance.safety.u_max) * 3.0, np.array(guidance.safety.u_max) * 0.1
    confirm = guidance.safety.settings.abort_confirm_steps
    pattern = []
    for k in range(4 * confirm):
        t = (1000 + 10 * k) * S
        assert guidance.step_pose(PoseInput(t, "map", pose_enu_to_ned(*start)), t) is not None
        if k % 2:  # the MPC's need, then the foreign one
            assert guidance.step_thrust_need(calm, t) is None
        if k % 3 != 2:  # every third step: no need at all
            assert guidance.step_thrust_need(huge, t) is None
        pattern.append(guidance.mission_state.state)
    assert set(pattern) == {"underway"}
    for k in range(4 * confirm, 5 * confirm):  # then only ever beyond the share: the abort, on the last
        t = (1000 + 10 * k) * S
        guidance.step_pose(PoseInput(t, "map", pose_enu_to_ned(*start)), t)
        change = guidance.step_thrust_need(huge, t)
    assert change is not None and change.state == "aborted"


# ---- item 2: docked only as the ground truth bears it out ----------------------------------

def run_end(ferry_length=190.0, beam=30.0, berth=(0.0, 0.0, 0.0)):
    from shapely.geometry import MultiPolygon

    judge = HullJudge(MultiPolygon(), [], ferry_length, beam)
    return RunEnd(judge, 3000.0, 600.0, berth=BerthCheck(*berth, 5.0, math.radians(5.0)))


def test_a_docked_claim_2_7_km_from_the_berth_ends_nothing():
    end = run_end()
    end.mission("docked", 0.0)
    for k in range(1, 50):
        end.truth(10.0 * k, 2700.0, 0.0, 0.0)
    assert not end.ended and end.unconfirmed_docked == 1
    end.truth(500.0, 1.0, 1.0, 0.01)  # the ship reaches the berth: the claim is borne out there
    assert end.ended and end.kind == "docked" and end.ended_at_s == 500.0


@pytest.mark.parametrize("case", range(60))
def test_generated_claims_end_docked_only_on_a_step_whose_truth_is_within_tolerance(case):
    rng = random.Random(SEED * 7 + case)
    print(f"TRUST_SEED={SEED} case {case}")
    end = run_end()
    truths = []
    claim_at = rng.randrange(0, 40) * 10.0
    claim_first = rng.random() < 0.5
    if claim_first:
        end.mission("docked", claim_at)
    for k in range(40):
        near = rng.random() < 0.3
        x = rng.uniform(-4.0, 4.0) if near else rng.uniform(-3000.0, 3000.0)
        yaw = rng.uniform(-0.05, 0.05) if near else rng.uniform(-3.0, 3.0)
        truths.append((10.0 * k, x, 0.0, yaw))
        end.truth(10.0 * k, x, 0.0, yaw)
    if not claim_first:
        end.mission("docked", claim_at)
    expected = next((t for t, x, y, yaw in truths if t >= claim_at and end.berth.within(x, y, yaw)), None)
    if expected is None:
        assert not end.ended
    else:
        assert end.kind == "docked" and end.ended_at_s == expected


# ---- item 4: parameters bounded by physics, live sets tried, fallback streaks named ---------

def test_every_number_has_a_physical_ceiling():
    for section, specs in SPECS.items():
        for name, spec in specs.items():
            if spec.kind in ("float", "float[]", "int"):
                assert spec.high is not None and math.isfinite(spec.high), (section, name)


@pytest.mark.parametrize(("section", "name"), [("mpc", "scaled.slack_linear"), ("guidance", "lookahead_m")])
def test_the_issues_huge_values_are_refused_with_the_range(section, name):
    problem = SPECS[section][name].problem(1e308)
    assert problem and "<=" in problem


def test_generated_values_beyond_the_ceiling_are_refused_and_within_accepted():
    rng = random.Random(SEED)
    print(f"TRUST_SEED={SEED}")
    for section, specs in SPECS.items():
        for name, spec in specs.items():
            if spec.kind not in ("float", "int"):
                continue
            over = spec.high * rng.uniform(1.01, 1e6) if spec.high > 0 else spec.high + rng.uniform(1.0, 1e6)
            value = int(math.ceil(over)) + 1 if spec.kind == "int" else over
            assert spec.problem(value), (section, name, value)
            assert spec.problem(spec.high) is None, (section, name)


def test_a_live_weight_set_that_breaks_the_solve_is_refused_after_one_trial(ferry, block):
    from dataclasses import replace

    block.step(MpcInput(nav(0)), 0)
    settings = controller_settings(ferry)
    broken = MpcController(ferry, replace(settings, slack_linear=1e308))
    assert block.trial_problem(broken) is not None
    assert block.trial_problem(MpcController(ferry, settings)) is None
    assert block.controller is not broken  # trying it changed nothing


def test_a_fallback_streak_is_a_failure_named_with_its_reason(block):
    bad = NavState(np.full(18, math.nan), np.zeros(3), np.zeros(3), 0)
    for k in range(FALLBACK_STREAK_LIMIT - 1):
        block.step(MpcInput(NavState(bad.state, bad.reference_b, bad.origin_ned, k * TS)), k * TS)
    assert block.failure() is None
    block.step(MpcInput(NavState(bad.state, bad.reference_b, bad.origin_ned, 10 * TS)), 10 * TS)
    assert block.failure() is not None and "non_finite" in block.failure()
    assert block.diagnostics()["fallback_streak_max"] == str(FALLBACK_STREAK_LIMIT)


# ---- item 6: size-like keys at the check, signs of vessel coefficients -------------------------

def scenario_file(tmp_path, **sections):
    doc = yaml.safe_load((REPO / "config" / "scenarios" / "open_water_step.yaml").read_text())
    body = doc["scenario"]
    body["map"] = str(REPO / "config" / "maps" / Path(body["map"]).name)
    for key, value in sections.items():
        body[key] = value
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(("mpc", "key"), [
    ({"horizon_steps": 1_000_000}, "scenario.mpc.horizon_steps"),
    ({"min_horizon_s": 900_000.0}, "scenario.mpc.min_horizon_s"),
    ({"constraints.obstacle.rows_per_step": 10_000}, "scenario.mpc.constraints.obstacle.rows_per_step"),
    ({"daqp.iter_limit": 2**31 - 1}, "scenario.mpc.daqp.iter_limit"),
])
def test_size_like_keys_are_refused_at_the_check_in_one_line(tmp_path, mpc, key):
    from ship_gnc_run.stack import check_run_inputs

    started = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        check_run_inputs(scenario_file(tmp_path, mpc=mpc))
    assert info.value.key == key, str(info.value)
    assert "\n" not in str(info.value)
    assert time.perf_counter() - started < 60.0  # refused, not built (a MemoryError took minutes)


@pytest.mark.parametrize("guidance", [{"corridor.max_cuts": 10**6}, {"turning_candidates": 100_000},
                                      {"connect_neighbours": 100_000}])
def test_guidance_size_keys_are_refused_at_the_check(tmp_path, guidance):
    from ship_gnc_run.stack import check_run_inputs

    with pytest.raises(ConfigError) as info:
        check_run_inputs(scenario_file(tmp_path, guidance=guidance))
    assert info.value.key == f"scenario.guidance.{next(iter(guidance))}", str(info.value)


@pytest.mark.parametrize(("guidance", "mpc", "refused"), [
    ({"corridor.max_half_width_m": 5.0}, {}, True),  # collided at 1370 s on South Harbour
    ({"corridor.max_half_width_m": 8.0}, {}, False),  # at the MPC's 8 m margin: docked (5760 s)
    ({"corridor.max_half_width_m": 12.0}, {"constraints.obstacle.margin_max_m": 20.0}, True),
    ({"corridor.max_half_width_m": 5.0}, {"constraints.obstacle.enabled": False}, False),  # no rows to hold
])
def test_a_corridor_narrower_than_the_mpcs_margin_is_refused_at_the_check(tmp_path, guidance, mpc, refused):
    from ship_gnc_run.stack import check_run_inputs

    path = scenario_file(tmp_path, guidance=guidance, mpc=mpc)
    if refused:
        with pytest.raises(ConfigError) as info:
            check_run_inputs(path)
        assert info.value.key == "scenario.guidance.corridor.max_half_width_m", str(info.value)
        assert "margin_max_m" in str(info.value) and "\n" not in str(info.value)
    else:
        check_run_inputs(path)  # accepted: raises nothing


def test_max_horizon_is_a_real_limit_the_default_is_far_below():
    assert SPECS["mpc"]["horizon_steps"].high == MAX_HORIZON_STEPS


@pytest.mark.parametrize("key", ["cx", "cy"])
def test_a_negative_windage_coefficient_is_refused(tmp_path, key):
    from ship_gnc_model.vessel import load_vessel

    doc = yaml.safe_load((REPO / "config" / "vessels" / "ropax_ferry.yaml").read_text())
    doc["vessel"]["windage"][key] = {"value": -0.7, "unit": "1"}
    path = tmp_path / "vessel.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as info:
        load_vessel(path)
    assert info.value.key == f"vessel.windage.{key}" and "not negative" in str(info.value)


def test_the_run_names_an_mpc_fallback_streak():
    """``ship-gnc run``'s rule on the MPC's diagnostics: a status whose ``fallback_streak_max``
    reaches FALLBACK_STREAK_LIMIT stops the run as ``node failed`` with the reason; one step
    short, or another node's status, stops nothing."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from ship_gnc_bringup.cli import FALLBACK_STREAK_WORDS, _check_mpc_fallbacks
    from ship_gnc_bringup.run_monitor import RunStopped
    from ship_mpc.mpc_step import FALLBACK_STREAK_LIMIT

    def array(name: str, streak: int) -> DiagnosticArray:
        values = [KeyValue(key="fallback_streak_max", value=str(streak)),
                  KeyValue(key="fallback_streak_why", value="QP zero (exitflag -4)")]
        return DiagnosticArray(status=[DiagnosticStatus(name=name, values=values)])

    _check_mpc_fallbacks([array("mpc: step", FALLBACK_STREAK_LIMIT - 1), array("guidance", 99)])
    with pytest.raises(RunStopped) as info:
        _check_mpc_fallbacks([array("mpc: step", FALLBACK_STREAK_LIMIT)])
    assert FALLBACK_STREAK_WORDS in str(info.value) and "exitflag -4" in str(info.value)
