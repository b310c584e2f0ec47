"""rosbag2-compatible MCAP bags without rosbag2: definitions, hashes, QoS, writer. No rclpy.

What Jazzy's rosbag2 MCAP storage writes (rosbag2_storage ``yaml.hpp``/``qos.cpp``,
rosbag2_storage_mcap ``mcap_storage.cpp``), and what this writer reproduces:

* a directory with ``metadata.yaml`` (``rosbag2_bagfile_information``, version 9) and
  ``<name>_0.mcap`` with header profile ``ros2``;
* one schema per type, named ``pkg/msg/Type``, encoding ``ros2msg``, its text the type's
  ``.msg`` file followed by each dependency after a line of 80 ``=`` and ``MSG: pkg/Type``;
* channels with message encoding ``cdr`` and metadata ``offered_qos_profiles`` (the QoS
  list dumped to a YAML *string*, MCAP metadata being a string map) and ``topic_type_hash``
  (``RIHS01_...``, from the type's installed ``.json``);
* in version 9, ``offered_qos_profiles`` of metadata.yaml and of the ``rosbag2`` metadata
  record (the serialized metadata, written when the bag closes) is a YAML *sequence* of QoS
  maps with named policies (``reliable``, ``transient_local``, ``unknown``, ...); versions
  4-8 held a string there, which a version-9 reader refuses;
* the offered QoS as DDS discovery reports it: history ``unknown`` with depth 0 (discovery
  carries neither; ``ros2 bag play`` then publishes with its default history, keep_last 10).

The writer flushes a chunk on :meth:`BagWriter.flush` (the recorder calls it on a timer),
so a killed recorder leaves every chunk written before the last flush readable.
metadata.yaml is written atomically (a temporary file renamed over it).
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

SEPARATOR = "=" * 80
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
ROS_DISTRO = "jazzy"


def share_dirs() -> list[Path]:
    """Install prefixes' share directories (AMENT_PREFIX_PATH, else this interpreter's)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] or [sys.prefix]
    return [Path(p) / "share" for p in prefixes]


def _interface_file(type_name: str, suffix: str) -> Path:
    pkg, kind, name = _split(type_name)
    for share in share_dirs():
        path = share / pkg / kind / f"{name}{suffix}"
        if path.is_file():
            return path
    raise FileNotFoundError(f"no {suffix} file for {type_name} under {share_dirs()}")


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise ValueError(f"not a ROS type name: {type_name!r}")


def _dependencies(pkg: str, text: str) -> list[str]:
    """Message types a .msg text uses, as pkg/msg/Type, in order of appearance."""
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[0]:
            continue
        field_type = re.sub(r"\[.*\]", "", line.split()[0])
        field_type = re.sub(r"<=\d+", "", field_type)
        if field_type in PRIMITIVES or field_type.startswith("string") or field_type.startswith("wstring"):
            continue
        if field_type == "Header":
            field_type = "std_msgs/Header"
        if "/" not in field_type:
            field_type = f"{pkg}/{field_type}"
        p, t = field_type.split("/")[0], field_type.split("/")[-1]
        deps.append(f"{p}/msg/{t}")
    return deps


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (e.g. ``geometry_msgs/msg/PoseStamped``)."""
    return definition_from_text(type_name, _interface_file(type_name, ".msg").read_text())


def definition_from_text(type_name: str, top: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` whose own .msg text is ``top`` (a type not
    installed here, e.g. tf2_msgs/msg/TFMessage); its dependencies must be installed."""
    pkg, _, _ = _split(type_name)
    sections, seen, queue = [], {type_name}, list(_dependencies(pkg, top))
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = _interface_file(dep, ".msg").read_text()
        p, _, t = _split(dep)
        sections.append(f"{SEPARATOR}\nMSG: {p}/{t}\n{text}")
        queue.extend(_dependencies(p, text))
    return "\n".join([top.rstrip("\n"), *[s.rstrip("\n") for s in sections]]) + "\n"


def type_hash(type_name: str) -> str:
    """``RIHS01_...`` of ``type_name`` from its installed type description (.json)."""
    doc = json.loads(_interface_file(type_name, ".json").read_text())
    for entry in doc["type_hashes"]:
        if entry["type_name"] == type_name:
            return entry["hash_string"]
    raise KeyError(f"{type_name} has no hash in its type description")


Duration = tuple[int, int]  # (sec, nsec) as rmw_time_t
INFINITE: Duration = (9223372036, 854775807)  # RMW_DURATION_INFINITE
# rmw's names (rmw_qos_*_policy_to_str; rosbag2 writes "unknown" for UNKNOWN) by the
# enumeration values that versions 4-8 stored
HISTORY_NAMES = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
RELIABILITY_NAMES = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
DURABILITY_NAMES = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
LIVELINESS_NAMES = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"}
POLICY_NAMES = {"history": HISTORY_NAMES, "reliability": RELIABILITY_NAMES, "durability": DURABILITY_NAMES,
                "liveliness": LIVELINESS_NAMES}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 stores it, with rmw's policy names.

    The defaults are what DDS discovery reports for a publisher created with rclpy's
    defaults: history and depth are not part of discovery (``unknown``, 0).
    """

    history: str = "unknown"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: Duration = INFINITE
    lifespan: Duration = INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: Duration = INFINITE
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for policy, names in POLICY_NAMES.items():
            if getattr(self, policy) not in names.values():
                raise ValueError(f"QoS {policy} {getattr(self, policy)!r} is not one of {sorted(names.values())}")

    def as_dict(self) -> dict:
        """The version-9 QoS map (``convert<rclcpp::QoS>::encode``), in rosbag2's key order."""
        def duration(d: Duration) -> dict:
            return {"sec": int(d[0]), "nsec": int(d[1])}

        return {"history": self.history, "depth": int(self.depth), "reliability": self.reliability,
                "durability": self.durability, "deadline": duration(self.deadline),
                "lifespan": duration(self.lifespan), "liveliness": self.liveliness,
                "liveliness_lease_duration": duration(self.liveliness_lease_duration),
                "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions)}

    @classmethod
    def from_dict(cls, qos: dict) -> QosProfile:
        """A QoS map of any metadata version (4-8: policies as numbers; 9: names)."""
        def name(policy: str) -> str:
            value = qos[policy]
            return POLICY_NAMES[policy][value] if isinstance(value, int) else str(value)

        def duration(key: str) -> Duration:
            d = qos.get(key) or {"sec": INFINITE[0], "nsec": INFINITE[1]}
            return int(d["sec"]), int(d["nsec"])

        return cls(history=name("history"), depth=int(qos.get("depth", 0)), reliability=name("reliability"),
                   durability=name("durability"), deadline=duration("deadline"), lifespan=duration("lifespan"),
                   liveliness=name("liveliness"), liveliness_lease_duration=duration("liveliness_lease_duration"),
                   avoid_ros_namespace_conventions=bool(qos.get("avoid_ros_namespace_conventions", False)))


def duration_from_ns(nanoseconds: int) -> Duration:
    """(sec, nsec) of a duration in ns; rclpy's infinite (2^63 - 1 ns) is rmw's infinite."""
    return divmod(int(nanoseconds), 1_000_000_000)


def qos_yaml(profiles: list[QosProfile]) -> str:
    """A channel's ``offered_qos_profiles``: the version-9 QoS sequence dumped to a string."""
    return yaml.safe_dump([p.as_dict() for p in profiles], sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_qos_yaml(text: str) -> list[QosProfile]:
    """The profiles of a channel's ``offered_qos_profiles`` string (any version; '' = none)."""
    if not text.strip():
        return []
    doc = yaml.safe_load(text)
    if not isinstance(doc, list) or not all(isinstance(q, dict) for q in doc):
        raise ValueError(f"offered_qos_profiles is not a list of QoS maps: {text[:80]!r}")
    return [QosProfile.from_dict(q) for q in doc]


@dataclass
class _Topic:
    name: str
    type_name: str
    qos: list[QosProfile]
    hash: str
    channel_id: int
    count: int = 0


@dataclass
class BagWriter:
    """Writes one rosbag2-style MCAP bag directory."""

    directory: Path
    chunk_size: int = 768 * 1024
    _topics: dict[str, _Topic] = field(default_factory=dict)
    _schemas: dict[str, int] = field(default_factory=dict)
    _start_ns: int | None = None
    _end_ns: int = 0

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)
        if self.directory.exists() and any(self.directory.iterdir()):
            raise FileExistsError(f"bag directory {self.directory} exists and is not empty")
        self.directory.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.directory.name}_0.mcap"
        self._stream = open(self.directory / self.file_name, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._stream, chunk_size=self.chunk_size, compression=CompressionType.NONE)
        self._writer.start(profile="ros2", library="ship-gnc recorder")
        self._closed = False
        self.attachments: list[str] = []

    def add_topic(self, name: str, type_name: str, qos: list[QosProfile]) -> None:
        """Register a topic (once) with the QoS its publishers offer."""
        self.add_topic_as(name, type_name, message_definition(type_name), qos, type_hash(type_name))

    def add_topic_as(self, name: str, type_name: str, definition: str, qos: list[QosProfile], digest: str) -> None:
        """Register a topic with its schema text, offered QoS and hash given (e.g. copied from a bag)."""
        if name in self._topics:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(name=type_name, encoding="ros2msg",
                                                                    data=definition.encode())
        channel = self._writer.register_channel(topic=name, message_encoding="cdr", schema_id=self._schemas[type_name],
                                                metadata={"offered_qos_profiles": qos_yaml(qos),
                                                          "topic_type_hash": digest})
        self._topics[name] = _Topic(name, type_name, list(qos), digest, channel)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """One serialized (CDR) message."""
        entry = self._topics[topic]
        self._writer.add_message(channel_id=entry.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=entry.count)
        entry.count += 1
        self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
        self._end_ns = max(self._end_ns, log_time_ns)

    def attach(self, name: str, media_type: str, data: bytes, log_time_ns: int) -> None:
        """An MCAP attachment (a file the run used; rosbag2 ignores attachments, Foxglove and
        ``mcap`` list them)."""
        self._writer.add_attachment(create_time=log_time_ns, log_time=log_time_ns, name=name, media_type=media_type,
                                    data=data)
        self.attachments.append(name)

    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {t.name: t.count for t in self._topics.values()}

    def flush(self) -> None:
        """End the chunk in progress and push it to the file (crash safety)."""
        if not self._closed:
            self._writer.flush()

    def metadata(self) -> dict:
        """The ``rosbag2_bagfile_information`` mapping (version 9)."""
        start = self._start_ns or 0
        duration = max(self._end_ns - start, 0)
        total = sum(t.count for t in self._topics.values())
        topics = [{"topic_metadata": {"name": t.name, "type": t.type_name, "serialization_format": "cdr",
                                      "offered_qos_profiles": [q.as_dict() for q in t.qos],
                                      "type_description_hash": t.hash},
                   "message_count": t.count} for t in self._topics.values()]
        return {"version": 9, "storage_identifier": "mcap", "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start}, "message_count": total,
                "topics_with_message_count": topics, "compression_format": "", "compression_mode": "",
                "relative_file_paths": [self.file_name],
                "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                           "duration": {"nanoseconds": duration}, "message_count": total}],
                "custom_data": None, "ros_distro": ROS_DISTRO}

    def close(self) -> None:
        """Finish the MCAP (summary, indexes, rosbag2 record) and write metadata.yaml."""
        if self._closed:
            return
        info = self.metadata()
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)})
        self._writer.finish()
        self._stream.close()
        self._closed = True
        write_metadata_yaml(self.directory, info)


def write_metadata_yaml(directory: Path, info: dict) -> None:
    """``metadata.yaml`` as ``ros2 bag info`` reads it, written atomically: a temporary
    file in the same directory, synced, then renamed over the old one, so an interrupted
    writer leaves the old file or the new one, never half of either."""
    text = yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False, default_flow_style=False)
    target = Path(directory) / "metadata.yaml"
    temporary = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        with open(temporary, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, target)
    finally:
        if temporary.exists():
            temporary.unlink()
