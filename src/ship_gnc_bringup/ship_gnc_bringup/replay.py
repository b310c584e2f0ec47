"""``ship-gnc replay``: republish a bag's messages with their original timing (or a factor)."""

from __future__ import annotations

import time
from pathlib import Path

from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from ship_gnc_bringup.bag_read import mcap_file
from ship_gnc_bringup.recorder_node import message_class

WAITED_TOPICS = ("/ship/ground_truth", "/ship/pose")  # a consumer of the run listens to these


def replay(bag: str | Path, rate: float = 1.0, wait_for_subscribers_s: float = 0.0) -> int:
    """Publish every message (serialized, as recorded) on its topic; returns the count.

    With ``wait_for_subscribers_s`` > 0 it first waits (at most that long) until the ship's
    pose and ground truth have a subscriber, so a consumer started first misses nothing.
    """
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    if rate <= 0.0:
        raise ValueError("the replay rate must be > 0")
    rclpy.init()
    node = rclpy.create_node("ship_gnc_replay")
    publishers, channels, schemas = {}, {}, {}
    sent, first_log = 0, None
    try:
        with open(mcap_file(bag), "rb") as stream:
            records = list(StreamReader(stream, skip_magic=False, emit_chunks=False).records)
        for record in records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
                latched = "transient_local" in record.metadata.get("offered_qos_profiles", "")
                qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
                publishers[record.id] = node.create_publisher(message_class(schemas[record.schema_id].name),
                                                              record.topic, qos)
        deadline = time.monotonic() + wait_for_subscribers_s
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in publishers.values()
                                                   if p.topic_name in WAITED_TOPICS):
            rclpy.spin_once(node, timeout_sec=0.05)
        start = time.monotonic()
        for record in records:
            if isinstance(record, Message) and record.channel_id in publishers:
                first_log = record.log_time if first_log is None else first_log
                due = start + (record.log_time - first_log) / 1e9 / rate
                while time.monotonic() < due:  # pacing to the recorded timing, not a wait on a condition
                    time.sleep(min(due - time.monotonic(), 0.05))
                publishers[record.channel_id].publish(record.data)  # serialized bytes as recorded
                sent += 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return sent
