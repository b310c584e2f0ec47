"""``ship-gnc replay``: republish a bag's messages with their original timing (or a factor).

The bag is read whole first, through the one damaged-file path of ``bag_read``
(:func:`~ship_gnc_bag.bag_read.load_for_replay`): a truncated, bit-flipped, garbage,
empty or foreign bag is refused in one line before anything is published, and the
pacing is bounded by the bag's own (checked) time span.  A topic whose type is not installed
here (``/tf``: tf2_msgs is not in the PyPI wheels) is left out and named, as ``ros2 bag
play`` does; a bag with no topic that can be published is refused.
"""

from __future__ import annotations

import time
from pathlib import Path

from ship_gnc_bag.bag_read import BagError, ReplayBag, load_for_replay
from ship_gnc_bag.namespaces import choose_namespace
from ship_gnc_common.errors import ConfigError

WAITED_TOPICS = ("ship/ground_truth", "ship/pose")  # a consumer of the run listens to these (in its namespace)
ACK_TIMEOUT_S = 10.0  # after the last message: how long subscribers may take to acknowledge all


def replay(bag: str | Path, rate: float = 1.0, wait_for_subscribers_s: float = 0.0,
           namespace: str | None = None) -> int:
    """Publish every message (serialized, as recorded) on its topic; returns the count.

    With ``wait_for_subscribers_s`` > 0 it first waits (at most that long) until the ship's
    pose and ground truth have a subscriber, so a consumer started first misses nothing:
    those of the run's namespace (``/ship1/ship/pose`` in a bag of a launch in ``ship1``;
    ``namespace`` chooses one where the bag holds several, ``namespaces.py``).
    """
    if not (rate > 0.0 and rate < float("inf")):
        raise ConfigError("--rate", "rate", f"the replay rate must be a finite number > 0, got {rate}")
    if not (wait_for_subscribers_s >= 0.0 and wait_for_subscribers_s < float("inf")):
        raise ConfigError("--wait-for-subscribers", "seconds", f"must be finite and >= 0, got {wait_for_subscribers_s}")
    content, classes = prepare_replay(bag)  # everything checked before rclpy starts
    waited = waited_topics(content, namespace)
    left_out = sorted({(ch.topic, content.schemas[ch.schema_id].name) for cid, ch in content.channels.items()
                       if cid not in classes})
    for topic, type_name in left_out:
        print(f"not replayed: {topic} ({type_name} is not installed here)")

    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node("ship_gnc_replay")
    publishers = {}
    sent = 0
    try:
        for cid, channel in content.channels.items():
            if cid not in classes:
                continue
            latched = "transient_local" in channel.metadata.get("offered_qos_profiles", "")
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            try:
                publishers[cid] = node.create_publisher(classes[cid], channel.topic, qos)
            except Exception as exc:  # noqa: BLE001 - rclpy refuses e.g. an invalid topic name
                raise BagError(f"{content.path}: cannot publish topic {channel.topic!r:.60}: "
                               f"{' '.join(str(exc).split())[:200]}") from None
        deadline = time.monotonic() + wait_for_subscribers_s
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in publishers.values()
                                                   if p.topic_name in waited):
            rclpy.spin_once(node, timeout_sec=0.05)
        start = time.monotonic()
        first_log = min(t for _, t, _ in content.messages)
        for channel_id, log_time, data in content.messages:
            if channel_id not in publishers:
                continue
            due = start + (log_time - first_log) / 1e9 / rate  # bounded: the span was checked
            while time.monotonic() < due:  # pacing to the recorded timing, not a wait on a condition
                time.sleep(min(due - time.monotonic(), 0.05))
            publishers[channel_id].publish(data)  # serialized bytes as recorded
            sent += 1
        # a reliable message not yet acknowledged is re-sent only by a publisher that still
        # exists: before they go, wait (bounded) until every subscriber has taken them in (a
        # subscriber the machine's load kept behind would otherwise lose the end of the bag)
        deadline = time.monotonic() + ACK_TIMEOUT_S
        for publisher in publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=max(deadline - time.monotonic(), 0.0)))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return sent


def waited_topics(content: ReplayBag, namespace: str | None = None) -> set[str]:
    """The topics ``--wait-for-subscribers`` waits on: :data:`WAITED_TOPICS` in the namespace
    of the bag's run (or ``namespace``; a BagError names the choices where it is ambiguous)."""
    ns = choose_namespace([ch.topic for ch in content.channels.values()], namespace, content.path)
    return {f"{ns}/{name}" for name in WAITED_TOPICS}


def prepare_replay(bag: str | Path) -> tuple[ReplayBag, dict[int, type]]:
    """The bag's messages and the message class of each channel whose type is installed here,
    or a BagError: the bag is intact, every topic a valid ROS name and at least one type
    installed (checked without rclpy.init)."""
    from rclpy.validate_full_topic_name import validate_full_topic_name

    content = load_for_replay(bag)
    classes, missing = {}, None
    for cid, channel in content.channels.items():
        try:
            validate_full_topic_name(channel.topic)
        except Exception as exc:  # noqa: BLE001 - rclpy's InvalidTopicNameException and friends
            raise BagError(f"{content.path}: topic {channel.topic!r:.60} is not a valid ROS topic name "
                           f"({' '.join(str(exc).split())[:120]})") from None
        try:
            classes[cid] = _message_class(content.schemas[channel.schema_id].name, content.path)
        except BagError as exc:
            missing = missing or exc
    if not classes and missing is not None:
        raise missing
    return content, classes


def _message_class(type_name: str, path: Path) -> type:
    """The Python class of a ROS type named in the bag, or a BagError naming it."""
    from ship_gnc_bag.recorder_node import message_class

    try:
        return message_class(type_name)
    except Exception:  # noqa: BLE001 - a foreign, unknown or damaged type name
        raise BagError(f"{path}: message type {type_name!r:.80} is not a ROS message type installed here") from None
