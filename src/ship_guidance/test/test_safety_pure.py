"""Corridor, thrust authority and abort without ROS (issue 9): properties on random harbours,
the estimate against a simulated current, the abort rule and the MPC step's corridor rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, MultiPolygon, Point, Polygon

from ship_gnc_common.frames import wrap_angle
from ship_gnc_common.nav_state import NavState
from ship_gnc_model.dynamics import damping_force
from ship_gnc_model.hull import hull_polygon
from ship_guidance.corridor import CorridorSettings, corridor, obstacles_of, route_ahead, route_polyline
from ship_guidance.safety import SafetyMonitor, SafetySettings
from ship_mpc.obstacle_rows import corridor_in_vessel_frame, half_planes
from ship_mpc.thrust_authority import ThrustAuthority

NS = 1_000_000_000


def random_harbour(seed: int):
    """Random convex islands and a quay around a free start, plus a random route."""
    rng = np.random.default_rng(seed)
    islands = []
    for _ in range(rng.integers(3, 9)):
        centre = rng.uniform(-800.0, 800.0, 2)
        if np.hypot(*centre) < 250.0:
            continue  # keep the ship's surroundings free
        pts = centre + rng.normal(scale=rng.uniform(30.0, 200.0), size=(8, 2))
        islands.append(shapely.MultiPoint(pts).convex_hull)
    land = shapely.union_all(islands) if islands else MultiPolygon()
    quay = LineString([(rng.uniform(-900, 900), 500.0), (rng.uniform(-900, 900), 520.0)])
    heading = rng.uniform(-math.pi, math.pi)
    waypoints = np.array([[math.cos(heading) * d, math.sin(heading) * d] for d in (300.0, 700.0)])
    waypoints[1] += rng.normal(scale=150.0, size=2)
    return land, [quay], heading, waypoints


@pytest.mark.parametrize("seed", range(12))
def test_corridor_is_convex_free_water_containing_the_ship(seed):
    land, quays, heading, waypoints = random_harbour(seed)
    obstacles = obstacles_of(land, quays)
    hull = hull_polygon(0.0, 0.0, heading, 180.0, 28.0)
    assert not hull.intersects(obstacles), "the generator keeps 250 m around the ship free"
    path = route_ahead(np.zeros(2), waypoints, 800.0, 20.0)
    vertices = corridor(obstacles, hull, path, CorridorSettings())
    region = Polygon(vertices)
    assert region.is_valid and region.area > 0.0
    assert region.convex_hull.area == pytest.approx(region.area, rel=1e-9)  # convex
    assert region.buffer(1e-6).contains(hull)  # the ship's outline is inside
    assert region.buffer(-2e-3).intersection(obstacles).is_empty  # free water: obstacles at most touch it
    normals, offsets = half_planes(vertices)  # and the MPC can read it
    assert np.all(normals @ np.array([0.0, 0.0]) <= offsets + 1e-9)


def test_corridor_reaches_along_a_straight_channel_and_stops_at_its_banks():
    banks = MultiPolygon([Polygon([(-100, -2000), (-60, -2000), (-60, 2000), (-100, 2000)]),
                          Polygon([(60, -2000), (100, -2000), (100, 2000), (60, 2000)])])
    hull = hull_polygon(0.0, 0.0, math.pi / 2, 100.0, 20.0)
    path = route_ahead(np.zeros(2), np.array([[0.0, 1000.0]]), 800.0, 20.0)
    region = Polygon(corridor(banks, hull, path, CorridorSettings()))
    assert region.contains(Point(0.0, 790.0))
    minx, _, maxx, _ = region.bounds
    assert minx == pytest.approx(-60.0, abs=1e-6) and maxx == pytest.approx(60.0, abs=1e-6)


@pytest.mark.parametrize("seed", range(40))
def test_corridor_along_a_straight_quay_ends_on_the_quay_whatever_the_heading(seed):
    """A ship lying close along a straight quay wall, slightly yawed: all water between hull and
    wall is free and convex, so the corridor's edge on that side is the wall line itself (a cut
    tilted with the hull would take metres of it away from a ship 6 m off the wall)."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-math.pi, math.pi)  # the wall's direction in the map
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    wall_local = np.array([[-400.0, 0.0], [400.0, 0.0], [400.0, -60.0], [-400.0, -60.0]])  # land: y' < 0
    land = Polygon(wall_local @ rot.T)
    length, beam = 180.0, 28.0
    along = rng.uniform(-150.0, 150.0)
    yaw_err = rng.uniform(-0.12, 0.12)  # up to ~7 degrees off the wall's direction
    gap = rng.uniform(0.5, 10.0)  # nearest hull point to the wall
    probe = hull_polygon(0.0, 0.0, yaw_err, length, beam)
    offset = gap - probe.bounds[1]  # lift the hull so that its lowest point is `gap` above the wall
    centre = rot @ np.array([along, offset])
    hull = hull_polygon(centre[0], centre[1], theta + yaw_err, length, beam)
    assert hull.distance(land) == pytest.approx(gap, abs=1e-6)
    heading = np.array([c, s]) * (1.0 if rng.uniform() < 0.5 else -1.0)
    path = route_ahead(centre, centre + 150.0 * heading[None, :], 150.0, 20.0)
    region = Polygon(corridor(obstacles_of(land, []), hull, path, CorridorSettings()))
    assert region.buffer(1e-6).contains(hull)
    assert region.buffer(-2e-3).intersection(land).is_empty
    # the strip between the hull and the wall, beside the hull, belongs to the corridor
    local = np.array(region.exterior.coords) @ rot  # back into the wall's frame
    assert local[:, 1].min() == pytest.approx(0.0, abs=1e-6)
    strip = Polygon(np.array([[along - 60.0, 1e-3], [along + 60.0, 1e-3], [along + 60.0, gap * 0.5],
                              [along - 60.0, gap * 0.5]]) @ rot.T)
    assert region.buffer(1e-6).contains(strip)


def test_corridor_frame_conversion_puts_a_map_point_where_the_ship_sees_it():
    # ship at east 100, north 200, heading east (NED psi = 90 deg); a square around a point
    # 50 m east of it, i.e. 50 m ahead in the vessel-parallel frame
    origin = np.array([200.0, 100.0, math.pi / 2])
    square = np.array([[140, 190], [160, 190], [160, 210], [140, 210.0]])  # x east, y north
    normals, offsets = corridor_in_vessel_frame(square, origin)
    ahead = np.array([50.0, 0.0])
    assert np.all(normals @ ahead < offsets)  # inside
    assert np.any(normals @ np.array([0.0, 50.0]) > offsets)  # 50 m to starboard is outside


def test_non_convex_corridor_is_refused():
    with pytest.raises(ValueError, match="convex"):
        half_planes(np.array([[0, 0], [10, 0], [5, 2], [10, 10], [0, 10.0]]))


def steady_state(vessel, current_body: np.ndarray) -> np.ndarray:
    """The navigation state of a ship holding still against ``current_body`` (FRD)."""
    state = np.zeros(18)
    state[15:18] = damping_force(vessel, -current_body)
    return state


def test_thrust_need_turns_the_estimated_current_into_the_berth_frame(ferry):
    """Holding still at heading 0 against 0.6 m/s from the east (the current sets west), the
    need at a berth heading north-west is the damping of that current seen from there."""
    auth = ThrustAuthority(ferry, ferry.thrusters.min_force, ferry.thrusters.max_force, 10.0, 0.0, min_samples=1)
    current_ned = np.array([0.0, -0.6])
    need = auth.update(steady_state(ferry, np.array([current_ned[0], current_ned[1], 0.0])), 0.0, -math.pi / 4)
    assert np.allclose(need.current_ned_mps, current_ned, atol=1e-9)
    c, s = math.cos(-math.pi / 4), math.sin(-math.pi / 4)
    seen = np.array([c * current_ned[0] + s * current_ned[1], -s * current_ned[0] + c * current_ned[1], 0.0])
    assert np.allclose(need.need, damping_force(ferry, -seen), rtol=1e-9)
    assert np.all(need.share >= 0.0)


@pytest.mark.slow
def test_thrust_need_of_a_simulated_current_matches_the_thrust_that_holds(ferry):
    """Closed loop holding a pose in 0.5 m/s across the bow: the need at that heading is the
    steady thrust the integral action settles on (within 5 % of the sway limit)."""
    from ship_gnc_sim.closed_loop import simulate
    from ship_gnc_sim.experiments import controller_settings
    from ship_plant.disturbances import DisturbanceSettings

    settings = controller_settings(ferry, **{"constraints.speed.enabled": False,
                                             "constraints.obstacle.enabled": False})
    dist = DisturbanceSettings(current_speed_mps=0.5, current_set_toward_rad=math.pi / 2)
    run = simulate(ferry, settings, np.zeros(3), 3000.0, disturbances=dist)
    auth = ThrustAuthority(ferry, ferry.thrusters.min_force, ferry.thrusters.max_force, 10.0, 120.0)
    eta, nu, tau = run.array("eta"), run.array("nu"), run.array("tau")
    need = None
    for k in range(1, len(eta)):
        state = np.zeros(18)
        state[3:6] = nu[k] - nu[k - 1]
        state[12:15], state[15:18] = nu[k], tau[k]
        need = auth.update(state, float(eta[k, 2]), 0.0)
    assert need is not None
    assert abs(need.need[1] - tau[-1, 1]) < 0.05 * ferry.thrusters.max_force[1]
    assert abs(need.current_ned_mps[1] - 0.5) < 0.05


class _Wp:
    def __init__(self, x, y, yaw):
        self.x_m, self.y_m, self.yaw_rad = x, y, yaw


def monitor(share=0.85, legs=100):
    harbour = type("H", (), {"land": Polygon([(-50, 900), (50, 900), (50, 1000), (-50, 1000)]), "quays": []})()
    wps = [_Wp(0, 300, math.pi / 2), _Wp(0, 600, math.pi / 2), _Wp(0, 850, math.pi / 2)]
    settings = SafetySettings(True, CorridorSettings(), True, share, 600.0, 1500.0, 0.2, legs, 1)
    return SafetyMonitor(settings, harbour, wps, 180.0, 28.0, np.array([-4e6, -1e6, -4e8]),
                         np.array([4e6, 1e6, 4e8]), np.diag([2e5, 7e5, 1e10]))


def test_abort_names_the_dof_and_need_vs_limit_and_picks_a_clear_stand_off():
    m = monitor()
    assert m.check_need(np.array([1e5, 0.84e6, 0.0]), 1, 0.0, 500.0) is None
    # berth heading north (ENU yaw pi/2); the need pushes to port (-Y): the current sets east
    abort = m.check_need(np.array([0.0, -0.9e6, 0.0]), 1, 0.0, 500.0)
    assert abort is not None and "sway" in abort.reason and "9e+05" in abort.reason and "1e+06" in abort.reason
    x, y, yaw = abort.stand_off
    assert m.clearance(x, y) >= m.clearance(0.0, 500.0)  # never closer to land than where it gave up
    assert abs(wrap_angle(yaw - math.pi)) < 1e-9  # bow into a current setting east: pointing west
    assert m.check_need(np.array([0.0, 2e6, 0.0]), 2, 0.0, 700.0) is None  # once aborted, stays so


def test_abort_only_on_the_legs_it_checks():
    m = monitor(legs=1)
    assert m.check_need(np.array([0.0, 0.95e6, 0.0]), 1, 0.0, 500.0) is None  # not yet on the berth leg
    assert m.check_need(np.array([0.0, 0.95e6, 0.0]), 2, 0.0, 700.0) is not None


def nav(stamp_s: float) -> NavState:
    return NavState(np.zeros(18), np.array([10.0, 0.0, 0.0]), np.zeros(3), round(stamp_s * NS))


def test_mpc_step_treats_a_stale_or_lost_corridor_like_a_stale_state(ferry):
    from ship_gnc_sim.experiments import controller_settings
    from ship_mpc.controller import MpcController
    from ship_mpc.mpc_step import MpcBlock, MpcInput, Stamped

    block = MpcBlock(MpcController(ferry, controller_settings(ferry)), 30 * NS, NS, corridor_max_age_ns=30 * NS)
    box = Stamped(0, np.array([[-500, -500], [500, -500], [500, 500], [-500, 500.0]]))
    assert block.step(MpcInput(nav(0.0)), 0).rejected is None  # none yet: no rows, no fallback
    ok = block.step(MpcInput(nav(10.0), Stamped(10 * NS, box.value)), 10 * NS)
    assert ok.rejected is None and ok.step is not None
    for t in (20.0, 30.0, 40.0):  # the same corridor, up to corridor_max_age old
        assert block.step(MpcInput(nav(t), Stamped(10 * NS, box.value)), round(t * NS)).rejected is None
    stale = block.step(MpcInput(nav(50.0), Stamped(10 * NS, box.value)), 50 * NS)
    assert stale.rejected == "corridor_stale" and block.rejected["corridor_stale"] == 1
    lost = block.step(MpcInput(nav(60.0)), 60 * NS)
    assert lost.rejected == "corridor_lost" and np.array_equal(lost.u, np.zeros(3))  # held once, then zero
    bad = block.step(MpcInput(nav(70.0), Stamped(70 * NS, np.array([[0, 0], [1, 0], [0.5, 0.2], [1, 1], [0, 1.0]]))),
                     70 * NS)
    assert bad.rejected == "corridor_malformed"
    again = block.step(MpcInput(nav(80.0), Stamped(80 * NS, box.value)), 80 * NS)
    assert again.rejected is None and np.all(np.isfinite(again.u))


def test_corridor_at_a_quay_corner_is_grown_not_left_at_the_seed():
    """Regression: alongside the South Harbour quay, a cut through the quay's end left a
    degenerate point on the region's corner that the cuts crept along 1 mm at a time until
    the corridor fell back to the hull itself (every hull corner then on its edge)."""
    from ship_gnc_run.stack import stack_parameters

    mission = stack_parameters("south_harbour").mission
    harbour = mission.scenario.harbour
    obstacles = obstacles_of(harbour.land, list(harbour.quays))
    x, y, yaw = -1930.1172437419464, 1957.0603169926162, -1.5707670735484225
    hull = hull_polygon(x, y, yaw, mission.vessel.length_m, mission.vessel.beam_m)
    berth = np.array([[w.x_m, w.y_m] for w in mission.route.waypoints[-1:]])
    region = Polygon(corridor(obstacles, hull, route_ahead(np.array([x, y]), berth, 60.0, 20.0)))
    assert region.area > 50.0 * hull.area
    assert region.exterior.distance(hull) > 5.0  # the quay 5.9 m off the hull is the nearest edge
    assert region.buffer(-2e-3).intersection(obstacles).is_empty  # nothing enters deeper than 2 mm


def test_a_dof_held_at_its_limit_needs_at_least_the_limit(ferry):
    """A ship drifting with sway at its limit is not in the steady balance the estimate reads;
    after ``saturated_steps`` steps at the limit the need in that DOF is the limit itself."""
    # a slow filter: the saturated steps barely move the estimate, so the rule shows alone
    auth = ThrustAuthority(ferry, ferry.thrusters.min_force, ferry.thrusters.max_force, 10.0, 1e6,
                           min_samples=1, saturated_steps=3)
    state = steady_state(ferry, np.array([0.0, 0.3, 0.0]))  # a modest current: need well below the limit
    low = auth.update(state, 0.0, 0.0)
    assert low.share[1] < 0.5
    state[16] = ferry.thrusters.max_force[1]  # sway thrust at its limit, step after step
    shares = [auth.update(state, 0.0, 0.0).share[1] for _ in range(3)]
    assert shares[0] < 1.0 and shares[-1] == pytest.approx(1.0)
    state[16] = 0.5 * ferry.thrusters.max_force[1]  # off the limit: the estimate again
    assert auth.update(state, 0.0, 0.0).share[1] < 1.0


@pytest.mark.parametrize(("dof", "speed", "counts"), [(1, 0.3, False), (1, 0.02, True), (1, -0.2, True),
                                                    (0, 0.5, False), (0, -0.1, True), (2, math.radians(0.2), False),
                                                    (2, 0.0, True)])
def test_a_dof_at_its_limit_counts_only_while_it_does_not_win_ground(ferry, dof, speed, counts):
    """Saturation is the sea winning only when the limit buys no motion its way: a DOF at its
    limit moving the ship in the thrust's direction faster than ``saturated_moving`` (a
    manoeuvre: a ship crossing a current to regain its track) does not count; held still or
    pushed back, it does (and after ``saturated_steps`` the need is the limit)."""
    lo, hi = ferry.thrusters.min_force, ferry.thrusters.max_force
    auth = ThrustAuthority(ferry, lo, hi, 10.0, 120.0, min_samples=10, saturated_steps=3,
                           saturated_moving=(0.05, math.radians(0.05)))
    state = np.zeros(18)
    state[15 + dof] = lo[dof]  # pushing to port / astern / anticlockwise at the limit
    state[12 + dof] = -speed  # ... and moving that way at ``speed`` (negative: pushed back)
    state[14] = state[14] if dof == 2 else math.radians(0.5)  # turning: no steady estimate, the rule alone
    needs = [auth.update(state, 0.0, 0.0) for _ in range(3)]
    assert (needs[-1] is not None and needs[-1].share[dof] == pytest.approx(1.0)) == counts


@pytest.mark.parametrize(("surge_mps", "counts"), [(0.0, True), (0.9, True), (1.1, False), (2.5, False)])
def test_a_dof_at_its_limit_counts_only_while_the_ship_is_slow(ferry, surge_mps, counts):
    """Under way a DOF at its limit holds the track at that heading: it says nothing of the
    berth's need (generated harbour 354: sway held against a wind abeam of the route, turned into
    the berth's axes, read as 100 % of surge at a berth needing 29 %), so a saturated step
    counts only while the ship is slower than ``saturated_max_speed`` over ground."""
    lo, hi = ferry.thrusters.min_force, ferry.thrusters.max_force
    auth = ThrustAuthority(ferry, lo, hi, 10.0, 120.0, min_samples=10, saturated_steps=3,
                           saturated_moving=(0.05, math.radians(0.05)), saturated_max_speed_mps=1.0)
    state = np.zeros(18)
    state[16] = hi[1]  # sway at its limit, the ship held sideways (no sway speed)
    state[12] = surge_mps  # ... while sailing ahead at this speed
    state[14] = math.radians(0.5)  # turning: no steady estimate, the rule alone
    needs = [auth.update(state, 0.0, 1.0) for _ in range(4)]
    assert (needs[-1] is not None) == counts
    if counts:
        assert max(needs[-1].share) == pytest.approx(1.0)


@pytest.mark.parametrize(("offset_deg", "counts"), [(0.0, True), (15.0, True), (45.0, False), (90.0, False),
                                                   (170.0, True), (-165.0, True)])
def test_a_dof_at_its_limit_counts_only_with_the_ship_near_the_berths_axes(ferry, offset_deg, counts):
    """The rule turns the thrust a DOF holds at its limit into the berth's axes, which a wind
    does not follow (its force goes with the angle of attack): held across the berth's axes
    (a turn onto a wall berth in a 20 m/s wind) it read 100 % at berths needing 23-66 %, so
    a step counts only while the ship's axes lie within ``saturated_max_heading_offset`` of
    the berth's, either way round (berthing stern first is the same axes)."""
    lo, hi = ferry.thrusters.min_force, ferry.thrusters.max_force
    auth = ThrustAuthority(ferry, lo, hi, 10.0, 120.0, min_samples=10, saturated_steps=3,
                           saturated_moving=(0.05, math.radians(0.05)),
                           saturated_max_heading_offset_rad=math.radians(20.0))
    state = np.zeros(18)
    state[16] = hi[1]  # sway at its limit, the ship held sideways at rest
    state[14] = math.radians(0.5)  # turning: no steady estimate, the rule alone
    berth = 0.3
    needs = [auth.update(state, berth + math.radians(offset_deg), berth) for _ in range(4)]
    assert (needs[-1] is not None) == counts


def test_force_model_keeps_a_bias_earth_fixed(ferry):
    """The thesis's bias: 1 MN north on a ship heading east (a sway force there) is a surge
    force of 1 MN at a berth heading north, whatever the damping (model force)."""
    auth = ThrustAuthority(ferry, ferry.thrusters.min_force, ferry.thrusters.max_force, 10.0, 0.0,
                           min_samples=1, model="force")
    state = np.zeros(18)
    state[16] = 1e6  # heading east, FRD +Y (starboard) is south: the sway thrust that balances 1 MN north
    need = auth.update(state, math.pi / 2, 0.0)
    assert np.allclose(need.current_ned_mps, [1e6, 0.0, 0.0], atol=1e-6)
    assert np.allclose(need.need, [-1e6, 0.0, 0.0], atol=1e-6)  # astern thrust at a north-facing berth


def test_a_dof_held_at_its_limit_needs_the_whole_authority_without_a_steady_estimate(ferry):
    """Set sideways by a cross current with sway at its limit while yawing (never steady): no
    balance can be read, but after ``saturated_steps`` at the limit the need is the whole sway
    authority, in the direction the ship pushes, turned into the berth's axes."""
    lo, hi = ferry.thrusters.min_force, ferry.thrusters.max_force
    auth = ThrustAuthority(ferry, lo, hi, 10.0, 120.0, min_samples=10, saturated_steps=3)
    state = np.zeros(18)
    state[14] = math.radians(0.5)  # turning: no steady sample is taken
    state[15:18] = [2e5, hi[1], 0.0]  # sway pushing to starboard at its limit
    heading_north, berth_south = 0.0, math.pi
    needs = [auth.update(state, heading_north, berth_south) for _ in range(3)]
    assert needs[0] is None and needs[1] is None and auth.samples == 0
    need = needs[2]
    assert need is not None and not need.estimated
    # starboard at heading north is east, which is port at the berth heading south
    assert need.need[1] == pytest.approx(lo[1]) and need.share[1] == pytest.approx(1.0)
    assert need.need[0] == pytest.approx(-2e5)
    state[15:18] = [2e5, 0.5 * hi[1], 0.0]  # off the limit: the rule lets go
    assert auth.update(state, heading_north, berth_south) is None


def reuse_along_a_random_route(seed: int) -> int:
    """Steps along a random route with reuse on and off, checking every answer; the reuses."""
    land, quays, heading, waypoints = random_harbour(seed)
    harbour = type("H", (), {"land": land, "quays": quays})()
    wps = [_Wp(float(x), float(y), heading) for x, y in waypoints]
    limit = 3

    def make(reuse):
        # the least clearance the rule accepts: reuse as often as it may, so its safety is what is tested
        cs = CorridorSettings(lookahead_m=300.0, reuse_steps=reuse, reuse_clearance_m=1e-3)
        settings = SafetySettings(True, cs, False, 0.85, 600.0, 1500.0, 0.2, 100, 1)
        return SafetyMonitor(settings, harbour, wps, 180.0, 28.0, -np.ones(3), np.ones(3))

    reusing, fresh = make(limit), make(0)
    obstacles = obstacles_of(land, quays)
    route = LineString([(0.0, 0.0), *map(tuple, waypoints)])
    in_a_row, last, last_active = 0, None, None
    for k in range(60):
        p = route.interpolate(k * 15.0)
        active = 0 if route.project(p) < math.hypot(*waypoints[0]) else 1
        x, y = p.x, p.y
        yaw = heading + 0.05 * math.sin(k)
        hull = hull_polygon(x, y, yaw, 180.0, 28.0)
        if hull.intersects(obstacles):
            break  # the random route may run into an island: the ship would have stopped here
        got = reusing.corridor(x, y, yaw, active)
        want = fresh.corridor(x, y, yaw, active)
        if want is None:
            continue
        assert got is not None
        region = Polygon(got)
        assert region.convex_hull.area == pytest.approx(region.area, rel=1e-9)
        assert region.buffer(-2e-3).intersection(obstacles).is_empty  # free water
        assert region.buffer(1e-6).contains(hull)
        reused = last is not None and got is last
        if reused:  # and the whole route ahead inside (a grown one may hold only its free prefix)
            in_a_row += 1
            assert active == last_active and in_a_row <= limit
            path = route_ahead(np.array([x, y]), waypoints[active:], 300.0, 20.0)
            assert all(region.buffer(1e-6).contains(Point(q)) for q in path)
        else:
            in_a_row = 0
            assert np.array_equal(got, want)  # grown: the corridor of this very step
        last, last_active = got, active
    assert fresh.corridor_reused == 0
    return reusing.corridor_reused


@pytest.mark.slow
def test_a_reused_corridor_is_free_water_holding_ship_and_route_and_is_regrown_by_the_rule():
    """corridor.reuse_steps: along random routes, every answer (grown or reused) is convex free
    water holding the hull (a reused one the whole route ahead too); a reuse keeps the waypoint
    and never runs longer than the limit; a grown one is the corridor grown for that step."""
    assert sum(reuse_along_a_random_route(seed) for seed in range(8)) > 0  # reuse seen, not only growth


def test_corridor_reuse_runs_at_most_its_limit_and_ends_on_a_switch_or_when_the_seed_leaves():
    """Open water around a quay: along a straight leg the corridor answers ``reuse_steps`` more
    steps, then is grown again; a new active waypoint or a ship outside it forces a new one."""
    quay = LineString([(-100.0, 150.0), (100.0, 150.0)])
    harbour = type("H", (), {"land": Polygon([(-100, 150), (100, 150), (100, 200), (-100, 200)]), "quays": [quay]})()
    wps = [_Wp(0.0, 2000.0, 0.0), _Wp(0.0, 4000.0, 0.0)]
    settings = SafetySettings(True, CorridorSettings(lookahead_m=200.0, reuse_steps=2), False, 0.85, 600.0,
                              1500.0, 0.2, 100, 1)
    m = SafetyMonitor(settings, harbour, wps, 180.0, 28.0, -np.ones(3), np.ones(3))
    answers = [m.corridor(-300.0, 5.0 * k, math.pi / 2, 0) for k in range(7)]
    reused = [a is b for a, b in zip(answers, answers[1:])]
    assert reused == [True, True, False, True, True, False] and m.corridor_reused == 4
    switched = m.corridor(-300.0, 35.0, math.pi / 2, 1)
    assert switched is not answers[-1]  # a new waypoint: grown again
    far = hull_polygon(-300.0, 1200.0, math.pi / 2, 180.0, 28.0)  # beyond the region grown (600 m wide)
    assert not Polygon(switched).contains(far)
    moved = m.corridor(-300.0, 1200.0, math.pi / 2, 1)
    assert moved is not switched and Polygon(moved).buffer(1e-6).contains(far)


@pytest.mark.parametrize("seed", range(20))
def test_the_route_polyline_holds_every_point_route_ahead_samples(seed):
    """The reuse rule checks the route's vertices, not its samples: the samples must lie on it."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(-500.0, 500.0, 2)
    waypoints = start + np.cumsum(rng.normal(scale=rng.uniform(1.0, 400.0), size=(rng.integers(1, 6), 2)), axis=0)
    length = float(rng.choice([0.0, rng.uniform(1.0, 3000.0)]))
    line = route_polyline(float(start[0]), float(start[1]), [tuple(w) for w in waypoints], length)
    samples = route_ahead(start, waypoints, length, 20.0)
    if len(line) == 1:  # no length: the position alone
        assert length == 0.0 and np.allclose(samples, [line[0]], atol=1e-9, rtol=0.0)
    else:
        poly = LineString(line)
        assert poly.length == pytest.approx(min(length, LineString([start, *waypoints]).length), rel=1e-12, abs=1e-9)
        assert max(poly.distance(Point(p)) for p in samples) < 1e-9
        assert np.allclose(samples[-1], line[-1], atol=1e-9, rtol=0.0)


def test_guidance_diagnostics_count_reused_corridors():
    """Open water: the corridor is grown once and then reused up to its limit, and guidance's
    diagnostics say how often (the bag's /diagnostics carry it)."""
    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import DirectSimulator

    sim = DirectSimulator(stack_parameters("open_water_step"))
    sim.run()
    safety = sim.guidance.safety
    values = sim.guidance.diagnostics()
    assert safety.corridor_reused > 0 and values["corridor_reused"] == str(safety.corridor_reused)
    assert values["corridor_failures"] == "0"
