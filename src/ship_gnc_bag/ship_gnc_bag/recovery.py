"""``ship-gnc recover``: a complete bag from the readable part of a killed recorder's file.

The new bag is written by :class:`BagWriter`, so it has an MCAP footer, summary and
``rosbag2`` record, and a metadata.yaml (version 9) rebuilt from the messages recovered.
Channel QoS strings of any metadata version are carried over in the version-9 form; the
``keep_last``/depth 0 that recorders before this version wrote for discovery's unknown
history becomes ``unknown``/0, as rosbag2 writes it (play would warn on a zero depth).
"""

from __future__ import annotations

import dataclasses
import struct
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from ship_gnc_bag.bag_format import BagWriter, QosProfile, parse_qos_yaml
from ship_gnc_bag.bag_read import BagScan, mcap_file


def recover(bag: str | Path, out: Path) -> tuple[int, BagScan]:
    """Copy every complete record before the damage into a new bag directory ``out``."""
    file = mcap_file(bag)
    scan = BagScan(file)
    writer = BagWriter(out)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    count = 0
    with open(file, "rb") as stream:
        try:
            for record in StreamReader(stream, skip_magic=False, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    schema = schemas[record.schema_id]
                    writer.add_topic_as(record.topic, schema.name, schema.data.decode(),
                                        _offered_qos(record.metadata.get("offered_qos_profiles", "")),
                                        record.metadata.get("topic_type_hash", ""))
                elif isinstance(record, Message) and record.channel_id in channels:
                    writer.write(channels[record.channel_id].topic, record.data, record.log_time, record.publish_time)
                    count += 1
        except (McapError, EOFError, ValueError, OSError, KeyError, struct.error) as exc:
            scan.truncated = True
            scan.problem = f"stopped at a damaged or truncated record: {type(exc).__name__}: {exc}"
    writer.close()
    scan.messages = count
    return count, scan


def _offered_qos(text: str) -> list[QosProfile]:
    """A channel's QoS list, a zero-depth keep_last read as discovery's unknown history
    (unreadable QoS text: none, so a player uses its defaults)."""
    try:
        profiles = parse_qos_yaml(text)
    except (ValueError, KeyError, TypeError, yaml.YAMLError):
        return []
    return [dataclasses.replace(q, history="unknown") if q.history == "keep_last" and q.depth == 0 else q
            for q in profiles]
