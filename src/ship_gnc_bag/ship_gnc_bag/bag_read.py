"""Read MCAP bags (ours or anyone's) without rclpy: the one damaged-file path of ``report``
and ``replay``.

:func:`read_bag` takes a bag directory (rosbag2 layout) or a bare ``.mcap`` and yields
``(topic, log_time_ns, message)`` decoded with mcap_ros2 from the schemas in the file.
:func:`records` is the bounded reader under it, shared with ``replay``:

* the file must exist, be a regular non-empty file and start with the MCAP magic;
* no read is ever longer than the bytes left in the file (a bit flip in a length field
  cannot ask for gigabytes), and a chunk may not claim to decompress to more than
  :data:`MAX_CHUNK_BYTES`;
* chunk CRCs are checked: a damaged chunk is skipped and counted, the rest is read;
* a damaged record outside a chunk ends the pass (the file is cut or misaligned there);
  what was read before is kept and :class:`BagScan` says what happened, in one line.

So a truncated bag (a recorder killed by SIGKILL) gives every complete chunk before the
cut, a bit-flipped bag every intact chunk, and garbage, an empty or a non-MCAP file a
:class:`BagError` or a scan with nothing read; never a traceback, never unbounded time.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Attachment, Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

MCAP_MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 1 << 30  # a chunk's claimed uncompressed size; ours are 768 KiB


class BagError(ValueError):
    """The path is not a bag that can be read at all (with the reason, one line)."""


@dataclass
class BagScan:
    """What a pass over a bag found."""

    path: Path
    messages: int = 0
    truncated: bool = False  # the pass ended early, or skipped damaged chunks
    problem: str = ""
    topics: dict[str, str] = field(default_factory=dict)  # topic -> type
    undecodable: dict[str, int] = field(default_factory=dict)
    damaged_chunks: int = 0
    attachments: dict[str, bytes] = field(default_factory=dict)  # name -> data (CRC checked by the reader)

    def note(self, problem: str) -> None:
        """Record a problem (the first one is kept: it is where the damage starts)."""
        self.truncated = True
        self.problem = self.problem or " ".join(problem.split())[:300]


def mcap_file(path: str | Path) -> Path:
    """The .mcap of a bag directory (first in metadata order, else the only one) or the file itself."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise BagError(f"{path} holds no .mcap file")
        return files[0]
    if not path.exists():
        raise BagError(f"{path} does not exist")
    if not path.is_file():
        raise BagError(f"{path} is not a regular file")
    return path


def checked_mcap_file(path: str | Path) -> tuple[Path, int]:
    """:func:`mcap_file`, refused unless it is non-empty and starts with the MCAP magic; and its size."""
    file = mcap_file(path)
    try:
        size = file.stat().st_size
        with open(file, "rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise BagError(f"{file}: cannot read it: {exc.strerror or exc}") from None
    if size == 0:
        raise BagError(f"{file} is empty")
    if head != MCAP_MAGIC:
        raise BagError(f"{file} is not an MCAP file (it does not start with the MCAP magic bytes)")
    return file, size


class _BoundedStream:
    """A file whose ``read(n)`` never asks for more than the bytes left in it."""

    def __init__(self, stream, size: int) -> None:
        self._stream, self._size = stream, size

    def read(self, n: int = -1) -> bytes:
        left = self._size - self._stream.tell()
        return self._stream.read(left if n is None or n < 0 else min(n, max(left, 0)))

    def tell(self) -> int:
        return self._stream.tell()


def records(path: str | Path, scan: BagScan) -> Iterator[object]:
    """Schema, Channel, Message and Attachment records of the data section in file order (see the module)."""
    file, size = checked_mcap_file(path)
    scan.path = file
    with open(file, "rb") as raw:
        reader = StreamReader(_BoundedStream(raw, size), skip_magic=False, emit_chunks=True,
                              validate_crcs=True, record_size_limit=size)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    yield from _chunk_records(record, scan)
                elif isinstance(record, (Schema, Channel, Message)):
                    yield record
                elif isinstance(record, Attachment):
                    scan.attachments[record.name] = record.data
                    yield record  # for a copy (recovery); readers of messages pass it by
                elif isinstance(record, (DataEnd, Footer)):
                    return  # the summary section only repeats what the data section had
        except Exception as exc:  # noqa: BLE001 - any parser failure on damaged bytes ends the pass, named
            scan.note(f"stopped reading at a damaged or truncated record at byte {raw.tell()} of {size}: "
                      f"{type(exc).__name__}: {exc}")


def _chunk_records(chunk: Chunk, scan: BagScan) -> list:
    """The records of one chunk, or none (counted) when it is damaged."""
    if chunk.uncompressed_size > MAX_CHUNK_BYTES:
        scan.damaged_chunks += 1
        scan.note(f"a chunk claims {chunk.uncompressed_size} bytes uncompressed (more than {MAX_CHUNK_BYTES}); "
                  "skipped")
        return []
    try:
        return [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, (Schema, Channel, Message))]
    except Exception as exc:  # noqa: BLE001 - a damaged chunk (CRC, compression, records) is skipped, counted
        scan.damaged_chunks += 1
        scan.note(f"skipped {scan.damaged_chunks} damaged chunk(s): {type(exc).__name__}: {exc}")
        return []


def read_bag(path: str | Path, scan: BagScan | None = None,
             topics: set[str] | Callable[[str], bool] | None = None) -> Iterator[tuple[str, int, object]]:
    """Decoded messages in file order (of the ``topics`` named, or those it accepts, else all);
    fills ``scan`` as it goes (``scan.topics``: every topic of the bag, wanted or not)."""
    scan = scan if scan is not None else BagScan(Path(path))
    wanted = topics if topics is None or callable(topics) else topics.__contains__
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, object] = {}
    factory = DecoderFactory()
    for record in records(path, scan):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
            schema = schemas.get(record.schema_id)
            scan.topics[record.topic] = schema.name if schema else "?"
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None or (wanted is not None and not wanted(channel.topic)):
                continue
            decoder = decoders.get(channel.id)
            if decoder is None:
                schema = schemas.get(channel.schema_id)
                try:
                    decoder = factory.decoder_for(channel.message_encoding, schema) if schema else None
                except Exception as exc:  # noqa: BLE001 - a damaged or foreign schema text: count its messages
                    scan.problem = scan.problem or f"cannot parse the schema of {channel.topic}: {exc}"[:300]
                    decoder = None
                decoders[channel.id] = decoder or False
            if not decoder:
                scan.undecodable[channel.topic] = scan.undecodable.get(channel.topic, 0) + 1
                continue
            try:
                message = decoder(record.data)
            except Exception as exc:  # noqa: BLE001 - a foreign or corrupt payload: count it
                scan.undecodable[channel.topic] = scan.undecodable.get(channel.topic, 0) + 1
                scan.problem = scan.problem or f"cannot decode a message on {channel.topic}: {exc}"[:300]
                continue
            scan.messages += 1
            yield channel.topic, record.log_time, message


@dataclass
class ReplayBag:
    """An intact bag's messages for replay: (channel id, log time ns, serialized data)."""

    path: Path
    channels: dict[int, Channel]
    schemas: dict[int, Schema]
    messages: list[tuple[int, int, bytes]]

    @property
    def span_s(self) -> float:
        times = [t for _, t, _ in self.messages]
        return (max(times) - min(times)) / 1e9 if times else 0.0


MAX_REPLAY_SPAN_S = 7 * 86400.0  # log times further apart than a week: a damaged stamp, not a recording


def load_for_replay(path: str | Path) -> ReplayBag:
    """Read the whole bag (bounded) before anything is published; refuse any damage.

    Replay republishes what it reads into a live graph, so unlike ``report`` it does not
    go on with what was readable: a truncated or damaged bag is a :class:`BagError` naming
    the problem (``ship-gnc recover`` writes a clean bag of the readable part).
    """
    scan = BagScan(Path(path))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[tuple[int, int, bytes]] = []
    for record in records(path, scan):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            if record.schema_id not in schemas:
                raise BagError(f"{scan.path}: channel {record.topic!r:.60} names schema {record.schema_id}, "
                               "which the bag does not hold")
            channels[record.id] = record
        elif isinstance(record, Message):
            if record.channel_id not in channels:
                raise BagError(f"{scan.path}: a message on channel {record.channel_id}, which the bag does not hold")
            messages.append((record.channel_id, record.log_time, record.data))
    if scan.truncated:
        raise BagError(f"{scan.path}: damaged, not replayed ({scan.problem}); 'ship-gnc recover' writes a clean "
                       "bag of what is readable")
    if not messages:
        raise BagError(f"{scan.path}: no messages to replay")
    bag = ReplayBag(scan.path, channels, schemas, messages)
    if bag.span_s > MAX_REPLAY_SPAN_S:
        raise BagError(f"{scan.path}: its log times span {bag.span_s:.3g} s, more than the {MAX_REPLAY_SPAN_S:.0f} s "
                       "replay accepts (a damaged time stamp?)")
    return bag
