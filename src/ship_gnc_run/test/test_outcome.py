"""The outcome table and the hull judge (pure: no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from ship_gnc_model.hull import hull_polygon
from ship_gnc_run.outcome import (
    EXIT_CODES,
    Contact,
    HullJudge,
    exit_code,
    final_outcome,
)

LAND = Polygon([(200, -500), (600, -500), (600, 500), (200, 500)])
QUAY = LineString([(-300, 100), (-100, 100)])
L, B = 100.0, 20.0


def touches(geom) -> bool:
    return geom.intersects(LAND) or geom.intersects(QUAY)


def brute_first_contact(path):
    """First step whose hull, or the hull swept from the step before, touches (no skipping)."""
    radius = math.hypot(L / 2, B / 2)
    for k, (x, y, yaw) in enumerate(path):
        hull = hull_polygon(x, y, yaw, L, B)
        if touches(hull):
            return k
        if k:
            px, py, pyaw = path[k - 1]
            turn = abs(math.remainder(yaw - pyaw, math.tau))
            before = hull_polygon(px, py, pyaw, L, B)
            chord = hull.centroid.distance(before.centroid)
            swept = hull.union(before).convex_hull.buffer((radius * turn + chord) * turn / 8)
            if touches(swept):
                return k
    return None


def random_walk(seed: int, speed: float, turn: float, steps: int) -> list[tuple[float, float, float]]:
    """Poses (x, y, yaw) of a random walk from a free start, ``speed`` m a step, turning up to ``turn``."""
    rng = np.random.default_rng(seed)
    x, y, yaw = -150.0, -100.0, float(rng.uniform(-math.pi, math.pi))
    path = []
    for _ in range(steps):
        yaw += turn * rng.uniform(0.0, 1.0)
        x += speed * math.cos(yaw)
        y += speed * math.sin(yaw)
        path.append((x, y, yaw))
    return path


def test_a_contact_between_two_steps_is_found_and_said_so():
    """10 s apart at 3 m/s the hull jumps 30 m: a 10 m stub between two clear poses is hit."""
    stub = LineString([(0.0, -5.0), (0.0, 5.0)])  # a mooring post's line, 20 m clear of either pose
    judge = HullJudge(Polygon(), [stub], L, B)
    assert judge.step(0.0, -70.0, 0.0, 0.0) is None
    assert hull_polygon(70.0, 0.0, 0.0, L, B).distance(stub) > 0.0  # clear at both steps
    contact = judge.step(10.0, 70.0, 0.0, 0.0)
    assert contact is not None and contact.since_s == 0.0 and "between t = 0.0 and 10.0 s" in contact.describe()


@pytest.mark.slow
@settings(max_examples=15, deadline=None)  # each example judges 120 steps against 6,000 fine poses
@given(seed=st.integers(0, 2**31 - 1), speed=st.floats(1.0, 30.0), turn=st.floats(-0.2, 0.2))
def test_the_swept_hull_finds_every_contact_of_a_finely_sampled_path(seed, speed, turn):
    """Poses interpolated 50 times finer between the judged steps (straight in x, y and yaw):
    any contact among them is reported no later than the step that ends its interval."""
    path = random_walk(seed, speed, turn, 120)
    judge = HullJudge(LAND, [QUAY], L, B)
    first = next((k for k, p in enumerate(path) if judge.step(float(k), *p) is not None), None)
    fine = None
    for k in range(1, len(path)):
        (ax, ay, ayaw), (bx, by, byaw) = path[k - 1], path[k]
        if any(touches(hull_polygon(ax + f * (bx - ax), ay + f * (by - ay), ayaw + f * (byaw - ayaw), L, B))
               for f in np.linspace(0.0, 1.0, 51)):
            fine = k
            break
    assume(fine is not None)
    assert first is not None and first <= fine


def test_exit_code_table_is_contract_8():
    assert EXIT_CODES == {"docked": 0, "time limit": 1, "bad input": 2, "node failed": 3, "collision": 4,
                          "aborted": 5, "recorder failed": 6, "interference": 7}
    assert exit_code("collision: the hull touches land at t = 3.0 s") == 4
    assert exit_code("node failed: mpc died") == 3
    with pytest.raises(KeyError):
        exit_code("dockedish")


def test_contact_with_land_and_with_a_quay_is_found_and_named():
    judge = HullJudge(LAND, [QUAY], L, B)
    assert judge.step(0.0, 0.0, 0.0, 0.0) is None
    contact = judge.step(1.0, 200.0 - 0.5 * L + 0.01, 0.0, 0.0)  # the bow just inside the land
    assert contact is not None and contact.obstacle == "land" and contact.t_s == 1.0
    quay_judge = HullJudge(LAND, [QUAY], L, B)
    assert quay_judge.step(0.0, -200.0, 100.0 - 0.5 * B + 0.001, 0.0) is not None
    assert quay_judge.contact.obstacle == "quay 0"


def test_docked_is_never_the_outcome_after_a_contact():
    contact = Contact(5.0, 1.0, 2.0, 0.0, "quay 0")
    outcome, code = final_outcome(contact, docked=True)
    assert code == 4 and outcome.startswith("collision") and "quay 0" in outcome
    assert final_outcome(None, docked=True) == ("docked", 0)
    assert final_outcome(None, docked=False) == ("time limit", 1)
    assert final_outcome(None, docked=False, aborted_reason="surge need 5 MN > 3.4 MN")[1] == 5


def test_a_contact_is_kept_after_the_ship_moves_free_again():
    judge = HullJudge(LAND, [QUAY], L, B)
    judge.step(0.0, 180.0, 0.0, 0.0)
    judge.step(1.0, 0.0, 0.0, 0.0)
    assert judge.touched and judge.contact.t_s == 0.0


def test_a_non_finite_pose_counts_as_contact_never_docked():
    judge = HullJudge(LAND, [QUAY], L, B)
    assert judge.step(2.0, math.nan, 0.0, 0.0).obstacle == "pose not finite"
    assert final_outcome(judge.contact, docked=True)[1] == 4


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), speed=st.floats(0.5, 30.0), turn=st.floats(-0.3, 0.3))
def test_skipping_exact_checks_never_misses_a_contact(seed, speed, turn):
    """Random walks towards land and quay: the judge's first contact step equals the brute
    force polygon test on every step."""
    path = random_walk(seed, speed, turn, 300)
    judge = HullJudge(LAND, [QUAY], L, B)
    first = None
    for k, (px, py, pyaw) in enumerate(path):
        if judge.step(float(k), px, py, pyaw) is not None and first is None:
            first = k
    assert first == brute_first_contact(path)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), speed=st.floats(0.5, 30.0), turn=st.floats(-0.3, 0.3))
def test_skipping_the_swept_hull_when_clear_by_its_reach_changes_nothing(seed, speed, turn):
    """The swept water is built only when the new hull's clearance does not exceed its reach:
    the same contacts (step, since, what) and clearance as a judge that always builds it."""
    path = random_walk(seed, speed, turn, 200)
    fast, always = HullJudge(LAND, [QUAY], L, B), HullJudge(LAND, [QUAY], L, B)
    always._sweep_reach = lambda *args: math.inf
    for k, p in enumerate(path):
        a, b = fast.step(float(k), *p), always.step(float(k), *p)
        assert a == b
    assert fast.min_clearance_m == always.min_clearance_m


@settings(max_examples=60, deadline=None)
@given(d=st.floats(40.0, 120.0), off=st.floats(-15.0, 15.0), angle=st.floats(0.0, math.pi),
       turn=st.floats(-0.3, 0.3))
def test_a_post_passed_between_two_steps_is_found_with_the_skip(d, off, angle, turn):
    """A short post between two poses clear of it: found exactly when the always-swept judge
    finds it (the skip decides on the new pose's clearance, which is positive here)."""
    c, s = 5.0 * math.cos(angle), 5.0 * math.sin(angle)
    post = LineString([(c, s), (-c, -s)])
    fast, always = HullJudge(Polygon(), [post], L, B), HullJudge(Polygon(), [post], L, B)
    always._sweep_reach = lambda *args: math.inf
    poses = [(0.0, -d, off, 0.0), (10.0, d, off, turn)]
    assume(all(hull_polygon(x, y, yaw, L, B).distance(post) > 0.0 for _, x, y, yaw in poses))
    results = [(fast.step(*p), always.step(*p)) for p in poses]
    assert all(a == b for a, b in results)
    assert fast.min_clearance_m == always.min_clearance_m
