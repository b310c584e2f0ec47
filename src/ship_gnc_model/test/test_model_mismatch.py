"""Model mismatch as a parameter: the estimator's vessel model can differ from the plant's
(navigation ``estimator.model_damping_scale`` / ``estimator.model_added_mass_scale``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_model.dynamics import ShipModel, damping_force
from ship_gnc_model.vessel import load_vessel
from ship_navigation.estimator import ShipEkf
from ship_navigation.settings import navigation_settings
from ship_plant.simulator import PlantSimulator

CONFIG = Path(__file__).resolve().parents[3] / "config"
FERRY = load_vessel(CONFIG / "vessels" / "ropax_ferry.yaml")


def estimator_settings(**overrides: float):
    params = node_defaults("navigation", CONFIG / "ship_gnc.yaml")
    params.update({f"estimator.{k}": v for k, v in overrides.items()})
    return navigation_settings(params, "test").estimator


def test_the_defaults_give_the_filter_the_plants_own_model():
    est = estimator_settings()
    assert (est.model_damping_scale, est.model_added_mass_scale) == (1.0, 1.0)
    assert ShipEkf(FERRY, est).model_vessel is FERRY


def test_scales_outside_the_range_are_refused_naming_the_parameter():
    for name, value in (("model_damping_scale", 5.0), ("model_added_mass_scale", 0.1),
                        ("model_damping_scale", float("nan"))):
        with pytest.raises(ConfigError, match=f"estimator.{name}"):
            estimator_settings(**{name: value})


def test_a_filter_with_too_much_damping_explains_the_difference_as_a_disturbance():
    """Sailing steadily ahead under a constant thrust X (heading north, calm water), the plant
    balances D u + d(u) = X.  A filter whose damping is s times the plant's balances
    X + b = s (D u_r + d(u_r)) with its bias b and current (in u_r = u - u_c), so the
    disturbance it infers, ``b + damping(u) - damping(u_r)`` in its own model, is (s - 1) X:
    none with the plant's model (s = 1), 0.3 X ahead with s = 1.3."""
    thrust = 5e5
    for scale in (1.0, 1.3):
        ekf = ShipEkf(FERRY, estimator_settings(model_damping_scale=scale))
        model = ekf.model_vessel
        assert np.array_equal(model.damping_matrix, scale * FERRY.damping_matrix)
        sim = PlantSimulator(ShipModel(FERRY), 0.1, np.zeros(9))
        for k in range(400):
            m = sim.measure()
            eta, nu = ekf.update(k * 10**10, m.eta, m.nu, m.tau)
            sim.advance(np.array([thrust, 0.0, 0.0]), 10.0)
        assert abs(eta[2]) < 1e-3 and np.hypot(*(eta[:2] - m.eta_true[:2])) < 1.0  # still tracks the ship
        c, s = np.cos(eta[2]), np.sin(eta[2])
        cn, ce = ekf.current
        nu_r = nu - np.array([c * cn + s * ce, -s * cn + c * ce, 0.0])
        bn, be, _ = ekf.bias
        inferred = (c * bn + s * be) + damping_force(model, nu)[0] - damping_force(model, nu_r)[0]
        assert inferred == pytest.approx((scale - 1.0) * thrust, abs=0.03 * thrust), scale
