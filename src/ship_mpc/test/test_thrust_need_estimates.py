"""Issue 17 item 4: the thrust need at the berth from the estimator's current and bias,
against the plant's own need at the berth pose (berth heading, nu = 0)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.dynamics import Environment, ShipModel, holding_thrust
from ship_mpc.settings import mpc_settings, thrust_authority, thrust_bounds
from ship_navigation.estimator import ShipEkf
from ship_navigation.settings import navigation_settings
from ship_plant.disturbances import DisturbanceSettings
from ship_plant.simulator import PlantSimulator

CONFIG = Path(__file__).resolve().parents[3] / "config"
DEG = math.pi / 180.0
TS = 10.0


def plant_environment(speed: float, toward_deg: float, wind: float) -> DisturbanceSettings:
    """A current, a wind from 30 deg off the current's set and a small bias (NED)."""
    return DisturbanceSettings(current_speed_mps=speed, current_set_toward_rad=toward_deg * DEG,
                               wind_speed_mps=wind, wind_from_rad=(toward_deg + 210.0) * DEG,
                               bias_ned=np.array([2e4, -1e4, 1e6]))


def test_the_holding_thrust_holds_the_plant_still(ferry):
    """The plant, commanded the holding thrust from rest at a heading, stays there: it is the
    plant's true need (the balance of its own equations at nu = 0)."""
    model = ShipModel(ferry)
    for psi_deg, speed, toward in ((0.0, 0.5, 90.0), (135.0, 0.75, 10.0), (250.0, 0.25, 200.0)):
        dist = plant_environment(speed, toward, 8.0)
        sim = PlantSimulator(model, 0.1, np.zeros(9), disturbances=dist)
        env = Environment(current_ned_mps=(speed * math.cos(toward * DEG), speed * math.sin(toward * DEG)),
                          wind_ned_mps=sim._disturbances.environment().wind_ned_mps, bias_ned=(2e4, -1e4, 1e6))
        need = holding_thrust(model, psi_deg * DEG, env)
        x0 = np.concatenate([[0.0, 0.0, psi_deg * DEG], np.zeros(3), need])
        sim = PlantSimulator(model, 0.1, x0, disturbances=dist)
        sim.advance(need, 60.0)
        m = sim.measure()
        assert np.max(np.abs(m.nu_true[:2])) < 1e-6 and abs(m.nu_true[2]) < 1e-9, m.nu_true
        # and a thrust 10 % off does not
        sim = PlantSimulator(model, 0.1, x0, disturbances=dist)
        sim.advance(0.9 * need, 60.0)
        assert np.max(np.abs(sim.measure().nu_true[:2])) > 1e-3


@pytest.mark.parametrize("berth_deg,speed,toward,scale", [(0.0, 0.5, 90.0, 1.0), (90.0, 0.75, 45.0, 1.0),
                                                          (200.0, 0.25, 300.0, 1.0), (315.0, 0.75, 180.0, 1.0),
                                                          (0.0, 0.75, 90.0, 0.8), (180.0, 0.75, 270.0, 1.2)])
def test_the_need_from_the_estimates_is_the_plants_within_ten_percent(ferry, berth_deg, speed, toward, scale):
    """The ship at the berth heading held by the plant's true need, current, wind 8 m/s and a
    bias on; the estimator (its process model has no wind: the bias takes it) runs 60 steps
    on noise-free measurements, and the need computed from its current and bias at the berth
    pose is the plant's true need, DOF by DOF, within 10 % (plus 1 % of the limit).  With a
    model mismatch (``scale`` on the estimator's and the MPC's damping, 1 / scale on their added
    mass, as the sweep axes set them) the need is computed with the model the estimates were
    made with (settings.thrust_authority), so it still is the plant's."""
    model = ShipModel(ferry)
    dist = plant_environment(speed, toward, 8.0)
    probe = PlantSimulator(model, 0.1, np.zeros(9), disturbances=dist)
    true_env = probe._disturbances.environment()
    psi = berth_deg * DEG
    true_need = holding_thrust(model, psi, true_env)
    params = node_defaults("navigation", CONFIG / "ship_gnc.yaml")
    params.update({"estimator.enabled": True, "estimator.model_damping_scale": scale,
                   "estimator.model_added_mass_scale": 1.0 / scale})
    ekf = ShipEkf(ferry, navigation_settings(params, "test").estimator)
    sim = PlantSimulator(model, 0.1, np.concatenate([[0.0, 0.0, psi], np.zeros(3), true_need]), disturbances=dist)
    for k in range(60):
        m = sim.measure()
        ekf.update(k * 10**10, m.eta, m.nu, m.tau)
        sim.advance(true_need, TS)
    lo, hi = thrust_bounds(ferry)
    mpc_params = node_defaults("mpc", CONFIG / "ship_gnc.yaml")
    mpc_params.update({"model_damping_scale": scale, "model_added_mass_scale": 1.0 / scale})
    authority = thrust_authority(mpc_params, ferry, mpc_settings(mpc_params, ferry, "test"))
    need = authority.from_estimates(np.concatenate([ekf.current, ekf.bias]), psi)
    limit = np.where(true_need >= 0.0, hi, -lo)
    assert np.all(np.abs(need.need - true_need) <= 0.1 * np.abs(true_need) + 0.01 * limit), (need.need, true_need)
    assert need.estimated and np.allclose(need.share, np.abs(need.need) / np.where(need.need >= 0, hi, -lo))


def test_the_need_from_the_estimates_is_only_updated_while_slow(ferry):
    """Under way (faster over ground than thrust_need.saturated_max_speed_mps) the need of the
    last slow step stands: a model's damping error reads as a disturbance at speed."""
    params = node_defaults("mpc", CONFIG / "ship_gnc.yaml")
    authority = thrust_authority(params, ferry, mpc_settings(params, ferry, "test"))
    state = np.zeros(18)
    assert authority.update(state, 0.0, 0.0, np.zeros(5)).need == pytest.approx(np.zeros(3), abs=1e-6)
    state[12] = 2.5  # cruising: estimates polluted by the model's error must not move the need
    assert authority.update(state, 0.0, 0.0, np.array([0.0, 0.9, 5e5, 0.0, 0.0])).need == \
        pytest.approx(np.zeros(3), abs=1e-6)
    state[12] = 0.2
    need = authority.update(state, 0.0, 0.0, np.array([0.0, 0.5, 0.0, 0.0, 0.0]))
    assert need.share[1] > 0.3  # slow again: the estimate counts (0.5 m/s abeam, ~47 % of sway)
