"""The frame tree a viewer places things by, ``map -> odom -> base_link``, as
tf2_msgs/msg/TFMessage without tf2_msgs (no rclpy).

The PyPI wheels carry no tf2_msgs, so no node of the graph can publish ``/tf`` on DDS.  The
transforms exist where a viewer reads them: the recorder writes ``/tf`` and ``/tf_static``
into the bag and the live view sends them over the Foxglove WebSocket, both serialised
here (CDR, by mcap_ros2 from the schema text) under tf2_msgs' own type name, definition and
type hash, so rosbag2, Foxglove and RViz take them for the real type (docs/frames_and_live_view.md).

* ``map -> odom`` (``/tf_static``): identity.  The navigation estimate is expressed in
  ``map`` (its position comes from position fixes, not from integrated odometry that drifts),
  so its frame and ``map`` coincide; REP-105's ``odom`` is that estimate's frame.
* ``odom -> base_link`` (``/tf``): the navigation estimate (``navigation/odom``), at its stamp.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass

TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
TF_TYPE = "tf2_msgs/msg/TFMessage"
# tf2_msgs/msg/TFMessage.msg of ros2/geometry2 (jazzy), byte for byte
TF_MSG_TEXT = "geometry_msgs/TransformStamped[] transforms\n"
# its RIHS01 type hash (the one rosidl generates into tf2_msgs' TFMessage.json; recomputed
# from TF_MSG_TEXT and geometry_msgs' installed descriptions by tests/test_tf_frames.py)
TF_TYPE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
MAP_FRAME, ODOM_FRAME, BASE_FRAME = "map", "odom", "base_link"


@dataclass(frozen=True)
class Transform:
    """``child``'s pose in ``parent`` at ``stamp_ns``: translation (m), rotation (x, y, z, w)."""

    parent: str
    child: str
    stamp_ns: int
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def as_dict(self) -> dict:
        """geometry_msgs/TransformStamped as a mapping of its fields."""
        sec, nanosec = divmod(int(self.stamp_ns), 1_000_000_000)
        x, y, z = (float(v) for v in self.translation)
        qx, qy, qz, qw = (float(v) for v in self.rotation)
        return {"header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": self.parent},
                "child_frame_id": self.child,
                "transform": {"translation": {"x": x, "y": y, "z": z},
                              "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}}


@functools.cache
def tf_definition() -> str:
    """The ``ros2msg`` schema text of TFMessage (its .msg, then each dependency's)."""
    from ship_gnc_bag.bag_format import definition_from_text

    return definition_from_text(TF_TYPE, TF_MSG_TEXT)


@functools.cache
def _encoder():
    from mcap_ros2._dynamic import serialize_dynamic

    return serialize_dynamic(TF_TYPE, tf_definition())[TF_TYPE]


@functools.cache
def _decoder():
    from mcap_ros2._dynamic import generate_dynamic

    return generate_dynamic(TF_TYPE, tf_definition())[TF_TYPE]


def decode_tf(data: bytes):
    """A CDR TFMessage as an object with its fields (``.transforms[i].header.frame_id``, ...)."""
    return _decoder()(data)


def encode_tf(transforms: Iterable[Transform]) -> bytes:
    """One TFMessage holding ``transforms``, CDR-serialised (as a tf2 publisher sends it)."""
    return bytes(_encoder()({"transforms": [t.as_dict() for t in transforms]}))


def static_transforms(stamp_ns: int, odom_frame: str = ODOM_FRAME, map_frame: str = MAP_FRAME) -> list[Transform]:
    """The fixed frames: ``map -> odom`` (identity, see the module)."""
    return [Transform(map_frame, odom_frame, stamp_ns)]


def odometry_transform(odom, odom_frame: str = ODOM_FRAME) -> Transform:
    """``odom -> base_link`` from a nav_msgs/Odometry (any object with its fields): the pose
    of ``child_frame_id`` in the estimate's frame, at its stamp."""
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    stamp = odom.header.stamp
    return Transform(odom_frame, odom.child_frame_id, int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec),
                     (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


class BagTransforms:
    """Writes ``/tf`` and ``/tf_static`` into a :class:`~ship_gnc_bag.bag_format.BagWriter`
    from the navigation estimate: the static frames once, before the first ``odom -> base_link``,
    then one ``/tf`` message per estimate, logged when the estimate was."""

    def __init__(self, writer, odom_frame: str = ODOM_FRAME) -> None:
        from ship_gnc_bag.bag_format import QosProfile

        self.writer, self.odom_frame = writer, odom_frame
        # what tf2's broadcasters offer: reliable volatile /tf, reliable transient-local /tf_static
        writer.add_topic_as(TF_STATIC_TOPIC, TF_TYPE, tf_definition(), [QosProfile(durability="transient_local")],
                            TF_TYPE_HASH)
        writer.add_topic_as(TF_TOPIC, TF_TYPE, tf_definition(), [QosProfile()], TF_TYPE_HASH)
        self._static_written = False

    def odometry(self, odom, log_time_ns: int) -> None:
        """One estimate (nav_msgs/Odometry, header frame = the map frame)."""
        if not self._static_written:
            stamp = odometry_transform(odom).stamp_ns
            self.writer.write(TF_STATIC_TOPIC, encode_tf(static_transforms(stamp, self.odom_frame,
                                                                          odom.header.frame_id)), log_time_ns)
            self._static_written = True
        self.writer.write(TF_TOPIC, encode_tf([odometry_transform(odom, self.odom_frame)]), log_time_ns)
