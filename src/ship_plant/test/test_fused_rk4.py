"""The plant's RK4 (:func:`ship_gnc_model.dynamics.rk4_steps`, one source run as Python or
compiled by numba) computes exactly what the generic RK4 of the integrators module does on
the model's right-hand side, on every path the plant takes."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ship_gnc_common.frames import wrap_angle
from ship_gnc_common.integrators import rk4_step_floats
from ship_gnc_model.dynamics import Environment, ModelOptions, ShipModel, compiled_rk4
from ship_plant.disturbances import DisturbanceProcess, DisturbanceSettings
from ship_plant.simulator import PlantSimulator

speed = st.floats(-15.0, 15.0)  # m/s: beyond the ferry's top speed both ways


@settings(max_examples=150, deadline=None)
@given(psi=st.floats(-7.0, 7.0), nu=st.tuples(speed, speed, st.floats(-0.1, 0.1)),
       tau=st.tuples(*(st.floats(-5e8, 5e8),) * 3), cmd=st.tuples(*(st.floats(-5e8, 5e8),) * 3),
       current=st.tuples(st.floats(-3, 3), st.floats(-3, 3)), bias=st.tuples(*(st.floats(-1e6, 1e6),) * 3),
       wind=st.one_of(st.just((0.0, 0.0)), st.tuples(st.floats(-30, 30), st.floats(-30, 30))),
       coriolis=st.booleans(), quadratic=st.booleans(), rate_limit=st.booleans(), steps=st.integers(1, 5),
       h=st.floats(0.01, 0.5))
def test_the_rk4_loop_equals_the_generic_rk4_bit_for_bit(ferry, psi, nu, tau, cmd, current, bias, wind, coriolis,
                                                          quadratic, rate_limit, steps, h):
    model = ShipModel(ferry, ModelOptions(coriolis=coriolis, quadratic_damping=quadratic,
                                          thruster_rate_limit=rate_limit))
    env = Environment(current_ned_mps=current, bias_ned=bias, wind_ned_mps=wind)
    x = [10.0, -20.0, psi, *nu, *tau]
    generic = list(x)
    for _ in range(steps):
        generic = rk4_step_floats(lambda y: model.derivative_fast(y, list(cmd), env), generic, h)
    loop = model.rk4(list(x), list(cmd), h, steps, env)
    assert all(np.isfinite(generic)) and loop == generic
    compiled = model.rk4(list(x), list(cmd), h, steps, env, compiled=True)
    assert compiled == generic


def test_a_varying_current_reads_the_environment_every_sub_step(ferry):
    """With a Gauss-Markov current the plant reads the environment before and moves it on after
    every sub-step, as a generic RK4 loop does (the plant's process: seed 7's first stream)."""
    s = DisturbanceSettings(current_speed_mps=0.5, current_variation_sigma_mps=0.2,
                            current_variation_time_constant_s=50.0)
    model = ShipModel(ferry)
    a = DisturbanceProcess(s, np.random.default_rng(np.random.SeedSequence(7).spawn(2)[0]))
    x, cmd = [0.0, 0.0, wrap_angle(0.3), 2.0, 0.1, 0.001, 1e6, 0.0, 0.0], [2e6, 1e5, 1e7]  # wrapped as the plant does
    generic = list(x)
    for _ in range(50):
        env = a.environment()
        generic = rk4_step_floats(lambda y, env=env: model.derivative_fast(y, cmd, env), generic, 0.1)
        a.advance(0.1)
    sim = PlantSimulator(model, 0.1, np.array(x), s, seed=7, compiled=True)
    sim.advance(np.array(cmd), 5.0)  # 50 sub-steps, its process drawing from seed 7's first stream
    assert sim.x.tolist() == [*generic[:2], wrap_angle(generic[2]), *generic[3:]]


def test_a_wind_pushes_the_ship_downwind(ferry):
    """Wind from the north (0 deg) on a ship lying still heading east: it drifts south."""
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.array([0, 0, np.pi / 2, 0, 0, 0, 0, 0, 0.0]),
                         DisturbanceSettings(wind_speed_mps=15.0, wind_from_rad=0.0), compiled=True)
    sim.advance(np.zeros(3), 120.0)
    assert np.all(np.isfinite(sim.x)) and sim.x[0] < -1.0 and abs(sim.x[1]) < abs(sim.x[0])


@settings(max_examples=100, deadline=None)
@given(psi=st.floats(-7.0, 7.0), nu=st.tuples(speed, speed, st.floats(-0.1, 0.1)),
       tau=st.tuples(*(st.floats(-5e8, 5e8),) * 3), cmd=st.tuples(*(st.floats(-5e8, 5e8),) * 3),
       current=st.tuples(st.floats(-3, 3), st.floats(-3, 3)), bias=st.tuples(*(st.floats(-1e6, 1e6),) * 3),
       coriolis=st.booleans(), steps=st.integers(1, 120))
def test_the_compiled_loop_equals_the_python_loop_bit_for_bit(ferry, psi, nu, tau, cmd, current, bias, coriolis,
                                                             steps):
    assert compiled_rk4() is not None, "numba is a dependency (requirements.txt)"
    model = ShipModel(ferry, ModelOptions(coriolis=coriolis))
    env = Environment(current_ned_mps=current, bias_ned=bias)
    x = [10.0, -20.0, psi, *nu, *tau]
    python = model.rk4(list(x), list(cmd), 0.1, steps, env)
    compiled = model.rk4(list(x), list(cmd), 0.1, steps, env, compiled=True)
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
