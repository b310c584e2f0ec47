"""guidance/reference_path's poses (issue 17): the route sailed at the speed schedule from the
ship's projection and speed, through the approach to the berth, then held."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ship_guidance.reference_trajectory import ReferenceTrajectory, TrajectorySettings
from ship_guidance.speed_schedule import SpeedSchedule, SpeedScheduleSettings
from ship_guidance.voronoi_planner import Waypoint

POINTS = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 400.0]])  # east 1 km, then north 400 m (ENU)
WAYPOINTS = [Waypoint(1000.0, 0.0, 0.5 * math.pi, "voronoi"),
             Waypoint(1000.0, 400.0, -0.5 * math.pi, "berth", leg_yaw_rad=-0.5 * math.pi)]  # stern first


def trajectory(**kw) -> ReferenceTrajectory:
    schedule = SpeedSchedule(POINTS, SpeedScheduleSettings(), 180.0)
    return ReferenceTrajectory(schedule, WAYPOINTS, TrajectorySettings(**kw))


def test_the_poses_keep_the_schedule_and_the_acceleration_limit():
    traj = trajectory(step_s=10.0, horizon_s=2000.0, acceleration_mps2=0.01)
    s = traj.distances(0.0, 0.0)
    assert len(s) == 201 and s[0] == 0.0
    speed = np.diff(s) / 10.0
    assert np.all(speed >= 0.0)
    assert np.all(np.diff(speed) <= 0.01 * 10.0 * 1.02)  # the acceleration limit (2 %: the distance grid)
    mid = 0.5 * (s[:-1] + s[1:])
    limit = np.array([max(traj.schedule.limit_at(a), traj.schedule.limit_at(b)) for a, b in zip(s[:-1], s[1:])])
    assert np.all(speed <= limit + 1e-6), float(np.max(speed - limit))
    assert s[-1] == traj.schedule.total_m  # the berth reached within the horizon, then held
    assert mid[0] < mid[-1]


def test_headings_follow_the_legs_and_the_berth_is_held():
    traj = trajectory(step_s=10.0, horizon_s=3000.0)
    poses = traj.poses(100.0, 0, 2.0)
    on_first = poses[:, 1] < 1e-9
    assert np.allclose(poses[on_first & (poses[:, 0] < 999.0), 2], 0.0)  # along the first leg: east
    approach = poses[:, 1] > 1e-6
    assert np.allclose(np.mod(poses[approach, 2] + math.pi, 2 * math.pi), 0.5 * math.pi)  # berth heading, stern first
    assert np.allclose(poses[-1, :2], [1000.0, 400.0])
    assert np.all(np.abs(np.diff(poses[:, 2])) <= math.pi)  # continuous: no wrap jumps
    # from the ship's speed: it starts at 2 m/s, not from rest
    assert abs((poses[1, 0] - poses[0, 0]) / 10.0 - 2.0) < 0.2


def test_a_sharp_waypoint_is_reached_at_rest_and_turned_in_place():
    """The 90-degree waypoint (east leg, then the stern-first approach north) is more than
    turn_in_place_deg: the path brakes to rest there within the acceleration limit, holds the
    waypoint while the heading turns at turn_rate_degps, then starts the next leg from rest.
    A ship already at the waypoint turns on from its own heading (part of the turn done)."""
    traj = trajectory(step_s=10.0, horizon_s=600.0, acceleration_mps2=0.01, turn_rate_degps=0.75)
    poses = traj.poses(900.0, 0, 1.0, 0.0)
    at_corner = np.hypot(poses[:, 0] - 1000.0, poses[:, 1]) < 1e-6
    held = np.flatnonzero(at_corner)
    assert len(held) >= 11  # 90 deg at 0.75 deg/s: 120 s at the waypoint
    turn = np.diff(poses[held[0]:held[-1] + 1, 2]) / 10.0
    assert np.all(np.abs(turn) <= math.radians(0.75) + 1e-9)  # never faster than the turn rate
    assert abs(poses[held[0], 2]) <= math.radians(7.5) + 1e-9  # arrives on the first leg's heading
    assert np.allclose(poses[held[-1] + 1:, 2], -0.5 * math.pi)  # leaves on the approach's
    speed = np.hypot(*np.diff(poses[:, :2], axis=0).T) / 10.0
    assert np.all(np.abs(np.diff(speed)) <= 0.01 * 10.0 * 1.05)  # braking and starting within the limit
    # already at the waypoint, turned a third of the way: the rest of the turn, then the leg
    part = traj.poses(1000.0, 0, 0.0, -math.pi / 6)
    assert abs(part[0, 2] + math.pi / 6) < 1e-9
    still = np.flatnonzero(np.hypot(part[:, 0] - 1000.0, part[:, 1]) < 1e-6)
    assert 7 <= len(still) <= 10  # 60 deg left: 80 s
    # a waypoint turning less than turn_in_place_deg is sailed through at speed (as before)
    gentle = trajectory(step_s=10.0, horizon_s=600.0, turn_in_place_deg=100.0).poses(900.0, 0, 1.0, 0.0)
    assert np.sum(np.hypot(gentle[:, 0] - 1000.0, gentle[:, 1]) < 1e-6) <= 1


def test_a_turn_in_place_once_begun_waits_for_a_ship_set_back_behind_its_waypoint():
    """A current sets the turning ship back 15 m behind the waypoint, a third of the turn done:
    with the turn begun the waypoint is held and the turn goes on from the ship's heading; the
    old rule (projection at the waypoint only) restarted it from the leg's heading."""
    traj = trajectory(step_s=10.0, horizon_s=600.0, acceleration_mps2=0.01, turn_rate_degps=0.75)
    assert traj.at_turn(1000.0, 0) and not traj.at_turn(985.0, 0) and not traj.at_turn(1000.0, 1)
    waits = traj.poses(985.0, 0, 0.0, -math.pi / 6, turn_begun=True)
    assert np.allclose(waits[0], [1000.0, 0.0, -math.pi / 6])
    still = np.flatnonzero(np.hypot(waits[:, 0] - 1000.0, waits[:, 1]) < 1e-6)
    assert still[0] == 0 and 7 <= len(still) <= 10  # the 60 deg left, 80 s, then the leg
    restarts = traj.poses(985.0, 0, 0.0, -math.pi / 6)
    assert abs(restarts[0, 2]) < 1e-9 and restarts[0, 0] < 1000.0  # the leg's heading, behind the waypoint


def test_guidance_keeps_a_begun_turn_until_the_leg_is_left():
    """The guidance block: a ship that reached the turn waypoint and is set back behind it still
    gets the turn going on from its heading (the reference waits for the ship)."""
    from gnc_testkit import CONFIG
    from ship_gnc_common import frames
    from ship_gnc_common.stack_config import node_defaults
    from ship_guidance.guidance_step import GuidanceBlock, PoseInput
    from ship_guidance.mission import build_mission

    mission = build_mission({**node_defaults("guidance", CONFIG / "ship_gnc.yaml"), "scenario": "south_harbour"},
                            "test")
    block = GuidanceBlock(mission, 30 * 10**9)
    leg, _, dyaw = block.trajectory._turns[0]
    wps = mission.route.waypoints
    wp, before = wps[leg], wps[leg - 1]
    leg_yaw = block.trajectory._yaw[leg]
    block.switcher.active = leg
    back = np.array([wp.x_m - before.x_m, wp.y_m - before.y_m])
    back = 15.0 * back / np.linalg.norm(back)
    poses = [(wp.x_m, wp.y_m, leg_yaw), (wp.x_m - back[0], wp.y_m - back[1], leg_yaw + dyaw / 3)]
    for k, (x, y, yaw) in enumerate(poses):
        assert block.step_pose(PoseInput(k * 10**10, "map", frames.pose_enu_to_ned(x, y, yaw)), k * 10**10)
        assert block.switcher.active == leg
        path = block.reference_path()
        n, e, psi = path[0]
        assert math.hypot(e - wp.x_m, n - wp.y_m) < 1e-6  # the waypoint held
        _, _, first_yaw = frames.pose_ned_to_enu(path[0])
        assert abs(math.remainder(first_yaw - yaw, 2 * math.pi)) < 1e-6  # on from the ship's heading


def test_the_poses_never_outrun_the_speed_cap():
    """The step's published limit (the MPC's speed rows hold it over the whole horizon) caps
    the speed along the route: a reference faster than the rows sails away from a ship they
    hold back, and the MPC then yawed to use both |surge| and |sway| at the limit."""
    traj = trajectory(step_s=10.0, horizon_s=600.0)
    free = np.diff(traj.distances(100.0, 2.0)) / 10.0
    assert free.max() > 1.0  # without a cap the schedule's cruise speed
    for cap in (0.1, 0.5, 1.3):
        s = traj.distances(100.0, 2.0, speed_cap_mps=cap)
        assert np.all(np.diff(s) / 10.0 <= cap + 1e-9), cap
        assert s[-1] > s[0]  # still under way
    held = traj.distances(100.0, 0.0, speed_cap_mps=0.0)
    assert np.all(held - 100.0 < 1e-3)  # a zero limit holds the ship's projection


def test_a_ship_starting_far_off_its_first_leg_turns_onto_it_in_place():
    """A start heading 135 degrees off the first leg (more than turn_in_place_deg): the ship's
    projection is held while the heading turns at turn_rate_degps the shorter way, then the leg
    is sailed from rest; a start within the threshold sets off along the leg at once."""
    traj = trajectory(step_s=10.0, horizon_s=600.0, acceleration_mps2=0.01, turn_rate_degps=0.75)
    start_yaw = math.radians(135.0)
    assert traj.needs_start_turn(start_yaw, 0) and not traj.needs_start_turn(math.radians(30.0), 0)
    poses = traj.poses(0.0, 0, 0.0, start_yaw, start_turn=True)
    assert abs(poses[0, 2] - start_yaw) < 1e-9  # from the ship's heading
    still = np.flatnonzero(np.hypot(poses[:, 0], poses[:, 1]) < 1e-6)
    assert still[0] == 0 and 17 <= len(still) <= 19  # 135 deg at 0.75 deg/s: 180 s in place
    turn = np.diff(poses[still[0]:still[-1] + 1, 2])
    assert np.all(turn < 0.0) and np.all(np.abs(turn) / 10.0 <= math.radians(0.75) + 1e-9)  # the shorter way
    assert np.allclose(poses[still[-1] + 1:, 2] % (2 * math.pi), 0.0, atol=1e-9)  # then on the leg's heading
    assert np.all(np.abs(np.diff(np.hypot(*np.diff(poses[:, :2], axis=0).T))) <= 0.01 * 10.0 * 10.0 * 1.05)
    assert traj.start_turn_done(math.radians(7.0), 0) and not traj.start_turn_done(math.radians(9.0), 0)


def test_guidance_turns_a_ship_in_place_at_the_start_and_caps_its_path_at_the_speed_limit():
    """The guidance block: a ship starting headed away from its first leg gets a path that
    holds its position while it turns, until less than one step's turn is left; and no step
    of any reference path is faster than the speed limit published with it."""
    from gnc_testkit import CONFIG
    from ship_gnc_common import frames
    from ship_gnc_common.stack_config import node_defaults
    from ship_guidance.guidance_step import GuidanceBlock, PoseInput
    from ship_guidance.mission import build_mission

    mission = build_mission({**node_defaults("guidance", CONFIG / "ship_gnc.yaml"), "scenario": "south_harbour"},
                            "test")
    block = GuidanceBlock(mission, 30 * 10**9)
    x0, y0 = mission.route.points[0]
    leg_yaw = block.trajectory._yaw[0]
    away = leg_yaw + math.radians(150.0)
    out = block.step_pose(PoseInput(0, "map", frames.pose_enu_to_ned(x0, y0, away)), 0)
    path = np.array([frames.pose_ned_to_enu(p) for p in block.reference_path()])
    assert np.allclose(path[:5, :2], [x0, y0], atol=1e-6)  # held where it is while it turns
    assert abs(math.remainder(path[0, 2] - away, 2 * math.pi)) < 1e-9
    # turned to within one step's turn of the leg: it sails off along the leg
    block.step_pose(PoseInput(10**10, "map", frames.pose_enu_to_ned(x0, y0, leg_yaw + math.radians(5.0))), 10**10)
    path = np.array([frames.pose_ned_to_enu(p) for p in block.reference_path()])
    assert np.hypot(*(path[-1, :2] - [x0, y0])) > 10.0
    assert abs(math.remainder(path[1, 2] - leg_yaw, 2 * math.pi)) < 1e-9
    # along the whole route: every path's step speed within the limit published with it
    pts = mission.speed_schedule.position(np.linspace(0.0, mission.speed_schedule.total_m, 120))
    for k, (x, y) in enumerate(pts, start=2):
        stamp = k * 10**10
        out = block.step_pose(PoseInput(stamp, "map", frames.pose_enu_to_ned(x, y, leg_yaw)), stamp)
        steps = np.hypot(*np.diff(block.reference_path()[:, :2], axis=0).T) / 10.0
        assert steps.max() <= max(out.speed_limit_mps) + 1e-9, (k, steps.max(), out.speed_limit_mps)


@st.composite
def routes(draw):
    """A route built to be valid: the start, 1-3 turning waypoints, an approach point and the
    berth, legs of 100-1500 m turning by up to 150 degrees; and a moment on it to plan from."""
    n = draw(st.integers(1, 3)) + 2
    heading = draw(st.floats(-math.pi, math.pi))
    pts, wps = [np.zeros(2)], []
    for i in range(n):
        heading += math.radians(draw(st.floats(-150.0, 150.0))) if i else 0.0
        length = draw(st.floats(100.0, 1500.0))
        pts.append(pts[-1] + length * np.array([math.cos(heading), math.sin(heading)]))
        kind = "berth" if i == n - 1 else ("approach" if i == n - 2 else "voronoi")
        wps.append(Waypoint(float(pts[-1][0]), float(pts[-1][1]), heading, kind,
                            leg_yaw_rad=heading if kind == "berth" else None))
    schedule = SpeedSchedule(np.array(pts), SpeedScheduleSettings(), 180.0)
    s0 = draw(st.floats(0.0, 1.0)) * schedule.total_m
    leg = int(min(np.searchsorted(schedule.cumulative_m, s0, side="right") - 1, n - 1))
    return schedule, wps, s0, leg


@given(case=routes(), v0=st.floats(0.0, 3.0), cap=st.one_of(st.just(math.inf), st.floats(0.02, 3.0)),
       yaw_now=st.floats(-math.pi, math.pi), start_turn=st.booleans())
@settings(max_examples=150)
def test_property_every_path_keeps_the_cap_the_acceleration_and_the_turn_rate(case, v0, cap, yaw_now, start_turn):
    """On random routes, from anywhere on them: the speed along the route never exceeds the cap
    (or the schedule), never rises faster than the acceleration limit allows from rest or the
    ship's speed, the distances never go back, and a start turn holds the ship's projection
    while its heading turns no faster than the turn rate, from the ship's heading."""
    schedule, wps, s0, leg = case
    step, rate, accel = 10.0, math.radians(0.75), 0.01
    traj = ReferenceTrajectory(schedule, wps, TrajectorySettings(step_s=step, horizon_s=400.0,
                                                                 acceleration_mps2=accel, turn_rate_degps=0.75))
    start_turn = start_turn and leg == 0 and traj.needs_start_turn(yaw_now, 0)
    s = traj.distances(s0, v0, leg, yaw_now, speed_cap_mps=cap, start_turn=start_turn)
    speed = np.diff(s) / step
    assert abs(s[0] - s0) < 1e-6 and np.all(speed >= -1e-9)
    assert np.all(speed <= min(cap, float(np.max(schedule.limit))) * (1.0 + 1e-9) + 1e-9), (cap, speed.max())
    top = max(v0, 0.0) + accel * step * np.arange(1, len(speed) + 1) * 1.05 + 1e-6  # never above v0 + a t
    assert np.all(speed <= top)
    poses = traj.poses(s0, leg, v0, yaw_now, speed_cap_mps=cap, start_turn=start_turn)
    assert np.all(np.isfinite(poses)) and np.all(np.abs(np.diff(poses[:, 2])) <= math.pi)
    if start_turn:
        assert abs(math.remainder(poses[0, 2] - yaw_now, 2 * math.pi)) < 1e-9
        held = np.flatnonzero(np.abs(s - s0) < 1e-9)
        assert held[0] == 0 and len(held) >= 2  # more than 45 degrees to turn: more than one step in place
        turn = np.abs(np.diff(poses[held[0]:held[-1] + 1, 2]))
        assert np.all(turn <= rate * step * (1.0 + 1e-9))
