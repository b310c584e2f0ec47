"""Navigation block without ROS: state generation (thesis 3.4.2), tf1 (3.25), the EKF."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gnc_testkit import CONFIG
from ship_gnc_common.nav_state import LABELS, NavState, pack, unpack
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.dynamics import ModelOptions, ShipModel
from ship_mpc.linear_model import thruster_model
from ship_navigation.estimator import ShipEkf
from ship_navigation.settings import navigation_settings
from ship_navigation.state_generator import StateGenerator, reference_in_vessel_frame
from ship_plant.disturbances import NoiseSettings
from ship_plant.simulator import PlantSimulator

DEG = math.pi / 180.0
coord = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)
angle = st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False)


def test_first_state_has_zero_deltas_and_eta_b_zero():
    gen = StateGenerator()
    state = gen.update(0, np.array([100.0, 50.0, 0.3]), np.array([1.0, 0.1, 0.01]), np.array([1e6, 0, 0]))
    assert np.array_equal(state[:9], np.zeros(9)) and np.array_equal(state[9:12], np.zeros(3))
    assert np.array_equal(state[12:15], [1.0, 0.1, 0.01]) and state[15] == 1e6


def test_deltas_are_in_the_frame_of_the_current_step():
    gen = StateGenerator()
    gen.update(0, np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([1e6, 0.0, 0.0]))
    # moved 10 m north while turning to heading 90 deg (east): north is now to port (-y)
    state = gen.update(1, np.array([10.0, 0.0, math.pi / 2]), np.array([1.0, 0.0, 0.0]), np.array([1e6, 0.0, 0.0]))
    assert np.allclose(state[:3], [0.0, -10.0, math.pi / 2])
    # body velocity and thrust differences stay in body axes (their dynamics live there)
    assert np.array_equal(state[3:6], [0.0, 0.0, 0.0])
    # thesis 3.4.2 writes d_tau_b = tau_e(k); it is the difference
    assert np.array_equal(state[6:9], [0.0, 0.0, 0.0])


def test_repeated_stamp_returns_the_same_state_without_touching_history():
    gen = StateGenerator()
    gen.update(0, np.zeros(3), np.zeros(3), np.zeros(3))
    first = gen.update(1, np.array([1.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    again = gen.update(1, np.array([999.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    assert np.array_equal(first, again)
    after = gen.update(2, np.array([2.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    assert np.allclose(after[:3], [1.0, 0.0, 0.0])


def test_generated_deltas_satisfy_the_velocity_form_model(ferry):
    """On the linear plant, x(k+1)-x(k) = A (x(k)-x(k-1)) + B du holds for the generated state."""
    model = thruster_model(ferry, 10.0)
    sim = PlantSimulator(ShipModel(ferry, ModelOptions(coriolis=False, quadratic_damping=False)), 0.01, np.zeros(9))
    gen = StateGenerator()
    commands = [np.array([1e6, 1e5, 1e7]), np.array([1.2e6, 0.8e5, 1.5e7]), np.array([1.1e6, 1.2e5, 1.2e7])]
    states = []
    for k, u in enumerate(commands):
        m = sim.measure()
        states.append(gen.update(k, m.eta, m.nu, m.tau))
        sim.advance(u, 10.0)
    m = sim.measure()
    states.append(gen.update(3, m.eta, m.nu, m.tau))
    dx_pred = model.a @ states[2][:9] + model.b @ (commands[2] - commands[1])
    # velocity and thrust differences follow the body-frame linear dynamics exactly; the
    # displacement only to first order in the heading change (frozen-frame model, 2.35)
    assert np.allclose(states[3][3:9], dx_pred[3:9], rtol=1e-6, atol=1e-9)
    assert np.allclose(states[3][:3], dx_pred[:3], rtol=0.02, atol=0.02 * np.max(np.abs(dx_pred[:2])))


@given(coord, coord, angle, coord, coord, angle)
def test_tf1_reference_round_trip(n, e, psi, rn, re, rpsi):
    eta, ref = np.array([n, e, psi]), np.array([rn, re, rpsi])
    ref_b = reference_in_vessel_frame(ref, eta)
    c, s = math.cos(psi), math.sin(psi)
    back = eta[:2] + np.array([c * ref_b[0] - s * ref_b[1], s * ref_b[0] + c * ref_b[1]])
    assert np.allclose(back, ref[:2], atol=1e-6)
    assert abs(math.remainder(psi + ref_b[2] - rpsi, 2 * math.pi)) < 1e-9


def test_reference_ahead_is_positive_x_and_to_starboard_is_positive_y():
    ref_b = reference_in_vessel_frame(np.array([0.0, 100.0, 0.0]), np.array([0.0, 0.0, math.pi / 2]))
    assert np.allclose(ref_b[:2], [100.0, 0.0], atol=1e-9)
    ref_b = reference_in_vessel_frame(np.array([-50.0, 0.0, 0.0]), np.array([0.0, 0.0, math.pi / 2]))
    assert np.allclose(ref_b[:2], [0.0, 50.0], atol=1e-9)  # south is to starboard when heading east


def test_nav_state_pack_unpack_round_trip():
    nav = NavState(np.arange(18.0), np.array([1.0, 2.0, 0.5]), np.array([10.0, 20.0, 1.0]), 12_345_678_901_234)
    back = unpack(pack(nav), list(LABELS))
    assert back.stamp_ns == nav.stamp_ns and np.array_equal(back.state, nav.state)
    assert back.estimates is None  # no estimator: flag 0


def test_nav_state_carries_the_estimates_and_decodes_the_layout_before_them():
    """The estimator's current and bias ride along (flag 1); a 26-element message of the layout
    before them (an older bag) decodes with none; a bad flag or a NaN estimate is refused."""
    from ship_gnc_common.nav_state import LEGACY_LABELS

    est = np.array([0.3, -0.2, 1e5, -2e4, 3e6])
    nav = NavState(np.arange(18.0), np.array([1.0, 2.0, 0.5]), np.array([10.0, 20.0, 1.0]), 5_000_000_000, est)
    data = pack(nav)
    assert np.array_equal(unpack(data, list(LABELS)).estimates, est)
    legacy = data[:24] + data[-2:]
    back = unpack(legacy, list(LEGACY_LABELS))
    assert back.estimates is None and back.stamp_ns == nav.stamp_ns
    with pytest.raises(ValueError):
        unpack(legacy, list(LABELS))  # labels of the other layout
    for i, bad in ((24, 0.5), (26, math.nan)):
        broken = list(data)
        broken[i] = bad
        with pytest.raises(ValueError):
            unpack(broken, list(LABELS))


@pytest.mark.slow
def test_ekf_estimates_better_than_the_raw_measurement(ferry):
    est = navigation_settings(node_defaults("navigation", CONFIG / "ship_gnc.yaml"), "test").estimator
    noise = NoiseSettings(enabled=True, position_sigma_m=0.5, heading_sigma_rad=0.5 * DEG,
                          velocity_sigma_mps=0.05, yaw_rate_sigma_radps=0.05 * DEG)
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.zeros(9), noise=noise, seed=3)
    ekf = ShipEkf(ferry, est)
    est_err, raw_err = [], []
    for k in range(150):
        m = sim.measure()
        eta, nu = ekf.update(k * 10**10, m.eta, m.nu, m.tau)
        if k > 30:
            est_err.append(np.r_[eta[:2] - m.eta_true[:2], nu - m.nu_true])
            raw_err.append(np.r_[m.eta[:2] - m.eta_true[:2], m.nu - m.nu_true])
        sim.advance(np.array([5e5 * math.sin(k / 10), 1e5, 2e7 * math.cos(k / 7)]), 10.0)
    est_rms, raw_rms = np.sqrt(np.mean(np.square(est_err), 0)), np.sqrt(np.mean(np.square(raw_err), 0))
    assert np.all(est_rms < raw_rms), (est_rms, raw_rms)


@pytest.mark.slow
def test_ekf_finds_a_constant_bias(ferry):
    from ship_plant.disturbances import DisturbanceSettings

    est = navigation_settings(node_defaults("navigation", CONFIG / "ship_gnc.yaml"), "test").estimator
    bias = np.array([3e5, -2e5, 1e7])
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.zeros(9), DisturbanceSettings(bias_ned=bias))
    ekf = ShipEkf(ferry, est)
    for k in range(200):
        m = sim.measure()
        ekf.update(k * 10**10, m.eta, m.nu, m.tau)
        sim.advance(-bias * 0.5, 10.0)
    assert np.allclose(ekf.bias, bias, rtol=0.05)


def _turn_in_current(ferry, est, seed: int) -> tuple[float, np.ndarray]:
    """Largest position error (m) of the filter over a run that sails straight, then turns
    ~120 degrees, in a 0.5 m/s current (with measurement noise), and its final current estimate."""
    from ship_plant.disturbances import DisturbanceSettings

    noise = NoiseSettings(enabled=True, position_sigma_m=0.5, heading_sigma_rad=0.5 * DEG,
                          velocity_sigma_mps=0.05, yaw_rate_sigma_radps=0.05 * DEG)
    current = DisturbanceSettings(current_speed_mps=0.5, current_set_toward_rad=math.radians(250.0))
    x0 = np.array([0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sim = PlantSimulator(ShipModel(ferry), 0.1, x0, current, noise=noise, seed=seed)
    ekf = ShipEkf(ferry, est)
    worst = 0.0
    for k in range(160):
        m = sim.measure()
        eta, _ = ekf.update(k * 10**10, m.eta, m.nu, m.tau)
        if k > 40:  # after the filter settled on the straight leg
            worst = max(worst, float(np.hypot(*(eta[:2] - m.eta_true[:2]))))
        turning = 60 <= k < 80
        sim.advance(np.array([5e5, 0.0, 1.5e8 if turning else 0.0]), 10.0)
    return worst, ekf.current


@pytest.mark.slow
def test_ekf_follows_a_turn_in_a_current_and_finds_it(ferry):
    """The current's force turns with the hull; an earth-fixed force alone cannot follow a turn.
    With the current in the filter the estimate stays within a couple of sigma of the truth."""
    import dataclasses

    est = navigation_settings(node_defaults("navigation", CONFIG / "ship_gnc.yaml"), "test").estimator
    force_only = dataclasses.replace(est, current_sigma=1e-9, initial_current_sigma_mps=1e-9)
    toward = math.radians(250.0)
    for seed in (1, 2, 3):
        worst, found = _turn_in_current(ferry, est, seed)
        worst_force, _ = _turn_in_current(ferry, force_only, seed)
        assert worst < 2.0, worst
        assert worst < 0.5 * worst_force, (worst, worst_force)
        assert np.allclose(found, 0.5 * np.array([math.cos(toward), math.sin(toward)]), atol=0.1), found
