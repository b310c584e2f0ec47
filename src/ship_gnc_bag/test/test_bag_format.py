"""The bag format as rosbag2 Jazzy reads it (version 9), atomic metadata, and a recorder
that finishes its bag through repeated stop signals."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from gnc_testkit import CONFIG
from ship_gnc_bag.bag_format import (
    DURABILITY_NAMES,
    HISTORY_NAMES,
    INFINITE,
    LIVELINESS_NAMES,
    RELIABILITY_NAMES,
    BagWriter,
    QosProfile,
    parse_qos_yaml,
    qos_yaml,
    write_metadata_yaml,
)

# rosbag2 (versions 4-8) wrote the QoS list as a string with numbered policies; this is a
# profile of that form, as its recorder stores a latched publisher discovered over DDS
V8_QOS = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n    sec: 9223372036\n"
          "    nsec: 854775807\n  lifespan:\n    sec: 10\n    nsec: 0\n  liveliness: 1\n"
          "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
          "  avoid_ros_namespace_conventions: false")
QOS_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def _small_bag(directory: Path) -> BagWriter:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Bool

    bag = BagWriter(directory)
    bag.add_topic("/guidance/docked", "std_msgs/msg/Bool",
                  [QosProfile(reliability="reliable", durability="transient_local")])
    bag.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", [QosProfile(), QosProfile(depth=0)])
    for i in range(3):
        bag.write("/guidance/docked", serialize_message(Bool(data=i == 2)), (i + 1) * 10**9)
    return bag


def test_metadata_yaml_and_the_rosbag2_record_hold_qos_as_a_sequence_of_maps(tmp_path):
    from mcap.reader import make_reader

    bag = _small_bag(tmp_path / "bag")
    bag.close()
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        channels = {c.topic: c for c in reader.get_summary().channels.values()}
    assert len(records) == 1
    embedded = yaml.safe_load(records[0].metadata["serialized_metadata"])
    for doc in (info, embedded):
        assert doc["version"] == 9 and doc["message_count"] == 3
        topics = {t["topic_metadata"]["name"]: t for t in doc["topics_with_message_count"]}
        assert topics["/guidance/docked"]["message_count"] == 3
        docked = topics["/guidance/docked"]["topic_metadata"]["offered_qos_profiles"]
        assert isinstance(docked, list) and list(docked[0]) == QOS_KEYS
        assert docked[0]["durability"] == "transient_local" and docked[0]["history"] == "unknown"
        assert docked[0]["deadline"] == {"sec": INFINITE[0], "nsec": INFINITE[1]}
        assert len(topics["/diagnostics"]["topic_metadata"]["offered_qos_profiles"]) == 2
    # the channel's metadata is a string (MCAP metadata maps strings), holding the same list
    assert yaml.safe_load(channels["/guidance/docked"].metadata["offered_qos_profiles"]) == docked
    assert info["duration"] == {"nanoseconds": 2 * 10**9} and info["starting_time"] == {
        "nanoseconds_since_epoch": 10**9}


def test_version_8_qos_strings_are_read_with_their_numbered_policies():
    (profile,) = parse_qos_yaml(V8_QOS)
    assert profile == QosProfile(history="unknown", depth=0, reliability="reliable", durability="transient_local",
                                 lifespan=(10, 0))
    assert parse_qos_yaml("") == []
    with pytest.raises(ValueError, match="not a list"):
        parse_qos_yaml("history: keep_last")


def test_unknown_policy_names_are_refused():
    with pytest.raises(ValueError, match="reliability"):
        QosProfile(reliability="sometimes")


@pytest.mark.slow
@given(history=st.sampled_from(sorted(HISTORY_NAMES.values())), depth=st.integers(0, 10_000),
       reliability=st.sampled_from(sorted(RELIABILITY_NAMES.values())),
       durability=st.sampled_from(sorted(DURABILITY_NAMES.values())),
       liveliness=st.sampled_from(sorted(LIVELINESS_NAMES.values())),
       lifespan=st.tuples(st.integers(0, INFINITE[0]), st.integers(0, 999_999_999)),
       avoid=st.booleans(), count=st.integers(1, 3))
def test_qos_round_trips_through_the_channel_string(history, depth, reliability, durability, liveliness,
                                                    lifespan, avoid, count):
    profile = QosProfile(history=history, depth=depth, reliability=reliability, durability=durability,
                         liveliness=liveliness, lifespan=lifespan, avoid_ros_namespace_conventions=avoid)
    assert parse_qos_yaml(qos_yaml([profile] * count)) == [profile] * count


def test_metadata_is_replaced_atomically_or_not_at_all(tmp_path, monkeypatch):
    write_metadata_yaml(tmp_path, {"version": 9, "message_count": 1})
    before = (tmp_path / "metadata.yaml").read_text()

    def disk_fails(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_fails)
    with pytest.raises(OSError, match="No space"):
        write_metadata_yaml(tmp_path, {"version": 9, "message_count": 2})
    assert (tmp_path / "metadata.yaml").read_text() == before  # the old file, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metadata.yaml"]  # no temporary left


@pytest.mark.graph
@pytest.mark.parametrize("signals", [("SIGINT", "SIGINT"), ("SIGTERM", "SIGTERM"), ("SIGINT", "SIGTERM", "SIGINT")])
def test_the_recorder_finishes_its_bag_through_repeated_stop_signals(tmp_path, signals):
    from mcap.reader import make_reader
    from std_msgs.msg import Bool

    from ship_gnc_bringup.harness import Graph, NodeSpec

    bag_dir = tmp_path / "bag"
    with Graph(log_dir=tmp_path / "logs") as graph:
        recorder = graph.start(NodeSpec("ship_gnc_bag", "recorder_node", name="recorder",
                                        params_files=[CONFIG / "ship_gnc.yaml"],
                                        overrides={"bag_directory": str(bag_dir), "topics": "/guidance/docked",
                                                   "use_sim_time": False}))
        publisher = graph.probe.node.create_publisher(Bool, "/guidance/docked", 10)
        graph.wait_for_subscribers("/guidance/docked", 1, 30.0)
        for i in range(200):
            publisher.publish(Bool(data=i % 2 == 0))
        graph.wait_until(lambda: "recording" in recorder.output(), 30.0, "the recorder's start")
        for name in signals:  # the terminal's and launch's SIGINT, a supervisor's SIGTERM
            recorder.popen.send_signal(getattr(signal, name))
            time.sleep(0.005)
        code = graph.wait_exit(recorder, 15.0)
    log = recorder.output()
    assert code == 0 and "Traceback" not in log and "KeyboardInterrupt" not in log, log
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(bag_dir / "bag_0.mcap", "rb") as stream:
        summary = make_reader(stream).get_summary()  # None without a footer and summary
    assert summary is not None and summary.statistics.message_count == info["message_count"]


def test_recover_rebuilds_a_complete_bag_with_metadata_from_a_cut_file(tmp_path):
    from mcap.writer import Writer

    from ship_gnc_bag.recovery import recover

    bag = _small_bag(tmp_path / "bag")
    bag.close()
    whole = (tmp_path / "bag" / "bag_0.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole[: len(whole) - 200])  # the footer, summary and rosbag2 record gone
    count, scan = recover(cut, tmp_path / "recovered")
    info = yaml.safe_load((tmp_path / "recovered" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert count == 3 and info["message_count"] == 3 and scan.truncated
    docked = next(t for t in info["topics_with_message_count"] if t["topic_metadata"]["name"] == "/guidance/docked")
    assert docked["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    # a bag of the recorder before version 9: keep_last with depth 0 in a channel's string
    old = tmp_path / "old.mcap"
    with open(old, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="ship-gnc recorder (old)")
        schema = writer.register_schema(name="std_msgs/msg/Bool", encoding="ros2msg", data=b"bool data\n")
        text = V8_QOS.replace("history: 3", "history: keep_last").replace("reliability: 1", "reliability: reliable")
        text = text.replace("durability: 1", "durability: volatile").replace("liveliness: 1", "liveliness: automatic")
        channel = writer.register_channel(topic="/x", message_encoding="cdr", schema_id=schema,
                                          metadata={"offered_qos_profiles": text, "topic_type_hash": ""})
        writer.add_message(channel_id=channel, log_time=1, publish_time=1, data=b"\x00\x01\x00\x00\x01")
        writer.finish()
    recover(old, tmp_path / "from_old")
    info = yaml.safe_load((tmp_path / "from_old" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (qos,) = info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"]
    assert qos["history"] == "unknown" and qos["depth"] == 0 and qos["lifespan"] == {"sec": 10, "nsec": 0}


def test_the_recorder_keeps_every_message_of_a_burst_as_its_publishers_offer():
    """The recorder subscribes keep-all (a burst while its thread writes or discovers is not cut
    to a keep-last queue's newest messages), reliable or latched only where every publisher is."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from ship_gnc_bag.recorder_node import recording_qos

    reliable, latched = QosProfile(), QosProfile(durability="transient_local")
    qos = recording_qos([reliable, reliable])
    assert qos.history == HistoryPolicy.KEEP_ALL and qos.reliability == ReliabilityPolicy.RELIABLE
    assert qos.durability == DurabilityPolicy.VOLATILE
    assert recording_qos([latched]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    mixed = recording_qos([reliable, QosProfile(reliability="best_effort")])
    assert mixed.reliability == ReliabilityPolicy.BEST_EFFORT and mixed.history == HistoryPolicy.KEEP_ALL
    assert recording_qos([latched, reliable]).durability == DurabilityPolicy.VOLATILE
