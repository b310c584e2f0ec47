"""Seeded fuzzing of every subscription of a running graph, with what it must never do counted.

For each input topic of the graph's nodes (found by discovery, so a subscription that lands
later is fuzzed without a change here), :class:`FuzzCampaign` publishes ``count`` random
messages at ``rate_hz``, stamped around the graph's current sim time and at its edges
(NaN, inf, 1e308, huge and negative stamps, stamps 1000 s ahead, nanoseconds out of range,
wrong and empty frames, wrong array sizes), then counts, over every output of every node:

* crashes: node processes that exited;
* non-finite outputs: messages with a NaN or infinite number (diagnostic values included);
* stalls: no thrust command answering one of the plant's real steps within
  ``flow_timeout_s`` of wall time after the case ended;
* thrust outside the vessel's limits (commanded, and the plant's actual thrust);
* missions ended: guidance's mission state turned ``aborted`` (no fuzzed message may end
  the mission: one foreign thrust need had aborted it).

The fuzzer's own messages are told apart from the nodes' by their content (the observer
drops messages whose fields equal one that was sent on that topic; bytes would not do: CDR
padding is not deterministic).  The message generators are plain
functions of a ``random.Random``; nothing here decides pass or fail, the callers assert.
"""

from __future__ import annotations

import contextlib
import math
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ship_gnc_common.topics import GUIDANCE_MISSION_STATE
from ship_guidance.guidance_step import ABORTED

NS = 1_000_000_000
INT32_MAX = 2**31 - 1
UINT32_MAX = 2**32 - 1
IGNORED_TOPICS = frozenset({"/clock", "/rosout", "/parameter_events"})  # the clock is not an input to fuzz
COMMAND_TOPIC = "/ship/thrust_cmd"
TRUTH_TOPIC = "/ship/ground_truth"
THRUST_TOPIC = "/ship/thrust"
MISSION_TOPIC = f"/{GUIDANCE_MISSION_STATE}"
# an abort: calm South Harbour never aborts on its own; "docked" is not counted, because a
# campaign slowed by a loaded machine (16 min suite) sailed the whole mission and really docked
MISSION_ENDS = (ABORTED,)
FRAMES = ("map", "base_link")
# a thrust beyond its bound by less than this share is the QP solver's tolerance, not a violation
THRUST_TOLERANCE = 1e-4
DISCOVERY_SETTLE_S = 1.0  # wall s of discovery kept after every node showed a subscription


# --- random values -------------------------------------------------------------------------------
def wild_float(rng: random.Random, typical: float = 100.0) -> float:
    """A number from the edges as often as from the middle: NaN, +-inf, +-1e308, huge, tiny,
    zero, or an ordinary value of about ``typical``."""
    pick = rng.random()
    if pick < 0.10:
        return math.nan
    if pick < 0.18:
        return rng.choice((math.inf, -math.inf))
    if pick < 0.26:
        return rng.choice((1e308, -1e308, 1.7976931348623157e308))
    if pick < 0.34:
        return rng.choice((-1.0, 1.0)) * 10.0 ** rng.uniform(9, 300)
    if pick < 0.38:
        return rng.choice((5e-324, -1e-308, 1e-300))
    if pick < 0.44:
        return 0.0
    return rng.gauss(0.0, typical)


class Fields:
    """Draws one message's numbers: each is wild (:func:`wild_float`) with the message's own
    probability (none, one in twenty, a third, or all), else an ordinary value.  Messages that
    are valid but for one field or their stamp are what reach a node's state; all-wild ones
    test the rejections."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.p_wild = rng.choice((0.0, 0.05, 0.3, 1.0))

    def num(self, typical: float) -> float:
        if self.rng.random() < self.p_wild:
            return wild_float(self.rng, typical)
        return self.rng.gauss(0.0, typical)

    def random(self) -> float:
        return self.rng.random()


def wild_stamp(rng: random.Random, now_ns: int, step_ns: int) -> tuple[int, int]:
    """(sec, nanosec) for a header: the current step, its neighbours, 1000 s ahead, the far
    future, zero, negative, the past, or nanoseconds beyond one second."""
    pick = rng.random()
    if pick < 0.20:
        t = now_ns
    elif pick < 0.30:
        t = now_ns + rng.choice((-1, 1, 2)) * step_ns
    elif pick < 0.42:
        t = now_ns + 1000 * NS
    elif pick < 0.50:
        return INT32_MAX, rng.choice((0, 999_999_999))
    elif pick < 0.58:
        return -rng.randint(1, 2**31), rng.randint(0, 999_999_999)
    elif pick < 0.64:
        return 0, 0
    elif pick < 0.72:
        t = max(now_ns - rng.randint(1, 10**6) * NS // 10, 0)
    elif pick < 0.80:
        t = now_ns + rng.randint(1, 10 * NS)
    elif pick < 0.86:
        return max(now_ns // NS, 0), rng.randint(NS, UINT32_MAX)  # nanosec out of range
    else:
        t = max(now_ns + rng.randint(-100, 100) * NS, 0)
    sec, nanosec = divmod(max(t, 0), NS)
    return min(sec, INT32_MAX), nanosec


def wild_frame(rng: random.Random, expected: str) -> str:
    """The right frame most of the time, else another one, an empty or a garbage name."""
    pick = rng.random()
    if pick < 0.6:
        return expected
    if pick < 0.75:
        return next(f for f in FRAMES + ("odom",) if f != expected)
    if pick < 0.85:
        return ""
    return "".join(rng.choice("abc/_ \u00e9\x00") for _ in range(rng.randint(1, 40)))


def _header(msg: Any, rng: random.Random, now_ns: int, step_ns: int, frame: str) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = wild_stamp(rng, now_ns, step_ns)
    msg.header.frame_id = wild_frame(rng, frame)


def _vector(vec: Any, f: Fields, typical: float, planar: bool = False) -> None:
    vec.x, vec.y = f.num(typical), f.num(typical)
    vec.z = f.num(typical) if not planar or f.random() < 0.2 else 0.0


def _pose(pose: Any, f: Fields) -> None:
    _vector(pose.position, f, 2000.0, planar=True)
    q = pose.orientation
    if f.random() < 0.6:  # a proper rotation about z
        yaw = f.rng.uniform(-math.pi, math.pi)
        q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)
    else:
        q.x, q.y, q.z, q.w = (wild_float(f.rng, 1.0) for _ in range(4))


def pose_stamped(rng: random.Random, now_ns: int, step_ns: int) -> Any:
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    _header(msg, rng, now_ns, step_ns, "map")
    _pose(msg.pose, Fields(rng))
    return msg


def twist_stamped(rng: random.Random, now_ns: int, step_ns: int) -> Any:
    from geometry_msgs.msg import TwistStamped

    msg = TwistStamped()
    _header(msg, rng, now_ns, step_ns, "base_link")
    f = Fields(rng)
    _vector(msg.twist.linear, f, 3.0, planar=True)
    msg.twist.angular.x, msg.twist.angular.y = (f.num(0.05) if f.random() < 0.2 else 0.0 for _ in range(2))
    msg.twist.angular.z = f.num(0.05)
    return msg


def wrench_stamped(rng: random.Random, now_ns: int, step_ns: int) -> Any:
    from geometry_msgs.msg import WrenchStamped

    msg = WrenchStamped()
    _header(msg, rng, now_ns, step_ns, "base_link")
    f = Fields(rng)
    _vector(msg.wrench.force, f, 2e6, planar=True)
    msg.wrench.torque.x, msg.wrench.torque.y = (f.num(2e8) if f.random() < 0.2 else 0.0 for _ in range(2))
    msg.wrench.torque.z = f.num(2e8)
    return msg


def polygon_stamped(rng: random.Random, now_ns: int, step_ns: int) -> Any:
    from geometry_msgs.msg import Point32, PolygonStamped

    msg = PolygonStamped()
    _header(msg, rng, now_ns, step_ns, "map")
    f = Fields(rng)
    points = []
    for _ in range(rng.choice((0, 1, 2, 3, 4, 6, 12, 200))):
        points.append(Point32(x=_float32(f.num(2000.0)), y=_float32(f.num(2000.0)), z=0.0))
    msg.polygon.points = points
    return msg


def path(rng: random.Random, now_ns: int, step_ns: int) -> Any:
    """nav_msgs/Path: a wild header and 0 to 120 poses, each with its own wild stamp and frame."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    msg = Path()
    _header(msg, rng, now_ns, step_ns, "map")
    f = Fields(rng)
    poses = []
    for _ in range(rng.choice((0, 1, 2, 3, 5, 20, 120))):
        pose = PoseStamped()
        _header(pose, rng, now_ns, step_ns, "map")
        _pose(pose.pose, f)
        poses.append(pose)
    msg.poses = poses
    return msg


def _float32(value: float) -> float:
    """``value`` as a float32 field accepts it (finite values beyond its range become inf)."""
    if math.isfinite(value) and abs(value) > 3.4e38:
        return math.copysign(math.inf, value)
    return value


def nav_state_array(rng: random.Random, now_ns: int, step_ns: int) -> Any:
    """``navigation/state`` (Float64MultiArray): the right labels most of the time, wild
    values, stamps as the layout's two trailing numbers (also 1e308 and NaN)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from ship_gnc_common.nav_state import LABELS

    msg = Float64MultiArray()
    pick = rng.random()
    size = len(LABELS) if pick < 0.8 else rng.choice((0, 1, len(LABELS) - 1, len(LABELS) + 1, 100))
    labels = list(LABELS) if size == len(LABELS) and rng.random() < 0.9 else [f"x{i}" for i in range(size)]
    if rng.random() < 0.95:
        msg.layout.dim = [MultiArrayDimension(label=label, size=1, stride=1) for label in labels]
    f = Fields(rng)
    data = [f.num(100.0) for _ in range(size)]
    if size == len(LABELS):
        sec, nanosec = wild_stamp(rng, now_ns, step_ns)
        data[-2:] = [float(sec), float(nanosec)]
        if rng.random() < 0.15:
            data[-2] = rng.choice((1e308, math.nan, math.inf, -1.0, 1e19, 2.0**63))
    msg.data = data
    return msg


def speed_limit(rng: random.Random, now_ns: int, step_ns: int) -> Any:
    return twist_stamped(rng, now_ns, step_ns)


GENERATORS: dict[str, Callable[[random.Random, int, int], Any]] = {
    "geometry_msgs/msg/PoseStamped": pose_stamped,
    "geometry_msgs/msg/TwistStamped": twist_stamped,
    "geometry_msgs/msg/WrenchStamped": wrench_stamped,
    "geometry_msgs/msg/PolygonStamped": polygon_stamped,
    "std_msgs/msg/Float64MultiArray": nav_state_array,
    "nav_msgs/msg/Path": path,
}


# --- checks on what the nodes publish --------------------------------------------------------------
def non_finite_fields(msg: Any, prefix: str = "") -> list[str]:
    """Names of the fields of ``msg`` (recursively) holding NaN or inf; diagnostic key/value
    strings that read as a non-finite number count too."""
    found: list[str] = []
    if hasattr(msg, "get_fields_and_field_types"):
        if hasattr(msg, "key") and hasattr(msg, "value") and isinstance(msg.value, str):
            if _non_finite_text(msg.value):
                found.append(f"{prefix}{msg.key}")
            return found
        for name in msg.get_fields_and_field_types():
            found += non_finite_fields(getattr(msg, name), f"{prefix}{name}.")
        return found
    if isinstance(msg, float):
        return [] if math.isfinite(msg) else [prefix.rstrip(".")]
    if isinstance(msg, (list, tuple)):
        for i, item in enumerate(msg):
            found += non_finite_fields(item, f"{prefix}{i}.")
        return found
    if hasattr(msg, "typecode") or isinstance(msg, np.ndarray):  # array.array / numpy fields
        values = np.asarray(msg)
        if values.dtype.kind == "f" and not np.all(np.isfinite(values)):
            return [prefix.rstrip(".")]
    return found


def _non_finite_text(text: str) -> bool:
    try:
        return not math.isfinite(float(text))
    except ValueError:
        return False


def thrust_excess(msg: Any, limits: tuple[np.ndarray, np.ndarray]) -> float:
    """How far a WrenchStamped's thrust (surge, sway, yaw in FRD, via the one conversion)
    leaves the vessel's [min, max] force, as a share of the larger bound (0 within limits;
    inf for a non-finite value)."""
    from ship_gnc_common.ros_conversions import wrench_from_msg

    tau = wrench_from_msg(msg)
    if not np.all(np.isfinite(tau)):
        return math.inf
    lo, hi = limits
    scale = np.maximum(np.abs(lo), np.abs(hi))
    return float(max(np.max(np.maximum(tau - hi, lo - tau) / scale), 0.0))


# --- the campaign --------------------------------------------------------------------------------
@dataclass
class CaseResult:
    """One topic's case: ``sent`` messages, then what the graph did."""

    topic: str
    sent: int
    wall_s: float
    crashed: list[str] = field(default_factory=list)
    non_finite: dict[str, int] = field(default_factory=dict)  # output topic -> messages
    non_finite_example: str = ""
    stalled: bool = False
    flow_s: float = math.nan  # wall s from the case's end to the next command answering a real step
    thrust_commanded: int = 0  # thrust commands (the MPC's) outside the vessel's limits
    thrust_actual: int = 0  # the plant's actual thrust outside them
    thrust_example: str = ""
    mission_ended: str = ""  # the mission state an ending (aborted, docked) came with during the case

    def line(self) -> str:
        """One line of counts for the printed table."""
        nf = sum(self.non_finite.values())
        where = f" {dict(self.non_finite)} e.g. {self.non_finite_example}" if nf else ""
        return (f"{self.topic:<22} sent {self.sent:5d} in {self.wall_s:5.2f} s: crashes {len(self.crashed)}"
                f"{' ' + str(self.crashed) if self.crashed else ''}, non-finite outputs {nf}{where}, "
                f"stalls {int(self.stalled)} (next command {self.flow_s:.2f} s after"
                f"{', never within the recovery wait' if math.isnan(self.flow_s) else ''}), "
                f"thrust outside limits: actual {self.thrust_actual}, commanded {self.thrust_commanded}"
                + (f" e.g. {self.thrust_example}" if self.thrust_actual + self.thrust_commanded else "")
                + (f", MISSION ENDED: {self.mission_ended}" if self.mission_ended else ""))


class Observer:
    """Raw subscriptions to every topic the graph's nodes publish, spun on its own thread."""

    def __init__(self, domain_id: int, limits: tuple[np.ndarray, np.ndarray]) -> None:
        from ship_gnc_bringup.harness import Probe

        self.probe = Probe(domain_id, name="fuzz_observer")
        self.limits = limits
        self.lock = threading.Lock()
        self.echoes: dict[str, set[str]] = {}  # topic -> repr of each message the fuzzer sent
        self.subscribed: dict[str, str] = {}
        self.non_finite: dict[str, int] = {}
        self.non_finite_example = ""
        self.thrust_violations: dict[str, int] = {}  # topic -> messages outside the limits
        self.max_excess: dict[str, float] = {}
        self.thrust_example = ""
        self.mission_ends: list[str] = []  # guidance's mission states that ended the mission
        self.commands: list[tuple[float, int]] = []  # (wall arrival, stamp ns) of real commands
        self.truth: list[tuple[float, int]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def subscribe(self, topic: str, type_name: str) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from ship_gnc_bag.recorder_node import message_class

        if topic in self.subscribed:
            return
        cls = message_class(type_name)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        with self.lock:
            self.probe.node.create_subscription(cls, topic, lambda data, t=topic, c=cls: self._on(t, c, data),
                                                qos, raw=True)
            self.subscribed[topic] = type_name

    def _spin(self) -> None:
        while not self._stop.is_set():
            with self.lock, contextlib.suppress(Exception):  # shutdown races
                self.probe.spin_once(0.01)

    def _on(self, topic: str, cls: type, data: bytes) -> None:
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(data, cls)
        echoes = self.echoes.get(topic)
        if echoes and repr(msg) in echoes:
            return
        now = time.monotonic()
        bad = non_finite_fields(msg)
        if bad:
            self.non_finite[topic] = self.non_finite.get(topic, 0) + 1
            self.non_finite_example = self.non_finite_example or f"{topic}: {', '.join(bad[:3])}"
        if topic in (COMMAND_TOPIC, THRUST_TOPIC):
            excess = thrust_excess(msg, self.limits)
            self.max_excess[topic] = max(self.max_excess.get(topic, 0.0), excess)
            if excess > THRUST_TOLERANCE:
                self.thrust_violations[topic] = self.thrust_violations.get(topic, 0) + 1
                if not self.thrust_example:
                    w = msg.wrench
                    self.thrust_example = (f"{topic} at t = {msg.header.stamp.sec} s: {excess:.2%} over, "
                                           f"[{w.force.x:.4g}, {w.force.y:.4g}, {w.torque.z:.4g}]")
        if topic == MISSION_TOPIC:
            self.mission_ends += [f"{st.message} ({', '.join(f'{kv.key}={kv.value}' for kv in st.values)})"[:300]
                                  for st in msg.status if st.message in MISSION_ENDS]
        stamp = getattr(getattr(msg, "header", None), "stamp", None)
        if stamp is not None and topic == COMMAND_TOPIC:
            self.commands.append((now, stamp.sec * NS + stamp.nanosec))
        elif stamp is not None and topic == TRUTH_TOPIC:
            self.truth.append((now, stamp.sec * NS + stamp.nanosec))

    def now_ns(self) -> int:
        """The graph's sim time: the newest ground truth's stamp."""
        return self.truth[-1][1] if self.truth else 0

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.probe.shutdown()


@dataclass
class FuzzCampaign:
    """Fuzz each input topic of ``graph`` in turn (see the module docstring)."""

    graph: Any
    limits: tuple[np.ndarray, np.ndarray]  # the vessel's thrust (min, max), FRD: N, N, N m
    seed: int = 0
    count: int = 2000
    rate_hz: float = 1000.0
    flow_timeout_s: float = 3.0
    step_ns: int = 10 * NS
    recovery_timeout_s: float = 20.0  # how long a stalled graph is watched for commands to return
    only: frozenset[str] | None = None  # fuzz just these input topics (default: every one)
    results: list[CaseResult] = field(default_factory=list)
    not_fuzzed: dict[str, str] = field(default_factory=dict)  # input topic -> type without a generator
    max_excess: dict[str, float] = field(default_factory=dict)  # thrust topic -> largest share over the bound

    def graph_topics(self) -> tuple[dict[str, str], dict[str, str]]:
        """({input topic: type}, {output topic: type}) of the graph's nodes, from discovery."""
        node = self.graph.probe.node
        own = {p.spec.label for p in self.graph.processes}
        inputs, outputs = {}, {}
        for topic, types in node.get_topic_names_and_types():
            if topic in IGNORED_TOPICS or len(types) != 1:
                continue
            if any(i.node_name in own for i in node.get_subscriptions_info_by_topic(topic)):
                inputs[topic] = types[0]
            if any(i.node_name in own for i in node.get_publishers_info_by_topic(topic)):
                outputs[topic] = types[0]
        return inputs, outputs

    def nodes_with_inputs(self, inputs: dict[str, str]) -> set[str]:
        """The graph's nodes that subscribe to at least one of ``inputs``."""
        node = self.graph.probe.node
        return {i.node_name for t in inputs for i in node.get_subscriptions_info_by_topic(t)}

    def run(self) -> list[CaseResult]:
        """Every input topic once; the results (also kept in ``results``)."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.serialization import serialize_message

        observer = Observer(self.graph.domain_id, self.limits)
        publisher_probe = None
        try:
            observer.subscribe(COMMAND_TOPIC, "geometry_msgs/msg/WrenchStamped")
            observer.subscribe(TRUTH_TOPIC, "nav_msgs/msg/Odometry")
            self._wait(lambda: bool(observer.commands) and bool(observer.truth), 60.0, "commands before fuzzing")
            # the loop runs: every node's subscriptions exist; wait until discovery shows them all
            found: dict[str, tuple[dict[str, str], dict[str, str]]] = {}

            def every_node_seen() -> bool:
                found["topics"] = self.graph_topics()
                return self.nodes_with_inputs(found["topics"][0]) >= {p.spec.label for p in self.graph.processes}
            self._wait(every_node_seen, 30.0, "every node's subscriptions in discovery")
            # endpoints of one node are announced one by one: keep the union over a second more
            inputs, outputs = found["topics"]
            settle = time.monotonic() + DISCOVERY_SETTLE_S
            while time.monotonic() < settle:
                more_inputs, more_outputs = self.graph_topics()
                inputs, outputs = {**inputs, **more_inputs}, {**outputs, **more_outputs}
                time.sleep(0.05)
            for topic, type_name in sorted({**outputs, **inputs}.items()):
                observer.subscribe(topic, type_name)
            from ship_gnc_bringup.harness import Probe

            publisher_probe = Probe(self.graph.domain_id, name="fuzz_publisher")
            for topic, type_name in sorted(inputs.items()):
                if self.only is not None and topic not in self.only:
                    continue
                generator = GENERATORS.get(type_name)
                if generator is None:
                    self.not_fuzzed[topic] = type_name
                    continue
                from ship_gnc_bag.recorder_node import message_class

                # a latched input (transient local, e.g. guidance/route) matches only a publisher
                # offering transient local; one offering it matches volatile subscribers too
                latched = any(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                              for i in self.graph.probe.node.get_subscriptions_info_by_topic(topic))
                qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
                pub = publisher_probe.node.create_publisher(message_class(type_name), topic, qos)
                self._wait(lambda p=pub: p.get_subscription_count() >= 1, 30.0, f"subscribers of {topic}")
                self.results.append(self._case(topic, generator, pub, observer, serialize_message))
        finally:
            if publisher_probe is not None:
                publisher_probe.shutdown()
            observer.close()
            self.max_excess = dict(observer.max_excess)
        return self.results

    def _case(self, topic: str, generator: Callable, pub: Any, observer: Observer, serialize: Callable) -> CaseResult:
        from rclpy.serialization import deserialize_message as deserialize

        rng = random.Random(f"{self.seed}:{topic}")
        echoes = observer.echoes.setdefault(topic, set())
        cls = type(generator(random.Random(0), 0, self.step_ns))
        before_nf = dict(observer.non_finite)
        before_thrust = dict(observer.thrust_violations)
        before_ends = len(observer.mission_ends)
        observer.non_finite_example = ""
        observer.thrust_example = ""
        period = 1.0 / self.rate_hz
        start = time.monotonic()
        for k in range(self.count):
            msg = generator(rng, observer.now_ns(), self.step_ns)
            echoes.add(repr(deserialize(serialize(msg), cls)))  # as a subscriber reads it
            pub.publish(msg)
            delay = start + (k + 1) * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        end = time.monotonic()
        result = CaseResult(topic, self.count, end - start)
        # flow: a command answering a real step (ground truth) that the plant published after the
        # case; a stall is waited out up to ``recovery_timeout_s`` to tell a slow one from one for good
        deadline = end + max(self.recovery_timeout_s, self.flow_timeout_s)
        while time.monotonic() < deadline:
            later = [s for t, s in observer.truth if t > end]
            if later and any(t > end and s >= later[0] for t, s in observer.commands):
                first = next(t for t, s in observer.commands if t > end and s >= later[0])
                result.flow_s = first - end
                break
            time.sleep(0.01)
        result.stalled = not result.flow_s <= self.flow_timeout_s
        result.crashed = [f"{p.spec.label} (exit {p.popen.poll()})" for p in self.graph.processes
                          if p.popen.poll() is not None]
        result.non_finite = {t: n - before_nf.get(t, 0) for t, n in observer.non_finite.items()
                             if n > before_nf.get(t, 0)}
        result.non_finite_example = observer.non_finite_example
        after = observer.thrust_violations
        result.thrust_commanded = after.get(COMMAND_TOPIC, 0) - before_thrust.get(COMMAND_TOPIC, 0)
        result.thrust_actual = after.get(THRUST_TOPIC, 0) - before_thrust.get(THRUST_TOPIC, 0)
        result.thrust_example = observer.thrust_example
        result.mission_ended = "; ".join(observer.mission_ends[before_ends:])
        return result

    @staticmethod
    def _wait(condition: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout_s} s waiting for {what}")
            time.sleep(0.02)

    def totals(self) -> dict[str, int]:
        """Counts over all cases: crashes, non-finite outputs, stalls, thrust outside limits
        (the plant's actual thrust, and the commands)."""
        return {"messages": sum(r.sent for r in self.results),
                "crashes": len({c for r in self.results for c in r.crashed}),
                "non_finite_outputs": sum(sum(r.non_finite.values()) for r in self.results),
                "stalls": sum(r.stalled for r in self.results),
                "thrust_actual_outside_limits": sum(r.thrust_actual for r in self.results),
                "thrust_commanded_outside_limits": sum(r.thrust_commanded for r in self.results),
                "missions_ended": sum(bool(r.mission_ended) for r in self.results)}


def start_fuzz_graph(graph: Any, scenario: str = "south_harbour", realtime_factor: float | None = None,
                     overrides: dict[str, dict[str, Any]] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Start plant, guidance, navigation and MPC for ``scenario`` on ``graph`` as ``ship-gnc run``
    configures them (no recorder), plus ``overrides`` per node name; the vessel's thrust limits
    (min, max), FRD."""
    from ship_gnc_bringup.harness import NodeSpec
    from ship_gnc_common.stack_config import default_stack_file
    from ship_gnc_run.stack import stack_parameters

    overrides_by_node = overrides
    stack = stack_parameters(scenario, realtime=realtime_factor is not None)
    params = [default_stack_file()]
    plant = dict(stack.plant_overrides)
    if realtime_factor is not None:
        plant.update({"clock_mode": "realtime", "real_time_factor": float(realtime_factor)})
    for package, exe, name, overrides in (("ship_plant", "plant_node", "plant", plant),
                                          ("ship_guidance", "guidance_node", "guidance", stack.guidance_overrides),
                                          ("ship_navigation", "navigation_node", "navigation",
                                           stack.navigation_overrides),
                                          ("ship_mpc", "mpc_node", "mpc", stack.mpc_overrides)):
        extra = (overrides_by_node or {}).get(name, {})
        graph.start(NodeSpec(package, exe, name=name, params_files=params, overrides={**overrides, **extra}))
    thrusters = stack.mission.vessel.thrusters
    return np.asarray(thrusters.min_force, dtype=float), np.asarray(thrusters.max_force, dtype=float)
