"""The one place where ROS frames (REP-103/105) meet Fossen's marine frames.

ROS side: ``map`` is ENU (x east, y north, z up), ``base_link`` is FLU (x forward,
y left, z up), yaw is counter-clockwise from east.

Thesis / Fossen side: the earth frame is NED (x north, y east, z down), the body
frame is FRD (x forward, y starboard, z down), heading psi is clockwise from north.

Every vector crosses between the two here and nowhere else.  3-DOF vectors are
ordered as in Fossen: position/pose ``eta = [N, E, psi]``, body velocity
``nu = [u, v, r]``, generalised force ``tau = [X, Y, N]``.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % TWO_PI - math.pi


def wrap_angles(angles_rad: np.ndarray) -> np.ndarray:
    """Vectorised :func:`wrap_angle`."""
    return np.mod(np.asarray(angles_rad, dtype=float) + math.pi, TWO_PI) - math.pi


def enu_yaw_to_ned_heading(yaw_enu_rad: float) -> float:
    """ROS yaw (CCW from east) to heading psi (CW from north), both in radians."""
    return wrap_angle(0.5 * math.pi - yaw_enu_rad)


def ned_heading_to_enu_yaw(psi_ned_rad: float) -> float:
    """Heading psi (CW from north) to ROS yaw (CCW from east), both in radians.

    The map is its own inverse: both are a reflection about the north-east diagonal.
    """
    return wrap_angle(0.5 * math.pi - psi_ned_rad)


def pose_enu_to_ned(x_east_m: float, y_north_m: float, yaw_enu_rad: float) -> np.ndarray:
    """ROS map pose (x east, y north, yaw) to Fossen ``eta = [N, E, psi]``."""
    return np.array([y_north_m, x_east_m, enu_yaw_to_ned_heading(yaw_enu_rad)])


def poses_enu_to_ned(poses_enu: np.ndarray) -> np.ndarray:
    """(n, 3) ROS map poses ``[x east, y north, yaw]`` to ``[N, E, psi]``, headings kept continuous
    (not wrapped: a sequence turning through north stays a smooth sequence)."""
    p = np.asarray(poses_enu, dtype=float)
    return np.column_stack([p[:, 1], p[:, 0], 0.5 * np.pi - p[:, 2]])


def pose_ned_to_enu(eta: np.ndarray) -> tuple[float, float, float]:
    """Fossen ``eta = [N, E, psi]`` to ROS map pose ``(x east, y north, yaw)``."""
    north, east, psi = eta.tolist() if isinstance(eta, np.ndarray) else eta  # tolist: no numpy scalars
    return float(east), float(north), ned_heading_to_enu_yaw(float(psi))


def flu_to_frd(vec3_flu: np.ndarray) -> np.ndarray:
    """Body 3-DOF vector FLU ``[x, y, about z]`` to FRD ``[x, -y, -about z]``.

    The same reflection serves velocity ``[u, v, r]`` and force ``[X, Y, N]``:
    sway and yaw rate (force and moment) change sign, surge does not.
    """
    x, y, z = vec3_flu.tolist() if isinstance(vec3_flu, np.ndarray) else vec3_flu
    return np.array([float(x), -float(y), -float(z)])


def frd_to_flu(vec3_frd: np.ndarray) -> np.ndarray:
    """Body 3-DOF vector FRD to FLU (the reflection is its own inverse)."""
    return flu_to_frd(vec3_frd)


def vector_ned_to_enu(vec_ned: np.ndarray) -> np.ndarray:
    """Earth-frame horizontal vector ``[north, east]`` to ENU ``[east, north]``."""
    north, east = (float(v) for v in vec_ned[:2])
    return np.array([east, north])


def vector_enu_to_ned(vec_enu: np.ndarray) -> np.ndarray:
    """Earth-frame horizontal vector ``[east, north]`` to NED ``[north, east]``."""
    return vector_ned_to_enu(vec_enu)


def vectors_enu_to_ned(vecs_enu: np.ndarray) -> np.ndarray:
    """Vectorised :func:`vector_enu_to_ned` for (K, 2) arrays: the columns swapped (a copy)."""
    return np.asarray(vecs_enu, dtype=float)[:, ::-1].copy()


def yaw_to_quaternion_xyzw(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a pure rotation about +z by ``yaw_rad``."""
    half = 0.5 * yaw_rad
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_xyzw_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw about +z of a quaternion (x, y, z, w); roll and pitch are ignored."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rotation_3dof(psi_rad: float) -> np.ndarray:
    """Fossen's R(psi) (thesis 2.27): body-to-earth rotation for ``[N, E, psi]``."""
    c, s = math.cos(psi_rad), math.sin(psi_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
