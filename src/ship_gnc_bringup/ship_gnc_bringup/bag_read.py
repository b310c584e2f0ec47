"""Read MCAP bags (ours or anyone's) without rclpy, tolerating a truncated tail.

:func:`read_bag` takes a bag directory (rosbag2 layout) or a bare ``.mcap`` and yields
``(topic, log_time_ns, message)`` decoded with mcap_ros2 from the schemas in the file.
It reads the file as a stream, so a file cut short (a recorder killed by SIGKILL) gives
every complete chunk before the cut; :class:`BagScan` says what was and was not read.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory


class BagError(ValueError):
    """The path is not a bag that can be read at all (with the reason)."""


@dataclass
class BagScan:
    """What a pass over a bag found."""

    path: Path
    messages: int = 0
    truncated: bool = False
    problem: str = ""
    topics: dict[str, str] = field(default_factory=dict)  # topic -> type
    undecodable: dict[str, int] = field(default_factory=dict)


def mcap_file(path: str | Path) -> Path:
    """The .mcap of a bag directory (first in metadata order, else the only one) or the file itself."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise BagError(f"{path} holds no .mcap file")
        return files[0]
    if not path.is_file():
        raise BagError(f"{path} does not exist")
    return path


def read_bag(path: str | Path, scan: BagScan | None = None,
             topics: set[str] | None = None) -> Iterator[tuple[str, int, object]]:
    """Decoded messages in file order; fills ``scan`` as it goes."""
    file = mcap_file(path)
    scan = scan if scan is not None else BagScan(file)
    scan.path = file
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, object] = {}
    factory = DecoderFactory()
    with open(file, "rb") as stream:
        try:
            reader = StreamReader(stream, skip_magic=False, emit_chunks=False)
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    schema = schemas.get(record.schema_id)
                    scan.topics[record.topic] = schema.name if schema else "?"
                elif isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None or (topics is not None and channel.topic not in topics):
                        continue
                    decoder = decoders.get(channel.id)
                    if decoder is None:
                        schema = schemas.get(channel.schema_id)
                        decoder = factory.decoder_for(channel.message_encoding, schema) if schema else None
                        decoders[channel.id] = decoder or False
                    if not decoder:
                        scan.undecodable[channel.topic] = scan.undecodable.get(channel.topic, 0) + 1
                        continue
                    try:
                        message = decoder(record.data)
                    except Exception as exc:  # noqa: BLE001 - a foreign or corrupt payload: count it
                        scan.undecodable[channel.topic] = scan.undecodable.get(channel.topic, 0) + 1
                        scan.problem = f"cannot decode a message on {channel.topic}: {exc}"
                        continue
                    scan.messages += 1
                    yield channel.topic, record.log_time, message
                elif isinstance(record, Chunk):
                    continue
        except (McapError, EOFError, ValueError, OSError, KeyError, struct.error) as exc:
            scan.truncated = True
            scan.problem = f"stopped reading at a damaged or truncated record: {type(exc).__name__}: {exc}"
