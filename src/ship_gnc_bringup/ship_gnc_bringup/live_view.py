"""Live view: the graph's topics over the Foxglove WebSocket protocol (foxglove-sdk).

A node (``live_view``) that subscribes to the graph's topics as the recorder does (raw CDR,
QoS adapted to the publishers) and forwards each message unchanged to a Foxglove WebSocket
server, under the same topic, type name and ``ros2msg`` schema text as in the bags, so the
layout in ``config/foxglove/`` opens a live run as it opens a bag.  It adds the frames the
bags have (tf_frames.py): ``map -> odom`` on ``/tf_static`` and ``odom -> base_link`` on
``/tf`` from the navigation estimate, and broadcasts the sim time (``/clock``) as the
server's time.  A client that subscribes late to a latched topic (route, map, mission state,
``/tf_static``) gets its last message at once.

Loopback only by default (``host: 127.0.0.1``); ``port: 0`` lets the system choose (the
node logs the address it serves).  Interfaces (docs/frames_and_live_view.md):

* ``ros2 run ship_gnc_bringup live_view_node --ros-args -p port:=8765`` (parameters in
  config/ship_gnc.yaml, section ``live_view``; a launch file starts this executable);
* ``ship-gnc run SCENARIO --live [PORT]``;
* :func:`serve` from Python (blocks until Ctrl-C).
"""

from __future__ import annotations

import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from ship_gnc_bag.bag_format import message_definition
from ship_gnc_bag.recorder_node import _offered, message_class
from ship_gnc_bag.tf_frames import (
    TF_STATIC_TOPIC,
    TF_TOPIC,
    TF_TYPE,
    encode_tf,
    odometry_transform,
    static_transforms,
    tf_definition,
)
from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.ros_main import run_node
from ship_gnc_common.ros_params import declare_stack_parameters, wall_clock
from ship_gnc_common.topics import CLOCK, DIAGNOSTICS

SERVER_NAME = "ship-gnc"
LATCHED_DEPTH = 1
STREAM_DEPTH = 100  # as the state topics' publishers: room for a burst while a client is slow


class _Forward:
    """One topic forwarded: its Foxglove channel and, for a latched topic, its last message."""

    def __init__(self, channel, latched: bool) -> None:
        self.channel, self.latched = channel, latched
        self.last: bytes | None = None

    def send(self, data: bytes, log_time_ns: int) -> None:
        if self.latched:
            self.last = data
        self.channel.log(data, log_time=log_time_ns)


class _Listener:
    """foxglove-sdk server callbacks (its own thread): a late subscriber to a latched topic
    gets the topic's last message, as a transient-local ROS subscription would."""

    def __init__(self) -> None:
        self.by_channel: dict[int, _Forward] = {}
        self.clients: set[int] = set()
        self.lock = threading.Lock()

    def on_subscribe(self, client, channel) -> None:
        with self.lock:
            self.clients.add(client.id)
            forward = self.by_channel.get(channel.id)
        if forward is not None and forward.latched and forward.last is not None:
            forward.channel.log(forward.last)

    def on_unsubscribe(self, client, channel) -> None:
        return None


class LiveViewNode(Node):
    """Serves the graph's topics to Foxglove over a WebSocket (see the module)."""

    def __init__(self) -> None:
        super().__init__("live_view")
        import foxglove
        from foxglove.websocket import Capability

        p = declare_stack_parameters(self, "live_view")
        source = f"parameters of node '{self.get_name()}'"
        port = int(p["port"])
        if not 0 <= port <= 65535:
            raise ConfigError(source, "port", f"must be 0 (the system chooses) or 1-65535, got {port}")
        for name in ("discovery_period_s", "diagnostics_period_s"):
            if not float(p[name]) > 0.0:
                raise ConfigError(source, name, "must be > 0")
        if not str(p["host"]).strip():
            raise ConfigError(source, "host", "must name an address to listen on (127.0.0.1: this machine only)")
        self._wanted = {self.resolve_topic_name(t.strip()) for t in str(p["topics"]).split(",") if t.strip()}
        source_topic = str(p["transforms_from"]).strip()
        self._transforms_from = self.resolve_topic_name(source_topic) if source_topic else None
        self._odom_frame = str(p["odom_frame"])
        self._fox_context = foxglove.Context()
        self._listener = _Listener()
        try:
            self.server = foxglove.start_server(name=SERVER_NAME, host=str(p["host"]), port=port,
                                                capabilities=[Capability.Time], server_listener=self._listener,
                                                supported_encodings=["cdr"], context=self._fox_context)
        except Exception as exc:  # noqa: BLE001 - the port is taken, the address is not this machine's, ...
            raise ConfigError(source, "port", f"cannot serve on {p['host']}:{port}: {exc}") from None
        self.url = f"ws://{p['host']}:{self.server.port}"
        self._channels_by_topic: dict[str, _Forward] = {}
        self._forwarding: dict[str, object] = {}
        self._map_frame: str | None = None
        if self._transforms_from:
            self._tf = self._channel(TF_TOPIC, TF_TYPE, tf_definition(), latched=False)
            self._tf_static = self._channel(TF_STATIC_TOPIC, TF_TYPE, tf_definition(), latched=True)
        self.sent = 0
        self.create_timer(float(p["discovery_period_s"]), self._discover, clock=wall_clock())
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_timer(float(p["diagnostics_period_s"]), self._publish_diagnostics, clock=wall_clock())
        self._discover()
        self.get_logger().info(f"live view on {self.url} (Foxglove: Open connection, Foxglove WebSocket)")

    def _channel(self, topic: str, type_name: str, definition: str, latched: bool) -> _Forward:
        import foxglove

        schema = foxglove.Schema(name=type_name, encoding="ros2msg", data=definition.encode())
        channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._fox_context)
        forward = _Forward(channel, latched)
        with self._listener.lock:
            self._listener.by_channel[channel.id()] = forward
        self._channels_by_topic[topic] = forward
        return forward

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._forwarding or topic not in self._wanted or len(types) != 1:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            offered = [_offered(info) for info in publishers]
            reliable = all(o.reliability == "reliable" for o in offered)
            latched = all(o.durability == "transient_local" for o in offered)
            qos = QoSProfile(depth=LATCHED_DEPTH if latched else STREAM_DEPTH,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            forward = self._channel(topic, types[0], message_definition(types[0]), latched)
            self._forwarding[topic] = self.create_subscription(
                message_class(types[0]), topic,
                lambda data, topic=topic, forward=forward: self._on(topic, forward, data), qos, raw=True)

    def _on(self, topic: str, forward: _Forward, data: bytes) -> None:
        now = self.get_clock().now().nanoseconds
        forward.send(data, now)
        self.sent += 1
        if topic == CLOCK:
            self.server.broadcast_time(now)
        elif topic == self._transforms_from:
            odom = deserialize_message(data, Odometry)
            if self._map_frame is None:
                self._map_frame = odom.header.frame_id
                stamp = odometry_transform(odom).stamp_ns
                self._tf_static.send(encode_tf(static_transforms(stamp, self._odom_frame, self._map_frame)), now)
            self._tf.send(encode_tf([odometry_transform(odom, self._odom_frame)]), now)

    def _publish_diagnostics(self) -> None:
        values = {"url": self.url, "clients": str(len(self._listener.clients)), "messages sent": str(self.sent),
                  "topics": ",".join(sorted(self._channels_by_topic))}
        self.diag_pub.publish(conv.diagnostics_msg(f"{self.get_name()}: server", DiagnosticStatus.OK, self.url,
                                                   "ship_gnc_bringup", values, self.get_clock().now().to_msg()))

    def destroy_node(self) -> None:
        """Stop the server (clients see the connection close) before the node goes."""
        self.server.stop()
        super().destroy_node()


def serve(domain_id: int | None = None, port: int = 8765, host: str = "127.0.0.1",
          params_file: str | None = None) -> int:
    """Serve the graph on ``domain_id`` (None: ``ROS_DOMAIN_ID``) until Ctrl-C; the exit code.

    Runs :class:`LiveViewNode` in this process: the stack's defaults (config/ship_gnc.yaml),
    ``params_file`` on top if given, then ``port`` and ``host``, as ``live_view_node`` does.
    """
    import os

    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))
    args = ["--ros-args", *(["--params-file", str(params_file)] if params_file else []),
            "-p", f"port:={int(port)}", "-p", f"host:={host}"]
    return main(args)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run ship_gnc_bringup live_view_node``."""
    return run_node("live_view", LiveViewNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
