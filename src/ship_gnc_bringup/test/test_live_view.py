"""The live view: ``live_view_node`` as its own process serves the graph's topics over the
Foxglove WebSocket protocol; a WebSocket client (``websockets``, loopback only, every wait
bounded) subscribes and receives the ship's pose and the frames, as Foxglove would."""

from __future__ import annotations

import json
import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from websockets.sync.client import connect

from ship_gnc_bag.tf_frames import TF_TYPE, decode_tf, tf_definition
from ship_gnc_bringup.harness import Graph, NodeSpec
from ship_gnc_common import ros_conversions as conv
from ship_gnc_common.stack_config import node_defaults

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)
REPO = Path(__file__).resolve().parents[3]
CONFIG = REPO / "config" / "ship_gnc.yaml"
LAYOUT = REPO / "config" / "foxglove" / "ship_gnc_layout.json"
SUBPROTOCOL = "foxglove.sdk.v1"  # the protocol foxglove-sdk speaks (Foxglove's app offers it)
MESSAGE_DATA = 0x01  # binary opcode of the protocol: subscription id u32, log time u64, payload


def _url(graph: Graph, diags) -> str:
    """The live view's address, from its status on /diagnostics."""
    def url() -> str | None:
        values = conv.latest_status_values(diags.messages, "live_view")
        return values.get("url")
    graph.wait_until(lambda: url() is not None, 60.0, "the live view's status")
    return url()


class Client:
    """A Foxglove WebSocket client: channels as advertised, subscriptions, decoded messages."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.channels: dict[str, dict] = {}
        self.server_info: dict = {}
        self.subscribed: dict[int, str] = {}  # subscription id -> topic
        self.received: dict[str, list[tuple[int, bytes]]] = {}

    def pump(self, timeout_s: float) -> None:
        """Take what the server sent within ``timeout_s``."""
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return
        if isinstance(frame, str):
            doc = json.loads(frame)
            if doc.get("op") == "serverInfo":
                self.server_info = doc
            elif doc.get("op") == "advertise":
                self.channels.update({c["topic"]: c for c in doc["channels"]})
        elif frame and frame[0] == MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            self.received.setdefault(self.subscribed[sub_id], []).append((log_time, frame[13:]))

    def subscribe(self, topic: str) -> None:
        sub_id = len(self.subscribed) + 1
        self.subscribed[sub_id] = topic
        self.ws.send(json.dumps({"op": "subscribe",
                                 "subscriptions": [{"id": sub_id, "channelId": self.channels[topic]["id"]}]}))


def test_a_client_subscribes_and_receives_the_pose_and_the_frames():
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    with Graph() as graph:
        diags = graph.probe.record("/diagnostics", DiagnosticArray)
        view = graph.start(NodeSpec("ship_gnc_bringup", "live_view_node", name="live_view", params_files=[CONFIG],
                                    overrides={"port": 0, "use_sim_time": False}))
        pose_pub = graph.probe.node.create_publisher(PoseStamped, "/ship/pose", reliable)
        odom_pub = graph.probe.node.create_publisher(Odometry, "/navigation/odom", reliable)
        url = _url(graph, diags)
        assert re.fullmatch(r"ws://127\.0\.0\.1:\d+", url), url  # loopback by default
        with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10.0, close_timeout=5.0) as ws:
            client = Client(ws)
            eta = np.array([-120.0, 340.0, 0.7])  # NED: north, east, heading

            def publish() -> None:
                stamp = 1_000_000_000 * (len(client.received.get("/ship/pose", [])) + 1)
                pose_pub.publish(conv.pose_to_msg(eta, stamp, "map"))
                odom_pub.publish(conv.odometry_to_msg(eta, np.zeros(3), stamp, "map", "base_link"))

            def advertised() -> bool:
                client.pump(0.05)
                return {"/ship/pose", "/tf", "/tf_static"} <= set(client.channels)
            graph.publish_until(publish, advertised, 30.0, "the live view advertising /ship/pose and the frames")
            assert client.channels["/tf"]["schemaName"] == TF_TYPE
            assert client.channels["/tf"]["schema"] == tf_definition()
            assert client.channels["/ship/pose"]["encoding"] == "cdr"
            for topic in ("/ship/pose", "/tf", "/tf_static"):
                client.subscribe(topic)

            def received() -> bool:
                client.pump(0.05)
                return all(client.received.get(t) for t in ("/ship/pose", "/tf", "/tf_static"))
            graph.publish_until(publish, received, 30.0, "a pose and the frames over the WebSocket")
        _, data = client.received["/ship/pose"][0]
        pose = deserialize_message(data, PoseStamped)
        assert pose.header.frame_id == "map"
        assert (pose.pose.position.x, pose.pose.position.y) == pytest.approx((340.0, -120.0))  # ENU
        [tf] = decode_tf(client.received["/tf"][0][1]).transforms
        assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_link")
        assert (tf.transform.translation.x, tf.transform.translation.y) == pytest.approx((340.0, -120.0))
        [static] = decode_tf(client.received["/tf_static"][0][1]).transforms
        assert (static.header.frame_id, static.child_frame_id) == ("map", "odom")
        assert view.alive


def test_a_port_already_served_is_refused_in_one_line_naming_it():
    with Graph() as graph:
        diags = graph.probe.record("/diagnostics", DiagnosticArray)
        graph.start(NodeSpec("ship_gnc_bringup", "live_view_node", name="live_view", params_files=[CONFIG],
                             overrides={"port": 0}))
        port = int(_url(graph, diags).rsplit(":", 1)[1])
        second = graph.start(NodeSpec("ship_gnc_bringup", "live_view_node", name="live_view_2",
                                      params_files=[CONFIG], overrides={"port": port}))
        deadline = time.monotonic() + 60.0
        while second.alive and time.monotonic() < deadline:
            time.sleep(0.05)
        assert second.popen.poll() == 2
        assert re.search(rf"refusing to start: .*port.*cannot serve on 127\.0\.0\.1:{port}", second.output())
        graph.processes.remove(second)  # its early exit is what this test wanted


def test_the_layout_names_only_topics_the_bags_and_the_live_view_carry():
    text = LAYOUT.read_text()
    named = set(re.findall(r'"(/[a-z_]+(?:/[a-z_]+)*)[".]', text))
    served = {t.strip() for t in str(node_defaults("live_view")["topics"]).split(",")} | {"/tf", "/tf_static"}
    recorded = {t.strip() for t in str(node_defaults("recorder")["topics"]).split(",")} | {"/tf", "/tf_static"}
    layout = json.loads(text)
    assert named - {"/move_base_simple/goal", "/clicked_point", "/initialpose"} <= served & recorded
    assert any(panel.get("followTf") == "base_link" for panel in layout["configById"].values())


def test_ship_gnc_run_live_serves_the_run_and_the_run_still_docks(tmp_path):
    """``ship-gnc run --live PORT``: the live view runs in the graph beside the nodes (its
    heartbeat watched like theirs), serves on 127.0.0.1:PORT while the run lasts, and the run
    ends as without it; a client connected during the run gets the latched route."""
    import socket
    import subprocess
    import sys

    with socket.socket() as s:  # a port free a moment ago (loopback only)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ship_gnc = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"
    run = subprocess.Popen([str(ship_gnc), "run", "open_water_step", "--live", str(port),
                            "--out", str(tmp_path / "run"), "--no-report"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    route = []
    deadline = time.monotonic() + 120.0
    while not route and run.poll() is None and time.monotonic() < deadline:
        try:
            with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=2.0) as ws:
                client = Client(ws)
                while "/guidance/route" not in client.channels and time.monotonic() < deadline:
                    client.pump(0.1)
                client.subscribe("/guidance/route")
                while not client.received.get("/guidance/route") and time.monotonic() < deadline:
                    client.pump(0.1)
                route = client.received.get("/guidance/route", [])
        except (OSError, TimeoutError):
            time.sleep(0.1)  # not serving yet
    out = run.communicate(timeout=600)[0]
    assert run.returncode == 0 and "outcome: docked" in out, out[-3000:]
    assert f"live view: ws://127.0.0.1:{port}" in out
    from nav_msgs.msg import Path as PathMsg

    assert route
    berth = deserialize_message(route[0][1], PathMsg).poses[-1].pose.position  # the route ends at the berth
    assert (berth.x, berth.y) == (50.0, 50.0)  # config/scenarios/open_water_step.yaml (east, north)
    assert f"live view on ws://127.0.0.1:{port}" in (tmp_path / "run" / "logs" / "live_view.log").read_text()


def test_serve_from_python_serves_on_loopback_and_stops_on_ctrl_c(leased_domain):
    import os
    import select
    import signal
    import subprocess
    import sys

    code = f"from ship_gnc_bringup.live_view import serve; raise SystemExit(serve({leased_domain}, port=0))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    try:
        lines = []
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and proc.poll() is None:
            if not select.select([proc.stdout], [], [], 0.5)[0]:
                continue  # nothing printed yet: the deadline bounds the wait, not a blocking read
            line = proc.stdout.readline()
            lines.append(line)
            if "live view on ws://127.0.0.1:" in line:
                break
        assert any("live view on ws://127.0.0.1:" in line for line in lines), "".join(lines)
    finally:
        proc.send_signal(signal.SIGINT)
        rest = proc.communicate(timeout=30)[0]
    assert proc.returncode == 0 and "Traceback" not in rest, rest
