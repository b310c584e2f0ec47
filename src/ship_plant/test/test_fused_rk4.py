"""The fused RK4 hot path computes exactly what the generic RK4 of derivative_fast does."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ship_gnc_common.integrators import rk4_step_floats
from ship_plant.disturbances import DisturbanceProcess, DisturbanceSettings
from ship_plant.fused_rk4 import compiled_rk4_steps, fused_rk4_steps, fused_supported
from ship_plant.model import Environment, ModelOptions, ShipModel
from ship_plant.simulator import PlantSimulator

speed = st.floats(-15.0, 15.0)  # m/s: beyond the ferry's top speed both ways


@settings(max_examples=150, deadline=None)
@given(psi=st.floats(-7.0, 7.0), nu=st.tuples(speed, speed, st.floats(-0.1, 0.1)),
       tau=st.tuples(*(st.floats(-5e8, 5e8),) * 3), cmd=st.tuples(*(st.floats(-5e8, 5e8),) * 3),
       current=st.tuples(st.floats(-3, 3), st.floats(-3, 3)), bias=st.tuples(*(st.floats(-1e6, 1e6),) * 3),
       coriolis=st.booleans(), quadratic=st.booleans(), steps=st.integers(1, 5), h=st.floats(0.01, 0.5))
def test_fused_steps_equal_the_generic_path_bit_for_bit(ferry, psi, nu, tau, cmd, current, bias, coriolis, quadratic,
                                                         steps, h):
    model = ShipModel(ferry, ModelOptions(coriolis=coriolis, quadratic_damping=quadratic))
    env = Environment(current_ned_mps=current, bias_ned=bias)
    assert fused_supported(model, env)
    x = [10.0, -20.0, psi, *nu, *tau]
    generic = list(x)
    for _ in range(steps):
        generic = rk4_step_floats(lambda y: model.derivative_fast(y, list(cmd), env), generic, h)
    fused = fused_rk4_steps(model, list(x), list(cmd), h, steps, lambda: env, lambda dt: None, False)
    assert all(np.isfinite(generic)) and fused == generic


def test_a_varying_current_reads_the_environment_every_sub_step(ferry):
    """With a Gauss-Markov current the two paths draw the same numbers at the same sub-steps."""
    s = DisturbanceSettings(current_speed_mps=0.5, current_variation_sigma_mps=0.2,
                            current_variation_time_constant_s=50.0)
    model = ShipModel(ferry)
    a = DisturbanceProcess(s, np.random.default_rng(3))
    b = DisturbanceProcess(s, np.random.default_rng(3))
    x, cmd = [0.0, 0.0, 0.3, 2.0, 0.1, 0.001, 1e6, 0.0, 0.0], [2e6, 1e5, 1e7]
    generic = list(x)
    for _ in range(50):
        env = a.environment()
        generic = rk4_step_floats(lambda y, env=env: model.derivative_fast(y, cmd, env), generic, 0.1)
        a.advance(0.1)
    fused = fused_rk4_steps(model, list(x), cmd, 0.1, 50, b.environment, b.advance, True)
    assert fused == generic


def test_wind_and_rate_limits_keep_the_generic_path(ferry):
    assert not fused_supported(ShipModel(ferry), Environment(wind_ned_mps=(5.0, 0.0)))
    assert not fused_supported(ShipModel(ferry, ModelOptions(thruster_rate_limit=True)), Environment())
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.zeros(9), DisturbanceSettings(wind_speed_mps=10.0))
    sim.advance(np.array([1e6, 0.0, 0.0]), 10.0)
    assert np.all(np.isfinite(sim.x))


@settings(max_examples=100, deadline=None)
@given(psi=st.floats(-7.0, 7.0), nu=st.tuples(speed, speed, st.floats(-0.1, 0.1)),
       tau=st.tuples(*(st.floats(-5e8, 5e8),) * 3), cmd=st.tuples(*(st.floats(-5e8, 5e8),) * 3),
       current=st.tuples(st.floats(-3, 3), st.floats(-3, 3)), bias=st.tuples(*(st.floats(-1e6, 1e6),) * 3),
       coriolis=st.booleans(), steps=st.integers(1, 120))
def test_the_compiled_kernel_equals_the_python_loop_bit_for_bit(ferry, psi, nu, tau, cmd, current, bias, coriolis,
                                                               steps):
    model = ShipModel(ferry, ModelOptions(coriolis=coriolis))
    env = Environment(current_ned_mps=current, bias_ned=bias)
    x = [10.0, -20.0, psi, *nu, *tau]
    python = fused_rk4_steps(model, list(x), list(cmd), 0.1, steps, lambda: env, lambda dt: None, False)
    compiled = compiled_rk4_steps(model, list(x), list(cmd), 0.1, steps, env)
    assert compiled is not None, "numba is a dependency (requirements.txt)"
    assert all(np.isfinite(python)) and compiled == python


def test_a_compiled_plant_gives_the_plant_nodes_run(ferry):
    runs = []
    for compiled in (False, True):
        sim = PlantSimulator(ShipModel(ferry), 0.1, np.zeros(9), DisturbanceSettings(current_speed_mps=0.4),
                             compiled=compiled)
        for k in range(30):
            sim.advance(np.array([2e6, 1e5 * (k % 3), 1e7]), 10.0)
        runs.append(sim.x)
    assert np.array_equal(runs[0], runs[1])
