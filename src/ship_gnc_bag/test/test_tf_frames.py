"""``/tf`` and ``/tf_static`` as tf2_msgs/msg/TFMessage without tf2_msgs: the type hash
rosidl computes, the schema text, CDR a reader decodes, and the frames the bags get."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from ship_gnc_bag.bag_format import BagWriter, message_definition
from ship_gnc_bag.bag_read import read_bag
from ship_gnc_bag.tf_frames import (
    TF_MSG_TEXT,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    TF_TYPE,
    TF_TYPE_HASH,
    BagTransforms,
    Transform,
    decode_tf,
    encode_tf,
    tf_definition,
)
from ship_gnc_common import frames
from ship_gnc_common import ros_conversions as conv


def test_the_type_hash_is_what_rosidl_computes_from_the_definition(tmp_path):
    """rosidl's own generators (in the wheels), run on TFMessage.msg against the installed
    geometry_msgs, std_msgs and builtin_interfaces descriptions."""
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import generate_type_hash

    package = tmp_path / "tf2_msgs"
    (package / "msg").mkdir(parents=True)
    (package / "msg" / "TFMessage.msg").write_text(TF_MSG_TEXT)
    convert_msg_to_idl(package, "tf2_msgs", Path("msg/TFMessage.msg"), tmp_path / "idl" / "msg")
    share = Path(sys.prefix) / "share"
    args = {"package_name": "tf2_msgs", "output_dir": str(tmp_path / "json"),
            "idl_tuples": [f"{tmp_path / 'idl'}:msg/TFMessage.idl"],
            "include_paths": [f"{p}:{share / p}" for p in ("geometry_msgs", "std_msgs", "builtin_interfaces")]}
    (tmp_path / "args.json").write_text(json.dumps(args))
    [generated] = generate_type_hash(str(tmp_path / "args.json"))
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(generated.read_text())["type_hashes"]}
    assert hashes[TF_TYPE] == TF_TYPE_HASH


def test_the_schema_text_is_the_msg_then_each_dependency_as_rosbag2_writes_it():
    text = tf_definition()
    assert text.startswith(TF_MSG_TEXT + "=" * 80 + "\nMSG: geometry_msgs/TransformStamped\n")
    stamped = message_definition("geometry_msgs/msg/TransformStamped")
    assert text[len(TF_MSG_TEXT):].count("MSG: ") == stamped.count("MSG: ") + 1
    for dep in ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Transform", "geometry_msgs/Vector3",
                "geometry_msgs/Quaternion"):
        assert f"MSG: {dep}\n" in text


def test_encoded_transforms_decode_to_the_same_fields():
    yaw = math.radians(-123.0)
    sent = [Transform("odom", "base_link", 4_390_000_000_123, (-1930.5, 1850.25, 0.0),
                      frames.yaw_to_quaternion_xyzw(yaw)),
            Transform("map", "odom", 0)]
    msg = decode_tf(encode_tf(sent))
    assert len(msg.transforms) == 2
    for got, want in zip(msg.transforms, sent):
        assert (got.header.frame_id, got.child_frame_id) == (want.parent, want.child)
        assert got.header.stamp.sec * 10**9 + got.header.stamp.nanosec == want.stamp_ns
        t, r = got.transform.translation, got.transform.rotation
        assert (t.x, t.y, t.z) == want.translation and (r.x, r.y, r.z, r.w) == want.rotation


def test_a_bag_gets_map_to_odom_once_then_odom_to_base_link_per_estimate(tmp_path):
    writer = BagWriter(tmp_path / "bag")
    transforms = BagTransforms(writer)
    poses = [(10.0 * k, -5.0 * k, 0.3 * k) for k in range(5)]  # NED north, east, yaw
    for k, eta in enumerate(poses):
        odom = conv.odometry_to_msg(np.array(eta), np.zeros(3), k * 10**10, "map", "base_link")
        transforms.odometry(odom, k * 10**10)
    writer.close()
    info = writer.metadata()
    by_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert by_topic[TF_TOPIC]["message_count"] == 5 and by_topic[TF_STATIC_TOPIC]["message_count"] == 1
    assert by_topic[TF_TOPIC]["topic_metadata"]["type_description_hash"] == TF_TYPE_HASH
    assert by_topic[TF_STATIC_TOPIC]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    read = list(read_bag(tmp_path / "bag"))
    assert read[0][0] == TF_STATIC_TOPIC
    [static] = read[0][2].transforms
    assert (static.header.frame_id, static.child_frame_id) == ("map", "odom")
    for (topic, log_time, msg), eta in zip(read[1:], poses):
        assert topic == TF_TOPIC
        [tf] = msg.transforms
        assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_link")
        x, y, yaw = frames.pose_ned_to_enu(np.array(eta))
        assert (tf.transform.translation.x, tf.transform.translation.y) == pytest.approx((x, y))
        q = tf.transform.rotation
        assert frames.quaternion_xyzw_to_yaw(q.x, q.y, q.z, q.w) == pytest.approx(yaw)
        assert tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec == log_time
