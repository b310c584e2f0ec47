"""The EKF's process model (mean prediction and Jacobian on the one vessel model): the
compiled path against the Python path of the same functions, and both against the filter's
plain numpy form (an 11-state right-hand side from ``ShipModel.derivative``, integrated by
``integrators.rk4_step``, differenced column by column), bit for bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ship_gnc_common.integrators import rk4_step
from ship_gnc_model.dynamics import Environment, ShipModel
from ship_navigation.process_model import compiled_process_model, jacobian, predict_mean

RHO = Environment().air_density_kg_m3


def numpy_rates(model: ShipModel, s: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``s_dot`` of the filter's 11 states: the vessel model with the bias and current as its
    environment, the thrust held (its own states are the thrust), random walks for b and c."""
    env = Environment(current_ned_mps=(float(s[9]), float(s[10])),
                      bias_ned=(float(s[6]), float(s[7]), float(s[8])))
    rates = model.derivative(np.concatenate([s[:6], tau]), tau, env)
    return np.concatenate([rates[:6], np.zeros(5)])


def numpy_mean(model, s, tau0, tau1, h, steps):
    for k in range(steps):
        tau = tau0 + (tau1 - tau0) * ((k + 0.5) / steps)
        s = rk4_step(lambda y, tau=tau: numpy_rates(model, y, tau), s, h)
    return s


def numpy_jacobian(model, s, tau):
    base = numpy_rates(model, s, tau)
    jac = np.zeros((11, 11))
    for i in range(11):
        step = 1e-6 * max(1.0, abs(s[i]))
        sp = s.copy()
        sp[i] += step
        jac[:, i] = (numpy_rates(model, sp, tau) - base) / step
    return jac


thrust = st.tuples(st.floats(-2e6, 2e6), st.floats(-1e6, 1e6), st.floats(-1e8, 1e8))
filter_states = st.tuples(
    st.floats(-3e3, 3e3), st.floats(-3e3, 3e3), st.floats(-7.0, 7.0),  # pose
    st.floats(-8.0, 8.0), st.floats(-3.0, 3.0), st.floats(-0.05, 0.05),  # velocity
    st.floats(-5e5, 5e5), st.floats(-5e5, 5e5), st.floats(-5e7, 5e7),  # bias
    st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))  # current


@settings(max_examples=80, deadline=None)
@given(s=filter_states, tau0=thrust, tau1=thrust, steps=st.integers(1, 12), h=st.floats(0.05, 2.0),
       at_rest=st.booleans())
def test_the_filter_prediction_is_the_numpy_rk4_to_the_bit_compiled_or_not(ferry, s, tau0, tau1, steps, h, at_rest):
    kernels = compiled_process_model()
    assert kernels is not None, "numba (pinned in requirements.txt) must compile the process model"
    model = ShipModel(ferry)
    if at_rest:  # zeros (signed ones too) where a run starts: at rest, no thrust, no estimates yet
        s, tau0, tau1 = (*s[:3], 0.0, -0.0, 0.0, 0.0, 0.0, -0.0, 0.0, 0.0), (0.0, -0.0, 0.0), (0.0, 0.0, -0.0)
    x, t0, t1 = np.array(s), np.array(tau0), np.array(tau1)
    args = (h, steps, RHO, model.constants, True, False)
    expected = numpy_mean(model, x, t0, t1, h, steps).tolist()
    assert list(predict_mean(s, tau0, tau1, *args)) == expected
    assert list(kernels[0](s, tau0, tau1, *args)) == expected
    mid = 0.5 * (t0 + t1)
    jac_expected = numpy_jacobian(model, x, mid).tolist()
    jac_args = (tuple(mid.tolist()), RHO, model.constants, True, False)
    assert jacobian(s, *jac_args).tolist() == jac_expected
    assert kernels[1](s, *jac_args).tolist() == jac_expected
