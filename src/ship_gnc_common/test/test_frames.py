"""ENU/FLU (ROS) <-> NED/FRD (Fossen) conversions: round trips and the signs that bite."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ship_gnc_common import frames

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
angle = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)


@given(finite, finite, angle)
def test_pose_round_trip(x, y, yaw):
    eta = frames.pose_enu_to_ned(x, y, yaw)
    x2, y2, yaw2 = frames.pose_ned_to_enu(eta)
    assert (x2, y2) == (x, y)
    assert abs(frames.wrap_angle(yaw2 - yaw)) < 1e-9


@given(finite, finite, finite)
def test_body_vector_round_trip(a, b, c):
    vec = np.array([a, b, c])
    assert np.array_equal(frames.frd_to_flu(frames.flu_to_frd(vec)), vec)


@pytest.mark.parametrize(("yaw_enu_deg", "heading_deg"), [
    (90.0, 0.0),     # bow north
    (0.0, 90.0),     # bow east
    (180.0, -90.0),  # bow west (heading 270 = -90)
    (-90.0, -180.0), # bow south (wrapped to [-180, 180))
    (45.0, 45.0),    # north-east is its own mirror
])
def test_yaw_to_heading(yaw_enu_deg, heading_deg):
    psi = frames.enu_yaw_to_ned_heading(math.radians(yaw_enu_deg))
    assert math.isclose(frames.wrap_angle(psi - math.radians(heading_deg)), 0.0, abs_tol=1e-12)


def test_position_axes_swap():
    eta = frames.pose_enu_to_ned(3.0, 7.0, 0.0)  # 3 m east, 7 m north
    assert eta[0] == 7.0 and eta[1] == 3.0


def test_sway_and_yaw_signs():
    # Moving to port (left) is +y in FLU and -v in FRD; turning to port (CCW seen from
    # above) is +r in FLU and -r in FRD.  Same for sway force and yaw moment.
    port_sway_and_turn = np.array([2.0, 1.0, 0.1])  # FLU
    frd = frames.flu_to_frd(port_sway_and_turn)
    assert frd[0] == 2.0 and frd[1] == -1.0 and frd[2] == -0.1


def test_turning_to_starboard_increases_heading_and_decreases_ros_yaw():
    # r > 0 in FRD (starboard turn) increases the nautical heading psi ...
    psi0, dpsi = 0.3, 0.01
    yaw0 = frames.ned_heading_to_enu_yaw(psi0)
    yaw1 = frames.ned_heading_to_enu_yaw(psi0 + dpsi)
    # ... and decreases the ROS yaw by the same amount, as omega_z(FLU) = -r(FRD) says.
    assert math.isclose(yaw1 - yaw0, -dpsi, rel_tol=1e-9)


@given(angle)
def test_quaternion_yaw_round_trip(yaw):
    q = frames.yaw_to_quaternion_xyzw(yaw)
    assert abs(frames.wrap_angle(frames.quaternion_xyzw_to_yaw(*q) - yaw)) < 1e-9


@given(angle, finite, finite)
def test_body_velocity_maps_to_the_same_earth_velocity_in_both_conventions(psi, u, v):
    # NED: eta_dot = R(psi) nu.  ENU: [x_dot, y_dot] = Rz(yaw) [u_flu, v_flu].
    ned_rate = frames.rotation_3dof(psi) @ np.array([u, v, 0.0])
    yaw = frames.ned_heading_to_enu_yaw(psi)
    u_flu, v_flu, _ = frames.frd_to_flu(np.array([u, v, 0.0]))
    c, s = math.cos(yaw), math.sin(yaw)
    enu_rate = np.array([c * u_flu - s * v_flu, s * u_flu + c * v_flu])
    assert np.allclose(frames.vector_ned_to_enu(ned_rate[:2]), enu_rate, atol=1e-6)


def test_wrap_angles_vectorised():
    out = frames.wrap_angles(np.array([math.pi, -math.pi, 3 * math.pi, 0.1]))
    assert np.allclose(out, [-math.pi, -math.pi, -math.pi, 0.1])
