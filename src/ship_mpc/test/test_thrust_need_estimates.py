"""Issue 17 item 4: the thrust need at the berth from the estimator's current and bias,
against the plant's own need at the berth pose (berth heading, nu = 0)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.dynamics import Environment, ShipModel, holding_thrust
from ship_mpc.settings import thrust_bounds
from ship_mpc.thrust_authority import ThrustAuthority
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


@pytest.mark.parametrize("berth_deg,speed,toward", [(0.0, 0.5, 90.0), (90.0, 0.75, 45.0), (200.0, 0.25, 300.0),
                                                    (315.0, 0.75, 180.0)])
def test_the_need_from_the_estimates_is_the_plants_within_ten_percent(ferry, berth_deg, speed, toward):
    """The ship at the berth heading held by the plant's true need, current, wind 8 m/s and a
    bias on; the estimator (its process model has no wind: the bias takes it) runs 60 steps
    on noise-free measurements, and the need computed from its current and bias at the berth
    pose is the plant's true need, DOF by DOF, within 10 % (plus 1 % of the limit)."""
    model = ShipModel(ferry)
    dist = plant_environment(speed, toward, 8.0)
    probe = PlantSimulator(model, 0.1, np.zeros(9), disturbances=dist)
    true_env = probe._disturbances.environment()
    psi = berth_deg * DEG
    true_need = holding_thrust(model, psi, true_env)
    params = node_defaults("navigation", CONFIG / "ship_gnc.yaml")
    params["estimator.enabled"] = True
    ekf = ShipEkf(ferry, navigation_settings(params, "test").estimator)
    sim = PlantSimulator(model, 0.1, np.concatenate([[0.0, 0.0, psi], np.zeros(3), true_need]), disturbances=dist)
    for k in range(60):
        m = sim.measure()
        ekf.update(k * 10**10, m.eta, m.nu, m.tau)
        sim.advance(true_need, TS)
    lo, hi = thrust_bounds(ferry)
    authority = ThrustAuthority(ferry, lo, hi, TS, 0.0)
    need = authority.from_estimates(np.concatenate([ekf.current, ekf.bias]), psi)
    limit = np.where(true_need >= 0.0, hi, -lo)
    assert np.all(np.abs(need.need - true_need) <= 0.1 * np.abs(true_need) + 0.01 * limit), (need.need, true_need)
    assert need.estimated and np.allclose(need.share, np.abs(need.need) / np.where(need.need >= 0, hi, -lo))
