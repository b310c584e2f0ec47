"""``ship-gnc recover``: a complete bag from the readable part of a killed recorder's file.

The new bag is written by :class:`BagWriter`, so it has an MCAP footer, summary and
``rosbag2`` record, and a metadata.yaml (version 9) rebuilt from the messages recovered; the
old file's attachments (the run's files) are carried over.
Channel QoS strings of any metadata version are carried over in the version-9 form; the
``keep_last``/depth 0 that recorders before this version wrote for discovery's unknown
history becomes ``unknown``/0, as rosbag2 writes it (play would warn on a zero depth).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import yaml
from mcap.records import Attachment, Channel, Message, Schema

from ship_gnc_bag.bag_format import BagWriter, QosProfile, parse_qos_yaml
from ship_gnc_bag.bag_read import MCAP_MAGIC, BagScan, checked_mcap_file, records


def recover(bag: str | Path, out: Path) -> tuple[int, BagScan]:
    """Copy every readable message into a new bag directory ``out``.

    The records come from :func:`bag_read.records`, the damaged-file path ``report`` and
    ``replay`` share: a file that is not MCAP is refused (BagError) before ``out`` is made;
    reading is bounded by the file's size (a length field no file holds is damage, not an
    OverflowError or a huge read), a chunk whose CRC, compression or records are damaged is
    skipped and counted (its messages are never copied), and the pass stops at the first
    unreadable record outside chunks, saying where (``scan.problem``).  A channel whose
    schema is missing or unreadable is left out and counted there too.  Only a failure to
    write ``out`` (OSError) propagates."""
    file, _ = checked_mcap_file(bag)
    scan = BagScan(file)
    writer = BagWriter(out)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    dropped: list[str] = []
    count = 0
    for record in records(file, scan):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            if record.id in channels:
                continue
            if _add_channel(writer, record, schemas):
                channels[record.id] = record
            else:
                dropped.append(record.topic)
        elif isinstance(record, Message) and record.channel_id in channels:
            writer.write(channels[record.channel_id].topic, record.data, record.log_time, record.publish_time)
            count += 1
        elif isinstance(record, Attachment):  # the run's files (docs/bags.md)
            writer.attach(record.name, record.media_type, record.data, record.log_time)
    writer.close()
    if not scan.truncated and not _ends_complete(file):
        scan.note("the file ends without its closing magic (cut after the data section): every message recovered")
    if dropped:
        scan.note(f"left out {len(dropped)} channels without a readable schema or topic name")
    scan.messages = count
    return count, scan


def _ends_complete(file: Path) -> bool:
    """True when the file ends with the MCAP magic, as a finished recording does."""
    with open(file, "rb") as stream:
        stream.seek(max(file.stat().st_size - len(MCAP_MAGIC), 0))
        return stream.read() == MCAP_MAGIC


def _add_channel(writer: BagWriter, channel: Channel, schemas: dict[int, Schema]) -> bool:
    """The channel as a topic of the new bag; False when its schema is missing or its
    schema, topic or metadata are not readable text."""
    schema = schemas.get(channel.schema_id)
    if schema is None:
        return False
    try:
        writer.add_topic_as(channel.topic, schema.name, schema.data.decode(),
                            _offered_qos(channel.metadata.get("offered_qos_profiles", "")),
                            channel.metadata.get("topic_type_hash", ""))
    except (ValueError, KeyError, TypeError, UnicodeError):
        return False
    return True


def _offered_qos(text: str) -> list[QosProfile]:
    """A channel's QoS list, a zero-depth keep_last read as discovery's unknown history
    (unreadable QoS text: none, so a player uses its defaults)."""
    try:
        profiles = parse_qos_yaml(text)
    except (ValueError, KeyError, TypeError, yaml.YAMLError):
        return []
    return [dataclasses.replace(q, history="unknown") if q.history == "keep_last" and q.depth == 0 else q
            for q in profiles]
