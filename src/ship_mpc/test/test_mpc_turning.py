"""Issue 17: the plan is the ship.  A reference over the horizon, a prediction that turns
(ship_mpc/rti_model.py), predicted hull corners against the plant flying the planned inputs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ship_gnc_model.dynamics import Environment, ModelOptions, ShipModel
from ship_gnc_model.hull import HullShape
from ship_gnc_sim.experiments import controller_settings
from ship_mpc.controller import MpcController, StepLimits
from ship_mpc.mpc_node import predicted_poses_ned
from ship_mpc.obstacle_rows import corridor_in_vessel_frame
from ship_mpc.reference_path import sample_path
from ship_mpc.rti_model import TurningPrediction
from ship_navigation.state_generator import StateGenerator
from ship_plant.disturbances import NoiseSettings
from ship_plant.simulator import PlantSimulator

DEG = math.pi / 180.0
TS = 10.0


def balance_thrust(ferry, nu: np.ndarray) -> np.ndarray:
    """Thrust holding ``nu`` steady in the plant's own model (calm water)."""
    model = ShipModel(ferry)
    x = np.concatenate([np.zeros(3), nu, np.zeros(3)])
    accel = model.derivative(x, np.zeros(3), Environment())[3:6]
    return -ferry.mass_matrix @ accel


def corners_ned(eta: np.ndarray, ferry) -> np.ndarray:
    """Hull corners (5, 2) in NED of a pose."""
    c, s = math.cos(eta[2]), math.sin(eta[2])
    pts = HullShape(ferry.length_m, ferry.beam_m).outline_frd
    return np.column_stack([eta[0] + c * pts[:, 0] - s * pts[:, 1], eta[1] + s * pts[:, 0] + c * pts[:, 1]])


def arc_path(speed_mps: float, turn_rad: float, turn_s: float, start_s: float):
    """Pose (NED) at time t of a ship sailing north at ``speed_mps``, turning ``turn_rad`` to
    starboard at a constant rate between ``start_s`` and ``start_s + turn_s``, then straight."""
    rate = turn_rad / turn_s

    def pose(t: float) -> np.ndarray:
        n = e = 0.0
        dt = 1.0
        psi = 0.0
        tau = 0.0
        while tau < t - 1e-9:
            h = min(dt, t - tau)
            psi_mid = rate * min(max(tau + 0.5 * h - start_s, 0.0), turn_s)
            n += speed_mps * h * math.cos(psi_mid)
            e += speed_mps * h * math.sin(psi_mid)
            tau += h
        psi = rate * min(max(t - start_s, 0.0), turn_s)
        return np.array([n, e, psi])

    return pose


TURNING = {"prediction": "turning", "reference_mode": "trajectory"}  # opt-in (config keeps the thesis's model)
MEASURED = {**TURNING, "increment_observer.pose_gain": 1.0, "increment_observer.velocity_gain": 1.0}  # noise-free


def fly(ferry, settings, x0: np.ndarray, path, steps: int, corridor: np.ndarray | None = None,
        check_every_s: float = 1.0, options: ModelOptions | None = None, noise_seed: int | None = None):
    """Closed loop of the plant and the MPC tracking ``path`` (pose at time t); returns the
    steps' (plant state, measured pose, MPC step) and the plant's poses every ``check_every_s``;
    ``noise_seed``: plant.noise's measurement noise (config's sigmas) with that seed."""
    mpc = MpcController(ferry, settings)
    noise = None
    if noise_seed is not None:
        noise = NoiseSettings(enabled=True, position_sigma_m=0.5, heading_sigma_rad=0.5 * DEG,
                              velocity_sigma_mps=0.05, yaw_rate_sigma_radps=0.05 * DEG)
    sim = PlantSimulator(ShipModel(ferry, options), 0.1, x0, noise=noise, seed=noise_seed or 0)
    gen = StateGenerator()
    mpc.reset(x0[6:9])
    out, dense = [], []
    n = mpc.settings.horizon_steps
    for k in range(steps):
        m = sim.measure()
        true = np.concatenate([m.eta_true, m.nu_true, m.tau])
        state = gen.update(k, m.eta, m.nu, m.tau)
        t = k * TS
        poses = np.array([path(t + j * TS) for j in range(n + 1)])
        ref = sample_path(np.arange(n + 1) * TS, poses, m.eta, TS, n)
        limits = None
        if corridor is not None:
            normals, offsets = corridor_in_vessel_frame(corridor, m.eta)
            limits = StepLimits(normals, offsets, None)
        step = mpc.step(state, ref[1], limits, ref)
        assert step.status == "optimal"
        out.append((true, m.eta.copy(), step, mpc))
        for _ in range(round(TS / check_every_s)):
            sim.advance(step.u, check_every_s)
            dense.append(sim.measure().eta_true.copy())
    return out, dense


def plan_against_plant(ferry, mpc: MpcController, true: np.ndarray, eta: np.ndarray, step,
                       options: ModelOptions | None = None) -> np.ndarray:
    """Largest hull-corner distance (m) per predicted step between the plan and the plant
    flying the plan's inputs from the true state."""
    plan = mpc.qp.inputs(step.z)
    u = step.u - plan[0] + np.cumsum(plan, axis=0)  # u_prev + cumulative du
    predicted = predicted_poses_ned(eta, mpc.predicted_eta(step))
    sim = PlantSimulator(ShipModel(ferry, options), 0.1, true)
    errors = []
    for j in range(len(u)):
        sim.advance(u[j], TS)
        flown = sim.measure().eta_true
        errors.append(float(np.max(np.hypot(*(corners_ned(predicted[j], ferry) - corners_ned(flown, ferry)).T))))
    return np.array(errors)


def test_a_zero_guide_is_the_linear_prediction(ferry):
    """psi_bar = 0, d_bar = 0: the turned maps are the LTI QP's, term by term."""
    mpc = MpcController(ferry, controller_settings(ferry, prediction="parallel", reference_mode="setpoint"))
    qp = mpc.qp
    ny = 3
    nx = mpc.model.nx
    s = mpc.settings
    c = mpc.model.c
    q_stage = c.T @ np.diag(s.q_output) @ c
    q_stage[:9, :9] += np.diag(s.q_delta)
    turning = TurningPrediction(qp, q_stage, mpc.p_terminal, np.diag(s.q_input), nx - ny)
    rng = np.random.default_rng(3)
    nv = turning.nv
    for _ in range(5):
        x0 = rng.normal(size=nx) * np.concatenate([[5.0, 1.0, 0.01], [0.1] * 3, [1e4] * 3, [0.0, 0.0, 0.0]])
        r = rng.normal(size=3) * [100.0, 50.0, 0.3]
        x_ref = np.tile(np.concatenate([np.zeros(9), r]), (s.horizon_steps, 1))
        pred = turning.predict(x0, x_ref, np.zeros(s.horizon_steps), np.zeros((s.horizon_steps, 2)))
        assert np.allclose(pred.hessian, qp.h[:nv, :nv], rtol=1e-9, atol=1e-12)
        f_lti = qp.f_x0 @ x0 + qp.f_r @ r
        assert np.allclose(pred.linear, f_lti[:nv], rtol=1e-9, atol=1e-9 * np.abs(f_lti).max())
        z = rng.normal(size=qp.nz) * 0.3
        lti = (qp.pose_x0 @ x0 + qp.pose_w @ z).reshape(-1, 3)
        assert np.allclose(pred.poses(z), lti, atol=1e-8)


def test_the_linearisation_is_exact_on_its_guide(ferry):
    """Linearised about a plan's own headings and displacements, the turned poses are the plan's
    displacements rotated and summed exactly (midpoint headings)."""
    mpc = MpcController(ferry, controller_settings(ferry, **TURNING))
    turning = mpc.turning
    rng = np.random.default_rng(5)
    x0 = np.zeros(mpc.model.nx)
    x0[0] = 25.0
    w = rng.normal(size=turning.nv) * 0.3
    psi, disp, _ = turning.guide_from_plan(x0, w)
    mid = 0.5 * (psi[:-1] + psi[1:])
    pred = turning.predict(x0, np.zeros((turning.n, turning.nx)), mid, disp)
    z = np.concatenate([w, np.zeros(mpc.qp.nz - turning.nv)])
    c, s = np.cos(mid), np.sin(mid)
    steps = np.column_stack([c * disp[:, 0] - s * disp[:, 1], s * disp[:, 0] + c * disp[:, 1]])
    assert np.allclose(pred.poses(z)[:, :2], np.cumsum(steps, axis=0), atol=1e-9)
    assert np.allclose(pred.poses(z)[:, 2], psi[1:], atol=1e-12)


def manoeuvre(ferry, case: str):
    """(initial plant state, path, steps whose plans are checked) of a test manoeuvre."""
    if case == "turn_90_at_cruise":
        nu0 = np.array([2.5, 0.0, 0.0])
        path = arc_path(2.5, 90.0 * DEG, 200.0, 40.0)
        checked = range(4, 16)
    else:
        nu0 = np.zeros(3)

        def path(t: float) -> np.ndarray:
            return np.array([0.0, 30.0 * min(t / 200.0, 1.0), 0.0])
        checked = range(2, 10)
    return np.concatenate([np.zeros(3), nu0, balance_thrust(ferry, nu0)]), path, checked


def worst_plan_errors(ferry, settings, case: str, options: ModelOptions | None) -> tuple[float, float, float]:
    """(worst hull-corner error at 30 s, at 50 s, heading turned in deg) over the checked plans."""
    x0, path, checked = manoeuvre(ferry, case)
    out, _ = fly(ferry, settings, x0, path, max(checked) + 1, options=options)
    worst_30 = worst_50 = 0.0
    for k in checked:
        true, eta, step, mpc = out[k]
        errors = plan_against_plant(ferry, mpc, true, eta, step, options)
        worst_30, worst_50 = max(worst_30, errors[2]), max(worst_50, errors[4])
    return worst_30, worst_50, abs(out[max(checked)][0][2]) / DEG


@pytest.mark.parametrize("case", ["turn_90_at_cruise", "lateral_berthing"])
def test_predicted_hull_corners_follow_the_plant(ferry, case):
    """The plan's hull corners against the full plant (Coriolis, quadratic damping) flying the
    plan's inputs from the true state, mid-turn at cruise speed and in a sideways move at the
    berth: within 0.5 m at 50 s (the velocities linearised along the plan, rti_model)."""
    worst_30, worst_50, turned = worst_plan_errors(ferry, controller_settings(ferry, **MEASURED), case, None)
    if case == "turn_90_at_cruise":
        assert turned > 45.0, f"the ship turned only {turned:.1f} deg"
    assert worst_50 <= 0.5, f"plan vs plant at 50 s: {worst_50:.2f} m (30 s: {worst_30:.2f} m)"


def test_the_turned_prediction_beats_the_parallel_one_on_the_full_plant(ferry):
    """The thesis's parallel LTI prediction is metres off in the same turn (docs/mpc.md)."""
    turning = worst_plan_errors(ferry, controller_settings(ferry, **MEASURED), "turn_90_at_cruise", None)
    parallel = worst_plan_errors(ferry, controller_settings(ferry, **{**MEASURED, "prediction": "parallel"}),
                                 "turn_90_at_cruise", None)
    assert turning[1] < 0.1 * parallel[1], f"turning {turning[1]:.2f} m vs parallel {parallel[1]:.2f} m at 50 s"


def test_the_along_plan_model_is_the_lti_model_at_rest(ferry):
    """At nu = 0 the per-step matrices are thesis 2.37's (one model: the Jacobian of the full
    equations, whose Coriolis and quadratic-damping terms vanish at rest); under way they are not."""
    mpc = MpcController(ferry, controller_settings(ferry, **TURNING))
    along = mpc.turning.along
    a, b = along.discrete(np.zeros((2, 3)))
    # central differences of |r| r at 0 are off by O(step): 5e-5 relative on the sway-yaw entry
    assert np.allclose(a[0], mpc.model.a, rtol=1e-4, atol=1e-15)
    assert np.allclose(b[1], mpc.model.b, rtol=1e-4, atol=1e-18)
    lti = mpc.turning.lti
    maps = mpc.turning.maps_along(np.zeros((mpc.qp.horizon, 3)))
    assert np.allclose(maps.g, lti.g, rtol=1e-4, atol=1e-9 * np.abs(lti.g).max())
    a_cruise, _ = along.discrete(np.array([[2.5, 0.0, 0.01]]))
    assert np.abs(a_cruise[0, 3:6, 3:6] - mpc.model.a[3:6, 3:6]).max() > 0.1 * np.abs(mpc.model.a[3:6, 3:6]).max()


def test_the_rows_keep_the_plants_hull_out_of_a_half_plane(ferry):
    """A reference turning wide across a wall (its final track 75 m beyond it): the rows turn
    the ship inside and hold the full plant's own hull (checked every second, not only the
    model's at the steps) on the free side while it sails along the wall."""
    settings = controller_settings(ferry, **MEASURED)
    wall_n = 400.0
    corridor = np.array([[-3000.0, -3000.0], [3000.0, -3000.0], [3000.0, wall_n], [-3000.0, wall_n]])  # ENU
    nu0 = np.array([2.5, 0.0, 0.0])
    x0 = np.concatenate([np.zeros(3), nu0, balance_thrust(ferry, nu0)])
    path = arc_path(2.5, 90.0 * DEG, 300.0, 20.0)
    out, dense = fly(ferry, settings, x0, path, 50, corridor=corridor)
    north = max(float(np.max(corners_ned(eta, ferry)[:, 0])) for eta in dense)
    assert north <= wall_n, f"the plant's hull reached N = {north:.2f} m past the wall at {wall_n} m"
    assert north > wall_n - 25.0, f"the test needs the ship pressed towards the wall (N = {north:.1f} m)"
    # a slack only where the hard problem had no solution (exact by construction)
    assert all(step.hard_infeasible for _, _, step, _ in out if max(step.slacks.values()) > 1e-9)


def test_no_slack_where_the_hard_problem_is_feasible_with_measurement_noise(ferry):
    """Noisy measurements (plant.noise's sigmas) pressing the ship towards the wall: every step
    whose hard problem had a solution answers with every slack exactly zero; a slack appears
    only on a step the solver proved infeasible or stopped at its iteration limit."""
    settings = controller_settings(ferry, prediction="turning", reference_mode="trajectory")  # observer gains 0.1
    corridor = np.array([[-3000.0, -3000.0], [3000.0, -3000.0], [3000.0, 400.0], [-3000.0, 400.0]])  # ENU
    nu0 = np.array([2.5, 0.0, 0.0])
    x0 = np.concatenate([np.zeros(3), nu0, balance_thrust(ferry, nu0)])
    out, _ = fly(ferry, settings, x0, arc_path(2.5, 90.0 * DEG, 300.0, 20.0), 40, corridor=corridor,
                 check_every_s=10.0, noise_seed=4)
    for _, _, step, _ in out:
        if not (step.hard_infeasible or step.hard_iteration_limit):
            assert all(v == 0.0 for v in step.slacks.values()), step.slacks


def test_the_reference_is_sampled_at_the_prediction_times():
    """A path of an earlier step still gives this step's horizon; headings stay continuous."""
    times = np.array([0.0, 10.0, 20.0, 30.0])
    poses = np.array([[0.0, 0.0, 3.0], [10.0, 0.0, -3.1], [20.0, 0.0, -3.0], [30.0, 0.0, -2.9]])
    ref = sample_path(times - 10.0, poses, np.array([10.0, 0.0, 0.0]), 5.0, 5)
    assert np.allclose(ref[:, 0], [0.0, 5.0, 10.0, 15.0, 20.0, 20.0])
    assert np.all(np.abs(np.diff(ref[:, 2])) < 0.2)
    with pytest.raises(ValueError):
        sample_path(times + 1.0, poses, np.zeros(3), 5.0, 5)
    with pytest.raises(ValueError):
        sample_path(times[::-1], poses, np.zeros(3), 5.0, 5)
    bad = poses.copy()
    bad[1, 0] = math.nan
    with pytest.raises(ValueError):
        sample_path(times, bad, np.zeros(3), 5.0, 5)


def test_setpoint_preset_is_the_thesis_controller(ferry):
    """reference_mode setpoint with the parallel prediction: the same commands as before issue 17
    (the QP built once, no per-step Hessian)."""
    settings = controller_settings(ferry, prediction="parallel", reference_mode="setpoint")
    mpc = MpcController(ferry, settings)
    assert mpc.turning is None
    turning = MpcController(ferry, dataclasses.replace(settings, prediction="turning"))
    assert turning.turning is not None


def test_paths_carry_each_pose_at_its_own_time():
    """guidance/reference_path from j = 0 and mpc/predicted_path from j = 1: pose j stamped
    t_k + (first + j) Ts; the MPC node's decoding gives the times back after the header stamp."""
    from nav_msgs.msg import Path

    from ship_gnc_common import ros_conversions as conv

    etas = np.array([[0.0, 0.0, 0.1], [10.0, 1.0, 0.2], [20.0, 3.0, 3.1]])
    t_k, ts = 1_234_000_000_000, 10_000_000_000
    predicted = conv.timed_path_to_msg(Path(), etas, t_k, ts, "map", 1)
    assert conv.stamp_to_ns(predicted.header.stamp) == t_k
    assert [conv.stamp_to_ns(p.header.stamp) for p in predicted.poses] == [t_k + ts, t_k + 2 * ts, t_k + 3 * ts]
    reference = conv.timed_path_to_msg(Path(), etas, t_k, ts, "map")
    decoded = conv.timed_path_from_msg(reference)
    assert np.allclose(decoded[:, 0], [0.0, 10.0, 20.0])
    assert np.allclose(decoded[:, 1:3], etas[:, :2])
    assert np.allclose(np.angle(np.exp(1j * (decoded[:, 3] - etas[:, 2]))), 0.0, atol=1e-12)


@pytest.mark.parametrize("damping,added_mass", [(0.8, 1.2), (1.2, 0.8)])
def test_a_controller_model_off_by_twenty_percent_still_berths_without_offset(ferry, damping, added_mass):
    """Model mismatch (issue 17 item 5): the MPC's damping and added mass +-20 % off the plant's
    (mpc.model_damping_scale / model_added_mass_scale); the 30 m sideways berthing move still
    ends on the berth pose (integral action: no steady offset) without a slack, and the
    controller really used the scaled model."""
    settings = controller_settings(ferry, **MEASURED, model_damping_scale=damping, model_added_mass_scale=added_mass)
    x0, path, _ = manoeuvre(ferry, "lateral_berthing")
    out, dense = fly(ferry, settings, x0, path, 45, check_every_s=10.0)
    mpc = out[-1][3]
    assert np.allclose(mpc.vessel.damping_matrix, damping * ferry.damping_matrix)
    assert np.allclose(mpc.vessel.added_mass_matrix, added_mass * ferry.added_mass_matrix)
    final = dense[-1]
    assert math.hypot(final[0], final[1] - 30.0) < 0.5 and abs(final[2]) < 0.5 * DEG, final
    assert all(max(step.slacks.values()) == 0.0 for _, _, step, _ in out)


def test_mismatch_scales_and_rti_settings_outside_their_range_are_refused_naming_the_key(ferry):
    from ship_gnc_common.errors import ConfigError

    for key, value in (("model_damping_scale", 5.0), ("model_added_mass_scale", 0.1),
                       ("model_damping_scale", math.nan), ("rti.max_iterations", 0)):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            controller_settings(ferry, **{key: value})
