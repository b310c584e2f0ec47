"""ROS 2 node: records the GNC topics to a rosbag2-compatible MCAP bag (see bag_format.py).

Topics come from ``topics`` (comma-separated; ``*`` records everything discovered).  Each
is subscribed once a publisher is seen, with QoS adapted to what the publishers offer:
reliable, or transient local, only when every publisher offers it (as rosbag2 does).
Messages are stored as received (CDR, no decode), stamped with the node's clock (sim
time under ``use_sim_time``).  A timer flushes the open chunk every ``flush_period_s``
(wall), so SIGKILL loses at most that much; SIGINT/SIGTERM finalise the bag (footer,
summary, ``rosbag2`` record, then metadata.yaml written atomically), and a second SIGINT or
SIGTERM meanwhile does not interrupt that (see ``ros_main``).


Derived records (docs/bags.md): each message on ``transforms_from`` (the navigation estimate,
nav_msgs/Odometry) also becomes an ``odom -> base_link`` transform on ``/tf``, after the fixed
``map -> odom`` on ``/tf_static`` (tf_frames.py: tf2_msgs/msg/TFMessage, which no node can
publish with the PyPI wheels); the run's input files on ``guidance/run_files`` are also stored
as MCAP attachments (scenario, map, vessel).

A write that fails (disk full, permission, file size limit) stops the recording: the status
on /diagnostics turns ERROR with ``recorder failed: ...`` (``ship-gnc run`` ends the run with
that outcome), the bag is finalised as far as the disk allows (``ship-gnc recover`` rebuilds
it from the records written before the failure), and the node keeps running until stopped.
A bag that cannot even be created ends the node with exit code 6 and that line on stderr.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import sys
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from ship_gnc_bag.bag_format import BagWriter, QosProfile, duration_from_ns
from ship_gnc_bag.tf_frames import BagTransforms
from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_stack_parameters, wall_clock
from ship_gnc_common.run_files import parse_run_files
from ship_gnc_common.status_gate import StatusGate, status_signature
from ship_gnc_common.topics import DIAGNOSTICS, GUIDANCE_RUN_FILES
from ship_gnc_run.outcome import EXIT_CODES, RECORDER_FAILED

RECORDER_EXIT_CODE = EXIT_CODES[RECORDER_FAILED]  # the bag could not be created


def message_class(type_name: str) -> type:
    """``pkg/msg/Type`` to its Python class."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _offered(info) -> QosProfile:
    """A publisher's QoS as discovery reports it, stored as rosbag2 stores it (rmw's policy
    names are the enumerations' names in lower case; history is ``unknown``, depth 0)."""
    q = info.qos_profile
    return QosProfile(history=q.history.name.lower(), depth=int(q.depth), reliability=q.reliability.name.lower(),
                      durability=q.durability.name.lower(), deadline=duration_from_ns(q.deadline.nanoseconds),
                      lifespan=duration_from_ns(q.lifespan.nanoseconds), liveliness=q.liveliness.name.lower(),
                      liveliness_lease_duration=duration_from_ns(q.liveliness_lease_duration.nanoseconds),
                      avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


def recording_qos(offered: list[QosProfile]) -> QoSProfile:
    """The recorder's subscription for a topic with these publishers: reliable, or transient
    local, only when every publisher offers it (as rosbag2 does), and keep-all, so a burst that
    arrives while the node's one thread writes or discovers (seconds on a loaded machine, while
    a lockstep plant goes on stepping) is taken by the middleware's threads and lost to no
    keep-last queue (the harness's probe test shows the difference)."""
    reliable = all(o.reliability == "reliable" for o in offered)
    latched = all(o.durability == "transient_local" for o in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_ALL,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class RecorderNode(Node):
    """Bag recorder for the ship-gnc graph."""

    def __init__(self) -> None:
        super().__init__("recorder")
        p = declare_stack_parameters(self, "recorder")
        source = f"parameters of node '{self.get_name()}'"
        if not str(p["bag_directory"]).strip():
            raise ConfigError(source, "bag_directory", "must name a directory for the bag")
        for name in ("flush_period_s", "discovery_period_s"):
            if not float(p[name]) > 0.0:
                raise ConfigError(source, name, "must be > 0")
        wanted = [t.strip() for t in str(p["topics"]).split(",") if t.strip()]
        self._all = "*" in wanted
        self._wanted = {self.resolve_topic_name(t) for t in wanted if t != "*"}
        try:
            self.bag = BagWriter(Path(str(p["bag_directory"])))
        except FileExistsError as exc:
            raise ConfigError(source, "bag_directory", str(exc)) from None
        except OSError as exc:  # permission, read-only or full file system
            print(f"recorder: {RECORDER_FAILED}: cannot create the bag in {p['bag_directory']}: "
                  f"{describe_os_error(exc)}", file=sys.stderr, flush=True)
            raise SystemExit(RECORDER_EXIT_CODE) from None
        source_topic = str(p["transforms_from"]).strip()
        self._transforms_from = self.resolve_topic_name(source_topic) if source_topic else None
        self._run_files_topic = self.resolve_topic_name(GUIDANCE_RUN_FILES)
        self.transforms = BagTransforms(self.bag, str(p["odom_frame"])) if self._transforms_from else None
        self.failure: str | None = None  # set once a write failed: nothing more is recorded
        self.dropped = 0  # messages received after the failure
        self._recording: dict[str, object] = {}
        self.create_timer(float(p["discovery_period_s"]), self._discover, clock=wall_clock())
        self.create_timer(float(p["flush_period_s"]), self._flush, clock=wall_clock())
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self._status_gate = StatusGate(lambda: self.get_clock().now().nanoseconds > 0)  # start-up: no flood at t = 0
        self.create_timer(float(p["diagnostics_period_s"]), self._publish_diagnostics, clock=wall_clock())
        self._discover()
        what = "all topics" if self._all else sorted(self._wanted)
        self.get_logger().info(f"recording {what} to {self.bag.directory}")

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recording or not (self._all or topic in self._wanted) or len(types) != 1:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            offered = [_offered(info) for info in publishers]
            self.bag.add_topic(topic, types[0], offered)
            self._recording[topic] = self.create_subscription(
                message_class(types[0]), topic, lambda data, topic=topic: self._store(topic, data),
                recording_qos(offered), raw=True)

    def _store(self, topic: str, data: bytes) -> None:
        if self.failure is not None:
            self.dropped += 1
            return
        now = self.get_clock().now().nanoseconds
        try:
            self.bag.write(topic, data, now)
            if topic == self._transforms_from and self.transforms is not None:
                self.transforms.odometry(deserialize_message(data, Odometry), now)
            elif topic == self._run_files_topic and not self.bag.attachments:
                self._attach_run_files(deserialize_message(data, String).data, now)
        except OSError as exc:
            self._fail(exc)

    def _attach_run_files(self, text: str, now_ns: int) -> None:
        """The run's scenario, map and vessel files as MCAP attachments (a damaged text is
        logged and left as the message it came in)."""
        try:
            files = parse_run_files(text, GUIDANCE_RUN_FILES)
        except ConfigError as exc:
            self.get_logger().error(f"not attached: {exc}")
            return
        for f in files:
            self.bag.attach(f"{f.role}/{f.name}", f.media_type, f.text.encode(), now_ns)

    def _flush(self) -> None:
        if self.failure is None:
            try:
                self.bag.flush()
            except OSError as exc:
                self._fail(exc)

    def _fail(self, exc: OSError) -> None:
        """Stop recording after a failed write, say so at once, finalise what the disk allows."""
        written = sum(self.bag.counts().values())
        self.failure = (f"{describe_os_error(exc)} writing {self.bag.directory} after {written} messages; "
                        f"ship-gnc recover rebuilds the bag from what was written")
        self.get_logger().error(f"{RECORDER_FAILED}: {self.failure}")
        self._publish_diagnostics()
        self._finalise()

    def _finalise(self) -> None:
        """Close the bag; on a failing disk keep what is already in the file (one log line)."""
        try:
            self.bag.close()
        except OSError as exc:
            self.get_logger().error(f"could not finalise the bag ({describe_os_error(exc)}); "
                                    "the records written before the failure stay readable")
            close_quietly(self.bag)

    def _publish_diagnostics(self) -> None:
        values = {f"recorded {name}": str(count) for name, count in self.bag.counts().items()}
        # the publishers each subscription is matched with: a subscription exists before DDS has
        # matched it, and a volatile topic's messages published in between never reach the bag
        values.update({f"matched {name}": str(sub.get_publisher_count()) for name, sub in self._recording.items()})
        level, message = DiagnosticStatus.OK, str(self.bag.directory)
        if self.failure is not None:
            level, message = DiagnosticStatus.ERROR, f"{RECORDER_FAILED}: {self.failure}"
            values["dropped after the failure"] = str(self.dropped)
        # before the first step only a change of what the harness waits on (its subscriptions'
        # matches) is news: its own recorded statuses would otherwise change the counts each time
        said = {k: v for k, v in values.items() if k.startswith("matched ")}
        if not self._status_gate.allow(status_signature(level, message, said)):
            return
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: bag", level, message,
                                                   "ship_gnc_bag", values, self.get_clock().now().to_msg()))

    def destroy_node(self) -> None:
        """Finalise the bag (summary, metadata.yaml) before the node goes."""
        if self.failure is None:
            self._finalise()
        super().destroy_node()


def describe_os_error(exc: OSError) -> str:
    """``disk full (ENOSPC)``, ``permission denied (EACCES)``, ... for a failed write."""
    names = {errno.ENOSPC: "disk full", errno.EDQUOT: "disk quota exceeded", errno.EACCES: "permission denied",
             errno.EPERM: "operation not permitted", errno.EROFS: "read-only file system",
             errno.EFBIG: "file size limit reached"}
    code = errno.errorcode.get(exc.errno or 0, "")
    what = names.get(exc.errno or 0, exc.strerror or str(exc))
    return f"{what} ({code})" if code else what


def close_quietly(bag: BagWriter) -> None:
    """Release the bag's file after a failed close (the OS may refuse the buffered rest)."""
    stream = getattr(bag, "_stream", None)
    if stream is not None:
        with contextlib.suppress(OSError):
            stream.close()
    bag._closed = True  # noqa: SLF001 - nothing more can be written to this file


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_gnc_bag recorder_node``."""
    return run_node("recorder", RecorderNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
