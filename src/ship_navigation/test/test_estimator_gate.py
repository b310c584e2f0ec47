"""The EKF never locks itself out: a measurement it cannot believe is not fused (innovation
gate), a run of them restarts it from the measurement, and no input within navigation's
physical bounds leaves it non-finite or lost.  Before, one accepted twist of 26 m/s at
-0.76 rad/s made the filter NaN for good and navigation fell silent (the input fuzzer, CI)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gnc_testkit import CONFIG
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.dynamics import ShipModel
from ship_gnc_model.vessel import load_vessel
from ship_navigation.estimator import ShipEkf
from ship_navigation.navigation_step import PHYSICAL_BOUNDS, thrust_bound
from ship_navigation.settings import navigation_settings
from ship_plant.disturbances import NoiseSettings
from ship_plant.simulator import PlantSimulator

STEP_NS = 10**10  # 10 s
INJECT = 30  # the step of the one wild measurement
FERRY = load_vessel(CONFIG / "vessels" / "ropax_ferry.yaml")


def _estimator_settings():
    return navigation_settings(node_defaults("navigation", CONFIG / "ship_gnc.yaml"), "test").estimator


@pytest.fixture(scope="module")
def voyage():
    """The ferry turning slowly at ~3 m/s, measured with the default noise: 60 steps of 10 s."""
    noise = NoiseSettings(enabled=True, position_sigma_m=0.5, heading_sigma_rad=math.radians(0.5),
                          velocity_sigma_mps=0.05, yaw_rate_sigma_radps=math.radians(0.05))
    sim = PlantSimulator(ShipModel(FERRY), 0.1, np.zeros(9), noise=noise, seed=3)
    measurements = []
    for k in range(60):
        measurements.append(sim.measure())
        sim.advance(np.array([8e5, 1e5 * math.sin(k / 9), 5e6 * math.cos(k / 7)]), 10.0)
    return FERRY, measurements


def _fly(ferry, measurements, settings, wild=None, at: int = INJECT):
    """Estimates of every step; ``wild`` = (which, values) replaces one measurement at step ``at``."""
    ekf = ShipEkf(ferry, settings)
    out = []
    for k, m in enumerate(measurements):
        eta, nu, tau = m.eta.copy(), m.nu.copy(), m.tau.copy()
        if wild is not None and k == at:
            which, values = wild
            eta, nu, tau = (values if which == w else v for w, v in (("pose", eta), ("twist", nu), ("thrust", tau)))
        out.append(np.concatenate(ekf.update(k * STEP_NS, eta, nu, tau)))
    return ekf, np.array(out)


def test_a_twist_far_off_the_prediction_is_not_fused_and_the_prediction_answers(voyage):
    ferry, ms = voyage
    ekf, est = _fly(ferry, ms, _estimator_settings(), ("twist", np.array([26.0, -8.0, -0.76])))
    assert ekf.gated == 1 and ekf.restarts == 0
    truth = ms[INJECT].nu_true
    assert np.all(np.abs(est[INJECT, 3:5] - truth[:2]) < 0.2)  # the prediction, not 26 m/s
    assert np.all(np.isfinite(est))


def test_gated_measurements_in_a_row_restart_the_filter_from_the_measurement(voyage):
    """A ship that really is elsewhere (e.g. a pose source switched to another antenna) is
    not ignored for ever: after ``gate_restart_steps`` gated steps the filter takes it."""
    ferry, ms = voyage
    s = _estimator_settings()
    ekf = ShipEkf(ferry, s)
    shift = np.array([1000.0, -500.0, 0.0])
    for k, m in enumerate(ms[:INJECT + s.gate_restart_steps]):
        eta = m.eta + (shift if k >= INJECT else 0.0)
        out_eta, _ = ekf.update(k * STEP_NS, eta, m.nu, m.tau)
    assert ekf.gated == s.gate_restart_steps and ekf.restarts == 1
    assert np.allclose(out_eta, eta)  # started again from the measurement


def test_without_the_gate_the_same_twist_leaves_the_filter_non_finite(voyage):
    """The counter-example: the gate is what keeps this filter finite (an unbounded gate
    fuses a 34 m/s twist at step 10, and the filter diverges, or its innovation covariance
    turns singular, within a few steps; 18-74 % of such twists at steps 2-20 do); the
    restart is what brings it back."""
    ferry, ms = voyage
    ekf, est = _fly(ferry, ms, replace(_estimator_settings(), innovation_gate_sigma=math.inf),
                    ("twist", np.array([28.4, -19.7, -0.073])), at=10)
    assert ekf.restarts >= 1  # it went non-finite (or singular) and was restarted
    assert np.all(np.isfinite(est))


wild_pose = st.tuples(st.floats(-PHYSICAL_BOUNDS["pose"][0], PHYSICAL_BOUNDS["pose"][0]),
                      st.floats(-PHYSICAL_BOUNDS["pose"][1], PHYSICAL_BOUNDS["pose"][1]),
                      st.floats(-1e6, 1e6)).map(lambda v: ("pose", np.array(v)))
wild_twist = st.tuples(*(st.floats(-b, b) for b in PHYSICAL_BOUNDS["twist"])).map(lambda v: ("twist", np.array(v)))
plausible_twist = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-0.05, 0.05)).map(
    lambda v: ("twist", np.array(v)))  # within the gate early on: fused


_thrust = thrust_bound(FERRY.thrusters.min_force, FERRY.thrusters.max_force)  # what navigation accepts
wild_thrust = st.tuples(*(st.floats(-float(b), float(b)) for b in _thrust)).map(lambda v: ("thrust", np.array(v)))


@settings(max_examples=60, deadline=None)
@given(wild=st.one_of(wild_pose, wild_twist, plausible_twist, wild_thrust), at=st.sampled_from([2, 5, 10, 20, INJECT]))
def test_one_measurement_anywhere_within_the_bounds_navigation_accepts_never_loses_the_filter(voyage, wild, at):
    """One pose, twist or thrust anywhere navigation accepts (NavigationBlock's physical
    bounds), early or late in the filter's life: every later estimate is finite, from 20 steps
    after it the filter is near the ship (25 m, 1.5 m/s), and at the voyage's end back on it.

    What a wrong value the gate lets through costs (measured over 600 tries): a twist or pose
    plausible enough to be fused early, while the current is still uncertain (1 m/s), is
    taken as a current and unlearnt slowly: up to 16 m and 1.04 m/s off 20 steps later, at
    most 2.3 m and 0.10 m/s at the end (from step 30: 0.9 m, 0.02 m/s).  A thrust is the
    filter's input, trusted (physically possible up to the limit: 6 MN for a step moves the
    ferry's speed by ~1.1 m/s): up to 7 m and 0.66 m/s off 20 steps later."""
    ferry, ms = voyage
    ekf, est = _fly(ferry, ms, _estimator_settings(), wild, at)
    assert np.all(np.isfinite(est))
    for k in range(at + 20, len(ms)):
        assert math.hypot(*(est[k, :2] - ms[k].eta_true[:2])) < 25.0, (k, ekf.gated, ekf.restarts)
        assert np.all(np.abs(est[k, 3:5] - ms[k].nu_true[:2]) < 1.5), (k, ekf.gated, ekf.restarts)
    metres, mps = (15.0, 1.0) if wild[0] == "thrust" else (5.0, 0.3)
    end = len(ms) - 1
    assert math.hypot(*(est[end, :2] - ms[end].eta_true[:2])) < metres, (ekf.gated, ekf.restarts)
    assert np.all(np.abs(est[end, 3:5] - ms[end].nu_true[:2]) < mps), (ekf.gated, ekf.restarts)
