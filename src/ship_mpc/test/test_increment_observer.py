"""The MPC's increment observer (ship_mpc/increment_observer.py), tested on its own and inside
the controller: measurement noise on the velocity form's increments, model-consistent tracking,
steady state, bad gains."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ship_gnc_model.dynamics import ShipModel
from ship_gnc_sim.experiments import controller_settings
from ship_mpc.controller import MpcController
from ship_mpc.increment_observer import IncrementObserver
from ship_mpc.linear_model import thruster_model
from ship_navigation.state_generator import StateGenerator
from ship_plant.disturbances import NoiseSettings
from ship_plant.simulator import PlantSimulator

TS = 10.0
NOISE = NoiseSettings(enabled=True, position_sigma_m=0.5, heading_sigma_rad=math.radians(0.5),
                      velocity_sigma_mps=0.05, yaw_rate_sigma_radps=math.radians(0.05))


def plant_increments(ferry, seed: int, steps: int = 120, yaw_share: float = 1.0,
                     move_share: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(noisy increments, true increments, applied command changes) of the ferry under a seeded
    random manoeuvre (thrust a random walk within a fifth of the bounds, its surge and sway steps
    scaled by ``move_share``, the yaw moment's by ``yaw_share``; both 0: a steady run from 1 m/s
    ahead), built by the navigation block's own state generator."""
    rng = np.random.default_rng(seed)
    sim = PlantSimulator(ShipModel(ferry), 0.5, np.array([0, 0, 0, 1.0, 0, 0, 0, 0, 0], dtype=float),
                         noise=NOISE, seed=seed)
    noisy, true = StateGenerator(), StateGenerator()
    bound = np.array(ferry.thrusters.max_force, dtype=float)
    u, u_prev = np.zeros(3), np.zeros(3)
    meas, truth, du = [], [], []
    for k in range(steps):
        m = sim.measure()
        meas.append(noisy.update(k, m.eta, m.nu, m.tau)[:9])
        truth.append(true.update(k, m.eta_true, m.nu_true, m.tau)[:9])
        du.append(u - u_prev)  # the change between the last two commands: what got the ship here
        step = rng.uniform(-0.02, 0.02, 3) * bound * [move_share, move_share, yaw_share]
        u_prev, u = u, np.clip(u + step, -0.2 * bound, 0.2 * bound)
        sim.advance(u, TS)
    return np.array(meas), np.array(truth), np.array(du)


def observer(ferry, pose: float, velocity: float, thrust: float = 1.0) -> IncrementObserver:
    model = thruster_model(ferry, TS)
    return IncrementObserver(model.a, model.b, pose, velocity, thrust)


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_observer_cuts_the_noise_on_pose_and_velocity_increments(ferry, seed):
    """On the plant's own increments with the default measurement noise, the estimate's error
    against the noise-free increments is well under the raw increments' error (RMS over the
    run after the filter's time constant) during a gentle random manoeuvre: below 0.8 of it for
    the position increments (what is left is mostly the linear model's surge damping, worst
    0.64 over 80 seeds), below 0.2 for the velocity ones (worst 0.08)."""
    meas, truth, du = plant_increments(ferry, seed, yaw_share=0.3, move_share=0.3)
    obs = observer(ferry, 0.1, 0.1)
    est = np.array([obs.update(m, d) for m, d in zip(meas, du, strict=True)])
    settle = 20
    for cols, share in ((slice(0, 2), 0.8), (slice(3, 5), 0.2)):
        raw_err = rms(meas[settle:, cols] - truth[settle:, cols])
        assert rms(est[settle:, cols] - truth[settle:, cols]) < share * raw_err


@pytest.mark.parametrize("seed", [3, 11])
def test_without_noise_the_estimate_follows_the_plants_increments(ferry, seed):
    """No noise: the model predicts the increments, so a commanded manoeuvre is hardly delayed:
    the RMS error stays under 5 % (position increments) and 20 % (velocity) of the increments'
    own RMS, and under half a model-free low-pass's of the same gain (the model is the point)."""
    _, truth, du = plant_increments(ferry, seed, yaw_share=0.3)
    obs = observer(ferry, 0.1, 0.1)
    est = np.array([obs.update(t, d) for t, d in zip(truth, du, strict=True)])
    low = [truth[0]]
    for t in truth[1:]:
        low.append(low[-1] + 0.1 * (t - low[-1]))
    low = np.array(low)
    for cols, share in ((slice(0, 2), 0.05), (slice(3, 5), 0.2)):
        error = rms(est[:, cols] - truth[:, cols])
        assert error < share * rms(truth[:, cols])
        assert error < 0.5 * rms(low[:, cols] - truth[:, cols])


def test_unit_gains_pass_the_measured_increments_through(ferry):
    obs = observer(ferry, 1.0, 1.0, 1.0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        dx = rng.normal(size=9)
        assert np.array_equal(obs.update(dx, rng.normal(size=3)), dx)


def test_zero_measured_increments_bring_the_estimate_to_zero(ferry):
    """Steady state: whatever the first increment, the estimate decays to zero (the integral
    action's offset-free property needs it)."""
    obs = observer(ferry, 0.1, 0.1, 0.5)
    obs.update(np.array([5.0, -2.0, 0.01, 0.3, -0.1, 0.001, 1e5, -1e5, 1e7]), np.zeros(3))
    for _ in range(400):
        est = obs.update(np.zeros(9), np.zeros(3))
    assert np.max(np.abs(est)) < 1e-6


@pytest.mark.parametrize("gains", [(0.0, 0.1, 1.0), (0.1, 1.5, 1.0), (0.1, 0.1, math.nan), (-0.2, 0.1, 1.0)])
def test_gains_outside_zero_one_are_refused(ferry, gains):
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        observer(ferry, *gains)
    with pytest.raises(ValueError, match="increment_observer.pose_gain"):
        MpcController(ferry, controller_settings(
            ferry, **{f"increment_observer.{k}_gain": g for k, g in zip(("pose", "velocity", "thrust"), gains,
                                                                        strict=True)}))


def command_spread(ferry, pose: float, velocity: float) -> np.ndarray:
    """Std of the MPC's commands (per DOF) for a ship at rest on its reference whose measured
    increments are pure noise (the differences of white pose and velocity noise)."""
    mpc = MpcController(ferry, controller_settings(ferry, **{"increment_observer.pose_gain": pose,
                                                             "increment_observer.velocity_gain": velocity}))
    rng = np.random.default_rng(7)
    sigma = np.array([0.5, 0.5, math.radians(0.5), 0.05, 0.05, math.radians(0.05)])
    prev = rng.normal(size=6) * sigma
    commands = []
    for _ in range(200):
        now = rng.normal(size=6) * sigma
        state = np.zeros(18)
        state[0:6] = now - prev
        state[12:15] = now[3:6]
        prev = now
        commands.append(mpc.step(state, -now[:3]).u)
    return np.std(np.array(commands), axis=0)


def test_the_observer_calms_the_commands_on_noisy_increments(ferry):
    """The reason it exists: with measured increments (gain 1, the thesis) the controller's
    commands on pure noise spread at least three times wider than with the default gains."""
    raw, filtered = command_spread(ferry, 1.0, 1.0), command_spread(ferry, 0.1, 0.1)
    assert np.all(raw > 3.0 * filtered), (raw, filtered)
