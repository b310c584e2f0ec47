"""Message conversions go through frames.py and keep every value (ENU/FLU on the wire)."""

from __future__ import annotations

import math

import numpy as np

from ship_gnc_common import ros_conversions as conv


def test_pose_message_round_trip_and_wire_convention():
    eta = np.array([100.0, -20.0, math.radians(30.0)])  # 100 m north, 20 m west, heading 030
    msg = conv.pose_to_msg(eta, 12_500_000_000, "map")
    assert msg.header.frame_id == "map"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 500_000_000)
    assert msg.pose.position.x == -20.0 and msg.pose.position.y == 100.0  # ENU on the wire
    assert np.allclose(conv.pose_from_msg(msg), eta)


def test_twist_and_wrench_flip_sway_and_yaw_on_the_wire():
    nu = np.array([1.0, 0.5, 0.01])  # FRD: starboard sway, starboard turn
    twist = conv.twist_to_msg(nu, 0, "base_link")
    assert (twist.twist.linear.x, twist.twist.linear.y, twist.twist.angular.z) == (1.0, -0.5, -0.01)
    assert np.array_equal(conv.twist_from_msg(twist), nu)
    tau = np.array([4e6, -1e6, 4e8])
    wrench = conv.wrench_to_msg(tau, 0, "base_link")
    assert (wrench.wrench.force.x, wrench.wrench.force.y, wrench.wrench.torque.z) == (4e6, 1e6, -4e8)
    assert np.array_equal(conv.wrench_from_msg(wrench), tau)


def test_odometry_carries_pose_in_map_and_twist_in_base_link():
    odom = conv.odometry_to_msg(np.array([1.0, 2.0, 0.0]), np.array([3.0, 0.0, 0.0]), 0, "map", "base_link")
    assert odom.header.frame_id == "map" and odom.child_frame_id == "base_link"
    assert odom.pose.pose.position.x == 2.0 and odom.twist.twist.linear.x == 3.0


def test_non_finite_pose_is_reported_as_nan_not_zero():
    msg = conv.pose_to_msg(np.zeros(3), 0, "map")
    msg.pose.orientation.z = math.nan
    assert np.all(np.isnan(conv.pose_from_msg(msg)))


def test_stamp_ns_round_trip():
    for ns in (0, 1, 999_999_999, 10**9, 123_456_789_012):
        assert conv.stamp_to_ns(conv.ns_to_stamp(ns)) == ns
