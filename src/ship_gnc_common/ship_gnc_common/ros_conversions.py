"""ROS messages <-> Fossen vectors, always through :mod:`ship_gnc_common.frames`.

Pose and odometry are in ``map`` (ENU); twist and wrench in ``base_link`` (FLU).
The returned vectors are NED/FRD, the frames of the thesis's math.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ship_gnc_common import frames
from ship_gnc_common.nav_state import LABELS as _NAV_LABELS
from ship_gnc_common.nav_state import NavState
from ship_gnc_common.nav_state import pack as pack_nav_state
from ship_gnc_common.nav_state import unpack as unpack_nav_state

NS_PER_S = 1_000_000_000


def stamp_to_ns(stamp: Time) -> int:
    """A message stamp as integer nanoseconds (exact, for lockstep matching)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds to a message stamp."""
    return Time(sec=int(ns // NS_PER_S), nanosec=int(ns % NS_PER_S))


def pose_to_msg(eta: np.ndarray, stamp_ns: int, frame_id: str) -> PoseStamped:
    """``eta = [N, E, psi]`` to a PoseStamped in the ENU map frame."""
    msg = _stamped(PoseStamped(), stamp_ns, frame_id)
    _fill_pose(msg.pose, eta)
    return msg


def twist_to_msg(nu: np.ndarray, stamp_ns: int, frame_id: str) -> TwistStamped:
    """Body velocity ``nu = [u, v, r]`` (FRD) to a TwistStamped in FLU."""
    msg = _stamped(TwistStamped(), stamp_ns, frame_id)
    _fill_twist(msg.twist, nu)
    return msg


def wrench_to_msg(tau: np.ndarray, stamp_ns: int, frame_id: str) -> WrenchStamped:
    """Body force ``tau = [X, Y, N]`` (FRD) to a WrenchStamped in FLU."""
    return update_wrench_msg(_stamped(WrenchStamped(), stamp_ns, frame_id), tau, stamp_ns)


def update_wrench_msg(msg: WrenchStamped, tau: np.ndarray, stamp_ns: int) -> WrenchStamped:
    """Set stamp and ``tau`` (FRD) of an existing WrenchStamped (FLU): no allocation."""
    fx, fy, mz = frames.frd_to_flu(tau)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), NS_PER_S)
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z = fx, fy, mz
    return msg


def odometry_to_msg(eta: np.ndarray, nu: np.ndarray, stamp_ns: int, frame_id: str,
                    child_frame_id: str) -> Odometry:
    """Pose in ``frame_id`` (ENU) and body twist in ``child_frame_id`` (FLU), REP-105."""
    msg = _stamped(Odometry(), stamp_ns, frame_id)
    msg.child_frame_id = child_frame_id
    _fill_pose(msg.pose.pose, eta)
    _fill_twist(msg.twist.twist, nu)
    return msg


def pose_from_msg(msg: PoseStamped) -> np.ndarray:
    """PoseStamped (ENU) to ``eta = [N, E, psi]``; NaN stays NaN for the caller to reject."""
    p, q = msg.pose.position, msg.pose.orientation
    if not all(math.isfinite(v) for v in (p.x, p.y, q.x, q.y, q.z, q.w)):
        return np.full(3, math.nan)
    return frames.pose_enu_to_ned(p.x, p.y, frames.quaternion_xyzw_to_yaw(q.x, q.y, q.z, q.w))


def twist_from_msg(msg: TwistStamped) -> np.ndarray:
    """TwistStamped (FLU body) to ``nu = [u, v, r]`` (FRD)."""
    t = msg.twist
    return frames.flu_to_frd(np.array([t.linear.x, t.linear.y, t.angular.z]))


def wrench_from_msg(msg: WrenchStamped) -> np.ndarray:
    """WrenchStamped (FLU body) to ``tau = [X, Y, N]`` (FRD)."""
    w = msg.wrench
    return frames.flu_to_frd(np.array([w.force.x, w.force.y, w.torque.z]))


def wrench_is_planar(msg: WrenchStamped) -> bool:
    """True when the out-of-plane components (Z force, roll and pitch moments) are finite.

    A 3-DOF plant ignores them, but a NaN there still marks a broken sender.
    """
    w = msg.wrench
    return all(math.isfinite(v) for v in (w.force.z, w.torque.x, w.torque.y))


def _stamped(msg, stamp_ns: int, frame_id: str):
    """``msg`` with its header set to ``stamp_ns`` and ``frame_id``."""
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    return msg


def _fill_pose(pose, eta: np.ndarray) -> None:
    x, y, yaw = frames.pose_ned_to_enu(eta)
    pose.position.x, pose.position.y = x, y
    qx, qy, qz, qw = frames.yaw_to_quaternion_xyzw(yaw)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = qx, qy, qz, qw


def _fill_twist(twist, nu: np.ndarray) -> None:
    vx, vy, wz = frames.frd_to_flu(nu)
    twist.linear.x, twist.linear.y, twist.angular.z = vx, vy, wz


def nav_state_to_msg(nav: NavState) -> Float64MultiArray:
    """``navigation/state`` message with every element labelled (see nav_state.py)."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=1, stride=1) for label in _NAV_LABELS]
    msg.layout.data_offset = 0
    msg.data = pack_nav_state(nav)
    return msg


def nav_state_from_msg(msg: Float64MultiArray) -> NavState:
    """Decode ``navigation/state``; ValueError on a foreign layout, size or stamp."""
    labels = [d.label for d in msg.layout.dim] if msg.layout.dim else None
    return unpack_nav_state(msg.data, labels)  # array.array: copied through the buffer protocol


def path_to_msg(etas: np.ndarray, stamp_ns: int, frame_id: str) -> Path:
    """A sequence of poses ``[N, E, psi]`` (NED) as a nav_msgs/Path in ENU ``frame_id``."""
    return update_path_msg(Path(), etas, stamp_ns, frame_id)


def update_path_msg(msg: Path, etas: np.ndarray, stamp_ns: int, frame_id: str) -> Path:
    """Like :func:`path_to_msg`, reusing ``msg`` and its poses (no per-pose allocation)."""
    _stamped(msg, stamp_ns, frame_id)
    if len(msg.poses) != len(etas):
        msg.poses = [_stamped(PoseStamped(), stamp_ns, frame_id) for _ in etas]
    stamp = msg.header.stamp
    for pose, eta in zip(msg.poses, etas):
        pose.header.stamp = stamp
        pose.header.frame_id = frame_id
        _fill_pose(pose.pose, eta)
    return msg


def timed_path_to_msg(msg: Path, etas: np.ndarray, stamp_ns: int, step_ns: int, frame_id: str,
                      first_step: int = 0) -> Path:
    """Poses ``[N, E, psi]`` (NED) at ``stamp_ns + (first_step + j) step_ns`` as a nav_msgs/Path in
    ENU ``frame_id`` stamped ``stamp_ns``, each pose stamped with its own time
    (``guidance/reference_path`` from j = 0, ``mpc/predicted_path`` from 1); ``msg`` and its poses are reused."""
    _stamped(msg, stamp_ns, frame_id)
    if len(msg.poses) != len(etas):
        msg.poses = [PoseStamped() for _ in etas]
    for j, (pose, eta) in enumerate(zip(msg.poses, etas)):
        _stamped(pose, stamp_ns + (first_step + j) * step_ns, frame_id)
        _fill_pose(pose.pose, eta)
    return msg


def timed_path_from_msg(msg: Path) -> np.ndarray:
    """(n, 4): each pose's time after the header stamp (s), then ``[N, E, psi]`` (NaN stays NaN)."""
    start = stamp_to_ns(msg.header.stamp)
    rows = [[(stamp_to_ns(p.header.stamp) - start) / 1e9, *pose_from_msg(p)] for p in msg.poses]
    return np.array(rows, dtype=float).reshape(-1, 4)


def diagnostics_msg(name: str, level: int, message: str, hardware_id: str, values: dict[str, str],
                    stamp) -> DiagnosticArray:
    """One-status DiagnosticArray with ``values`` as key/value pairs, stamped ``stamp``."""
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array


def latest_status_values(arrays: list, name_prefix: str) -> dict[str, str]:
    """Key/values of the newest status whose name starts with ``name_prefix`` (or {})."""
    for array in reversed(arrays):
        for status in array.status:
            if status.name.startswith(name_prefix):
                return {kv.key: kv.value for kv in status.values}
    return {}


def polygon_to_msg(vertices_xy: np.ndarray, stamp_ns: int, frame_id: str):
    """A polygon (M, 2; map frame x, y) as geometry_msgs/PolygonStamped (z = 0)."""
    from geometry_msgs.msg import Point32, PolygonStamped

    msg = PolygonStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.polygon.points = [Point32(x=float(x), y=float(y), z=0.0) for x, y in np.asarray(vertices_xy, dtype=float)]
    return msg


def polygon_from_msg(msg) -> np.ndarray:
    """The (M, 2) vertices of a geometry_msgs/PolygonStamped (float32 on the wire)."""
    return np.array([[p.x, p.y] for p in msg.polygon.points], dtype=float).reshape(-1, 2)
