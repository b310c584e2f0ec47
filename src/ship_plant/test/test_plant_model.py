"""The plant model without ROS: physics properties the thesis and Fossen's model promise."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from ship_gnc_common.integrators import integrate, rk4_step
from ship_gnc_model.dynamics import Environment, ModelOptions, ShipModel
from ship_plant.disturbances import DisturbanceSettings
from ship_plant.simulator import PlantSimulator
from ship_plant.step_experiment import run_experiment, step_response


def test_rest_stays_at_rest(ferry):
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.array([10.0, 20.0, 0.3, 0, 0, 0, 0, 0, 0]))
    sim.advance(np.zeros(3), 500.0)
    assert np.array_equal(sim.x[3:], np.zeros(6))
    assert np.allclose(sim.x[:3], [10.0, 20.0, 0.3], rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("vessel_name", ["ferry", "supply"])
@pytest.mark.parametrize("dof", [0, 1, 2])
def test_small_step_matches_linear_model(request, vessel_name, dof):
    """In the linear regime the nonlinear plant follows (2.37)'s velocity/thruster part.

    A 1 % step keeps quadratic damping and Coriolis negligible; the reference is the exact
    step response of x_dot = A x + B u with A = [[-M^-1 D, M^-1], [0, -A_thr]].
    """
    vessel = request.getfixturevalue(vessel_name)
    magnitude = 0.01 * vessel.thrusters.max_force[dof]
    result = step_response(vessel, dof, magnitude, duration_s=600.0, dt_s=0.1, sample_s=10.0)
    m_inv = np.linalg.inv(vessel.mass_matrix)
    a_thr = np.diag(1.0 / vessel.thrusters.time_constants_s)
    a = np.block([[-m_inv @ vessel.damping_matrix, m_inv], [np.zeros((3, 3)), -a_thr]])
    b = np.vstack([np.zeros((3, 3)), a_thr])
    u = np.zeros(3)
    u[dof] = magnitude
    # exact ZOH response from rest: x(t) = int_0^t e^{A s} ds B u, via the augmented exponential
    aug = np.zeros((9, 9))
    aug[:6, :6], aug[:6, 6:] = a, b
    nu_lin = np.array([(scipy.linalg.expm(aug * t)[:6, 6:] @ u)[:3] for t in result.times_s])
    nu_sim = np.array(result.velocities)
    scale = np.max(np.abs(nu_lin[:, dof]))
    assert np.max(np.abs(nu_sim[:, dof] - nu_lin[:, dof])) < 0.02 * scale


@pytest.mark.slow
def test_response_times_follow_the_eigenvalues_of_m_inv_d(ferry):
    """Yaw is the fastest DOF, as thesis 4.1 observes, because M^-1 D's yaw mode is fastest."""
    results = run_experiment(ferry, duration_s=3000.0, dt_s=0.2, sample_s=1.0)
    t63 = {r.dof: r.response_time_s for r in results}
    tau_lin = ferry.linear_time_constants_s  # fastest first: yaw, sway, surge for this hull
    assert t63["yaw"] < t63["sway"] < t63["surge"]
    # Full-thrust steps saturate into quadratic damping, which shortens the response; the
    # thruster lag lengthens it.  Both stay within a factor 2 of the linear constant.
    for name, tc in zip(("yaw", "sway", "surge"), tau_lin):
        assert 0.5 * tc < t63[name] < 2.0 * tc + ferry.thrusters.time_constants_s[0]


@pytest.mark.parametrize("dof", [0, 1, 2])
def test_steady_state_speed_matches_damping_balance(ferry, dof):
    """At steady state D nu + d(nu) = tau; for a pure surge or yaw step the other DOF stay at 0.

    Sway and yaw are coupled through M and D, so a sway step also turns the ship; the
    balance is then checked on all three equations with the simulated velocities.
    """
    tau = np.zeros(3)
    tau[dof] = 0.5 * ferry.thrusters.max_force[dof]
    sim = PlantSimulator(ShipModel(ferry, ModelOptions(coriolis=False)), 0.2, np.zeros(9))
    sim.advance(tau, 4000.0)
    nu = sim.x[3:6]
    residual = tau - ferry.damping_matrix @ nu - ferry.quadratic_damping * np.abs(nu) * nu
    assert np.all(np.abs(residual) <= 1e-6 * np.abs(ferry.thrusters.max_force))
    if dof == 0:
        dq, dl = ferry.quadratic_damping[0], ferry.damping_matrix[0, 0]
        u_expected = (-dl + math.sqrt(dl * dl + 4.0 * dq * tau[0])) / (2.0 * dq)
        assert math.isclose(nu[0], u_expected, rel_tol=1e-6)


@pytest.mark.slow
def test_top_speed_under_full_thrust_is_physical(ferry, supply):
    for vessel, low_kn, high_kn in ((ferry, 18.0, 30.0), (supply, 12.0, 20.0)):
        sim = PlantSimulator(ShipModel(vessel), 0.2, np.zeros(9))
        sim.advance(vessel.thrusters.max_force * np.array([1.0, 0.0, 0.0]), 3000.0)
        knots = sim.x[3] * 3600.0 / 1852.0
        assert low_kn < knots < high_kn, vessel.name


def test_invariant_to_position_and_heading(ferry):
    """Body velocities do not depend on where the ship is or where it points (no current)."""
    command = np.array([2e6, 3e5, 1e8])
    runs = []
    for eta0 in ([0.0, 0.0, 0.0], [1234.0, -987.0, 2.0]):
        sim = PlantSimulator(ShipModel(ferry), 0.1, np.array([*eta0, 0, 0, 0, 0, 0, 0]))
        sim.advance(command, 300.0)
        runs.append(sim.x)
    a, b = runs
    assert np.allclose(a[3:], b[3:], rtol=1e-10, atol=1e-12)
    # and the displacement is the same one, rotated by the initial heading difference
    rot = np.array([[math.cos(2.0), -math.sin(2.0)], [math.sin(2.0), math.cos(2.0)]])
    assert np.allclose(rot @ a[:2], b[:2] - np.array([1234.0, -987.0]), atol=1e-6)


def test_energy_is_dissipated_without_thrust(ferry):
    model = ShipModel(ferry)
    sim = PlantSimulator(model, 0.1, np.array([0, 0, 0, 5.0, 0.8, 0.02, 0, 0, 0]))
    energies = [model.kinetic_energy(sim.x)]
    for _ in range(100):
        sim.advance(np.zeros(3), 5.0)
        energies.append(model.kinetic_energy(sim.x))
    assert all(later < earlier for earlier, later in zip(energies, energies[1:]))
    assert energies[-1] < 0.05 * energies[0]


def test_coriolis_does_no_work(ferry):
    """C_RB + C_A are skew-symmetric: with D = 0 the power nu^T M nu_dot is zero."""
    import dataclasses

    model = ShipModel(dataclasses.replace(ferry, damping_matrix=np.zeros((3, 3)), quadratic_damping=np.zeros(3)))
    x = np.array([0, 0, 0.4, 4.0, -0.7, 0.03, 0, 0, 0])
    nu_dot = model.derivative(x, np.zeros(3), Environment())[3:6]
    power = x[3:6] @ ferry.mass_matrix @ nu_dot
    assert abs(power) < 1e-9 * ferry.mass_kg * 16.0


def test_rk4_converges_with_fourth_order(ferry):
    model = ShipModel(ferry)
    command = np.array([3e6, 4e5, 2e8])
    x0 = np.array([0, 0, 0.1, 2.0, 0.2, 0.005, 1e6, 1e5, 1e7])

    def f(x):
        return model.derivative(x, command, Environment())

    reference = integrate(f, x0, 120.0, 0.05)
    errors = [np.max(np.abs((integrate(f, x0, 120.0, h) - reference)[3:6])) for h in (4.0, 2.0, 1.0)]
    orders = [math.log2(e1 / e2) for e1, e2 in zip(errors, errors[1:])]
    assert all(3.6 < p < 4.4 for p in orders), orders


def test_rk4_step_on_linear_ode_matches_taylor_series():
    lam, h = -0.7, 0.1
    out = rk4_step(lambda x: lam * x, np.array([1.0]), h)[0]
    z = lam * h
    assert math.isclose(out, 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24, rel_tol=1e-14)


def test_thruster_lag_and_saturation(ferry):
    model = ShipModel(ferry)
    sim = PlantSimulator(model, 0.1, np.zeros(9))
    sim.advance(np.array([10e6, -5e6, 1e9]), ferry.thrusters.time_constants_s[0])
    # the command is clipped to the bounds, and tau reaches 1 - e^-1 of it after one T
    expected = (1.0 - math.exp(-1.0)) * np.array([4e6, -1e6, 4e8])
    assert np.allclose(sim.x[6:9], expected, rtol=1e-6)


def test_rate_limit_bounds_the_thrust_slope(ferry):
    sim = PlantSimulator(ShipModel(ferry, ModelOptions(thruster_rate_limit=True)), 0.1, np.zeros(9))
    sim.advance(np.array([4e6, 0.0, 0.0]), 1.0)
    assert sim.x[6] == pytest.approx(ferry.thrusters.max_rate[0] * 1.0, rel=1e-9)


def test_constant_bias_is_fixed_in_the_earth_frame(ferry):
    """b enters as R(psi)^T b (2.30): at rest, M nu_dot equals the bias seen from the body."""
    model = ShipModel(ferry)
    b = (1e6, -3e5, 2e7)
    for psi in (0.0, 1.0, -2.5):
        x = np.array([0, 0, psi, 0, 0, 0, 0, 0, 0])
        nu_dot = model.derivative(x, np.zeros(3), Environment(bias_ned=b))[3:6]
        c, s = math.cos(psi), math.sin(psi)
        body = np.array([c * b[0] + s * b[1], -s * b[0] + c * b[1], b[2]])
        assert np.allclose(ferry.mass_matrix @ nu_dot, body, rtol=1e-12)


def test_bias_drifts_the_ship_north_when_it_points_north(ferry):
    sim = PlantSimulator(ShipModel(ferry), 0.2, np.zeros(9), DisturbanceSettings(bias_ned=np.array([1e6, 0, 0])))
    sim.advance(np.zeros(3), 60.0)
    assert sim.x[0] > 1.0 and abs(sim.x[1]) < 1e-9


def test_current_carries_a_drifting_ship_with_it(ferry):
    """With no thrust the ship ends up moving with the current (relative velocity -> 0)."""
    current = DisturbanceSettings(current_speed_mps=0.5, current_set_toward_rad=math.radians(90.0))
    sim = PlantSimulator(ShipModel(ferry), 0.2, np.array([0, 0, 0.7, 0, 0, 0, 0, 0, 0]), current)
    sim.advance(np.zeros(3), 3000.0)
    earth_velocity = np.array([[math.cos(sim.x[2]), -math.sin(sim.x[2])],
                               [math.sin(sim.x[2]), math.cos(sim.x[2])]]) @ sim.x[3:5]
    assert np.allclose(earth_velocity, [0.0, 0.5], atol=0.01)


def test_head_wind_pushes_back_and_beam_wind_pushes_sideways(ferry):
    model = ShipModel(ferry)
    still = np.zeros(3)
    north_wind = (0.0, 0.0)
    # bow north, wind from north (air moves south): force astern
    env = Environment(wind_ned_mps=(-15.0, 0.0))
    assert model.wind_force(0.0, still, env)[0] < 0.0
    # wind from east (air moves west) on a ship heading north: pushes to port (-Y in FRD)
    env = Environment(wind_ned_mps=(0.0, -15.0))
    assert model.wind_force(0.0, still, env)[1] < 0.0
    assert np.array_equal(model.wind_force(0.0, still, Environment(wind_ned_mps=north_wind)), np.zeros(3))


def test_same_seed_same_noise_and_different_seed_different_noise(ferry):
    from ship_plant.disturbances import NoiseSettings

    noise = NoiseSettings(enabled=True, position_sigma_m=0.5, heading_sigma_rad=0.01,
                          velocity_sigma_mps=0.05, yaw_rate_sigma_radps=0.001)
    def measured(seed):
        sim = PlantSimulator(ShipModel(ferry), 0.5, np.zeros(9), noise=noise, seed=seed)
        out = []
        for _ in range(5):
            sim.advance(np.array([1e6, 0, 0]), 10.0)
            out.append(sim.measure().eta)
        return np.array(out)
    assert np.array_equal(measured(3), measured(3))
    assert not np.array_equal(measured(3), measured(4))
    # the truth is untouched by the noise
    sim = PlantSimulator(ShipModel(ferry), 0.5, np.zeros(9), noise=noise, seed=1)
    m = sim.measure()
    assert np.array_equal(m.eta_true, np.zeros(3)) and not np.array_equal(m.eta, np.zeros(3))


def test_simulator_refuses_non_finite_commands(ferry):
    sim = PlantSimulator(ShipModel(ferry), 0.1, np.zeros(9))
    with pytest.raises(ValueError, match="finite"):
        sim.advance(np.array([math.nan, 0.0, 0.0]), 1.0)
    assert np.array_equal(sim.x, np.zeros(9))


def test_slowly_varying_current_is_seeded_and_has_the_configured_spread():
    from ship_plant.disturbances import DisturbanceProcess

    settings = DisturbanceSettings(current_speed_mps=0.5, current_variation_sigma_mps=0.1,
                                   current_variation_time_constant_s=50.0)

    def speeds(seed):
        process = DisturbanceProcess(settings, np.random.default_rng(seed))
        out = []
        for _ in range(20_000):
            process.advance(5.0)
            out.append(math.hypot(*process.environment().current_ned_mps))
        return np.array(out)

    a = speeds(1)
    assert np.array_equal(a, speeds(1))
    assert abs(np.mean(a) - 0.5) < 0.01 and abs(np.std(a) - 0.1) < 0.01
    # slowly varying: neighbouring samples 5 s apart are strongly correlated (exp(-5/50) = 0.90)
    assert np.corrcoef(a[:-1], a[1:])[0, 1] > 0.85
