"""Multi-process harness: run ship-gnc nodes as separate processes on a private ROS domain.

Each node starts exactly as ``ros2 run <pkg> <exe>`` would start it: the executable
``<prefix>/lib/<pkg>/<exe>`` found through the ament index, with ``--ros-args``.  Every
graph gets its own ``ROS_DOMAIN_ID`` (leased with a file lock, so parallel runs on one
machine never share one) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so no DDS
traffic leaves loopback.  Waits are on conditions with deadlines, never fixed sleeps.

Usable from pytest and from scripts::

    with Graph() as graph:
        plant = graph.start(NodeSpec("ship_plant", "plant_node", params_files=[cfg]))
        pose = graph.wait_for_message("/ship/pose", PoseStamped, timeout_s=10)
    print(graph.stop_report)
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ship_gnc_common.executables import NotInstalled, default_ament_prefix_path, executable_path
from ship_gnc_common.realtime import checked_cores, pin_process

DISCOVERY_RANGE = "LOCALHOST"
RESEND_PERIOD_S = 0.5  # publish_until: wall seconds between resends of an unanswered input
# ROS 2 advises domain ids 0-101 (on Linux, higher ones can collide with the ephemeral ports);
# 0 is every ROS install's default, 42 the Makefile's and 77 .ci/run's default for anything
# outside the harness: leased graphs never join those
RESERVED_DOMAINS = frozenset({0, 42, 77})
DOMAIN_RANGE = tuple(d for d in range(0, 102) if d not in RESERVED_DOMAINS)
LOCK_DIR = Path(tempfile.gettempdir()) / "ship_gnc_domains"
# set to a domain id to put a graph on that domain even if another graph holds it (e.g. to
# watch it with ros2cli, or to test that two graphs on one domain notice each other)
FORCE_DOMAIN_ENV = "SHIP_GNC_FORCE_DOMAIN_ID"


class HarnessError(RuntimeError):
    """The harness could not do what was asked (missing executable, timeout, ...)."""


def describe_exit(label: str, code: int) -> str:
    """``'mpc' exited early with code -9 (SIGKILL)``: one wording for every place that sees a
    node die (the run monitor and the harness's own wait may race to see it first)."""
    text = f"'{label}' exited early with code {code}"
    if code < 0:
        with contextlib.suppress(ValueError):
            text += f" ({signal.Signals(-code).name})"
    return text


class NodeDied(HarnessError):
    """A node process exited while the graph was expected to run.

    ``description`` is the one-line cause (:func:`describe_exit`); ``tail`` the node's last
    output lines, which ``str()`` appends.
    """

    def __init__(self, label: str, code: int, tail: str = "") -> None:
        self.label, self.code, self.tail = label, code, tail
        self.description = describe_exit(label, code)
        super().__init__(f"node {self.description}:\n{tail}")


@dataclass(frozen=True)
class NodeSpec:
    """How to start one node, as ``ros2 run`` arguments."""

    package: str
    executable: str
    name: str | None = None  # node name remap (__node:=name); also the process label
    params_files: tuple[Path, ...] | list[Path] = ()
    overrides: dict[str, Any] = field(default_factory=dict)  # -p name:=value
    extra_args: tuple[str, ...] = ()
    cpu_affinity: tuple[int, ...] = ()  # cores the process may run on (like `taskset -c`); () = any

    @property
    def label(self) -> str:
        """Name used in reports: the node name, else the executable."""
        return self.name or self.executable


def format_override(value: Any) -> str:
    """A parameter value as ``-p name:=value`` text (YAML flow syntax)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_override(v) for v in value) + "]"
    return str(value)


def ros_args(spec: NodeSpec) -> list[str]:
    """The ``--ros-args`` part of the command line for ``spec``."""
    args = ["--ros-args"]
    if spec.name:
        args += ["-r", f"__node:={spec.name}"]
    for path in spec.params_files:
        args += ["--params-file", str(path)]
    for name, value in spec.overrides.items():
        args += ["-p", f"{name}:={format_override(value)}"]
    return [*spec.extra_args, *args]


def poll_until(condition: Callable[[], bool], timeout_s: float, what: str, period_s: float = 0.02) -> None:
    """Wait for ``condition()`` outside a graph (a file, a process), failing at the deadline."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise HarnessError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(period_s)


class DomainLease:
    """Exclusive use of one ROS domain id on this machine.

    Two claims, both held until :meth:`release`: a file lock in :data:`LOCK_DIR` (other
    ship-gnc graphs) and domain_coordinator's scheme (the package ROS 2's own test tools use:
    a TCP port ``PORT_BASE + id`` bound, never listened on, no traffic), so a ROS test run
    under launch_testing or ament's isolation on this machine does not pick the same id.

    ``shared=True`` (a forced domain) never fails: it takes the lock shared where it can, so
    automatic leases do not pick the id while a forced graph uses it, and joins the domain
    anyway where someone holds it exclusively (a test that leased it to share it on purpose,
    or another graph, which the run's interference check then names).
    """

    def __init__(self, domain_id: int | None = None, shared: bool = False) -> None:
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        mode = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
        candidates = [domain_id] if domain_id is not None else random.sample(DOMAIN_RANGE, len(DOMAIN_RANGE))
        self._handle = None
        self._coordinator = contextlib.ExitStack()
        for candidate in candidates:
            handle = open(LOCK_DIR / f"{candidate}.lock", "w")  # noqa: SIM115 - held until release
            try:
                fcntl.flock(handle, mode | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                if shared:
                    self.domain_id = candidate
                    return
                continue
            if not shared and domain_id is None and not self._claim_port(candidate):
                handle.close()  # a ROS test elsewhere on this machine uses it
                continue
            self.domain_id, self._handle = candidate, handle
            return
        raise HarnessError(f"no free ROS domain id among {candidates[:5]}...")

    def _claim_port(self, candidate: int) -> bool:
        """Hold domain_coordinator's port for ``candidate`` (False: someone holds it)."""
        from domain_coordinator import domain_id as coordinated_domain

        class Taken(Exception):
            """The one candidate offered was refused."""

        offered = []

        def selector() -> int:  # offers ``candidate`` once; a second call means it was taken
            if offered:
                raise Taken
            offered.append(candidate)
            return candidate

        try:
            self._coordinator.enter_context(coordinated_domain(selector))
        except Taken:
            return False
        return True

    def release(self) -> None:
        """Give the domain id back."""
        self._coordinator.close()
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None


@dataclass
class ManagedProcess:
    """One running node process and its combined stdout/stderr log."""

    spec: NodeSpec
    popen: subprocess.Popen
    log_path: Path
    returncode: int | None = None
    stop_signal: str | None = None  # the signal that finally stopped it

    @property
    def alive(self) -> bool:
        """True while the process runs."""
        return self.popen.poll() is None

    def output(self) -> str:
        """Everything the process printed so far."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""


@dataclass(frozen=True)
class StopTimeouts:
    """Seconds to wait after SIGINT, then after SIGTERM, before SIGKILL."""

    sigint_s: float = 10.0
    sigterm_s: float = 5.0
    sigkill_s: float = 5.0


class Graph:
    """A set of node processes on one private domain, plus an in-process probe node."""

    def __init__(self, log_dir: str | Path | None = None, domain_id: int | None = None,
                 env: dict[str, str] | None = None) -> None:
        forced = os.environ.get(FORCE_DOMAIN_ENV, "").strip()
        if domain_id is None and forced:
            if not forced.isdigit() or int(forced) > 232:
                raise HarnessError(f"{FORCE_DOMAIN_ENV}={forced!r}: a ROS domain id is an integer 0..232")
            self._lease = DomainLease(int(forced), shared=True)
        else:
            self._lease = DomainLease(domain_id)
        self.domain_id = self._lease.domain_id
        # an id chosen by the user (or forced) may carry other ROS traffic; a leased one is this
        # machine's ship-gnc graphs' own, one graph at a time
        self.domain_chosen = domain_id is not None or bool(forced)
        self.log_dir = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix="ship_gnc_graph_"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = {**os.environ, **(env or {}), "ROS_DOMAIN_ID": str(self.domain_id),
                    "ROS_AUTOMATIC_DISCOVERY_RANGE": DISCOVERY_RANGE, "PYTHONUNBUFFERED": "1",
                    "AMENT_PREFIX_PATH": default_ament_prefix_path()}
        self.env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; the range above rules
        self.processes: list[ManagedProcess] = []
        self.stop_report: dict[str, tuple[int | None, str | None]] = {}
        self._probe: Probe | None = None
        # called on every wait_until iteration before the liveness check, and again when that
        # check finds a death; raises to end the wait (ship-gnc run installs a RunMonitor's check)
        self.watch: Callable[[], None] | None = None
        self._closers: list[Callable[[], None]] = []

    # --- processes ------------------------------------------------------------------------
    def start(self, spec: NodeSpec) -> ManagedProcess:
        """Start ``spec`` as its own process, output to ``<log_dir>/<label>.log``."""
        try:
            exe = executable_path(spec.package, spec.executable)
        except NotInstalled as exc:
            raise HarnessError(str(exc)) from None
        return self._spawn(spec, [str(exe), *ros_args(spec)])

    def start_command(self, label: str, argv: list[str]) -> ManagedProcess:
        """Start any other program in the graph's environment (a tool, a foreign node)."""
        return self._spawn(NodeSpec(package="", executable=label), argv)

    def _spawn(self, spec: NodeSpec, argv: list[str]) -> ManagedProcess:
        if spec.cpu_affinity:
            try:
                checked_cores(spec.cpu_affinity)  # refuse before anything starts
            except ValueError as exc:
                raise HarnessError(f"{spec.label}: {exc}") from None
        log_path = self.log_dir / f"{spec.label}.log"
        with open(log_path, "w") as log:
            popen = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=self.env, start_new_session=True)
        proc = ManagedProcess(spec, popen, log_path)
        self.processes.append(proc)
        if spec.cpu_affinity:
            try:
                pin_process(popen.pid, spec.cpu_affinity)
            except ValueError as exc:  # e.g. a cpuset without those cores; close() stops the process
                raise HarnessError(f"{spec.label}: {exc}") from None
        return proc

    def check_alive(self) -> None:
        """Raise :class:`NodeDied` naming the first node that exited, with its last output."""
        for proc in self.processes:
            code = proc.popen.poll()
            if code is not None:
                raise NodeDied(proc.spec.label, code, "\n".join(proc.output().splitlines()[-20:]))

    def wait_exit(self, proc: ManagedProcess, timeout_s: float) -> int:
        """Wait for ``proc`` to exit by itself; return its exit code."""
        try:
            proc.returncode = proc.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise HarnessError(f"node '{proc.spec.label}' still runs after {timeout_s} s") from None
        return proc.returncode

    def stop(self, timeouts: StopTimeouts = StopTimeouts(),
             only: set[str] | None = None) -> dict[str, tuple[int | None, str | None]]:
        """Stop every process (or those labelled ``only``): SIGINT, then SIGTERM, then SIGKILL,
        each with a timeout.  Returns and keeps ``{label: (exit code, signal or None)}``.
        """
        steps = [(signal.SIGINT, timeouts.sigint_s), (signal.SIGTERM, timeouts.sigterm_s),
                 (signal.SIGKILL, timeouts.sigkill_s)]
        for sig, wait_s in steps:
            running = [p for p in self.processes if p.popen.poll() is None and (only is None or p.spec.label in only)]
            if not running:
                break
            for proc in running:
                proc.stop_signal = sig.name
                with contextlib.suppress(ProcessLookupError):
                    proc.popen.send_signal(sig)
                    # a process stopped by SIGSTOP only handles the signal once continued
                    os.kill(proc.popen.pid, signal.SIGCONT)
            deadline = time.monotonic() + wait_s
            for proc in running:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.popen.wait(timeout=max(deadline - time.monotonic(), 0.0))
        for proc in self.processes:
            if only is None or proc.spec.label in only:
                proc.returncode = proc.popen.poll()
                self.stop_report[proc.spec.label] = (proc.returncode, proc.stop_signal)
        return self.stop_report

    # --- graph conditions -----------------------------------------------------------------
    @property
    def probe(self) -> Probe:
        """The in-process rclpy node on this graph's domain (created on first use)."""
        if self._probe is None:
            self._probe = Probe(self.domain_id)
        return self._probe

    def wait_until(self, condition: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Spin the probe until ``condition()`` holds; fail naming ``what`` at the deadline.

        Fails at once, with the node's output, if any node process dies meanwhile, and with
        whatever ``self.watch`` raises.  A death is the watch's to name where there is one:
        a process may die between the watch's poll and the liveness check, and the watch,
        asked again, then sees it too and names it its own way (one outcome, however the two
        polls interleave); :class:`NodeDied` only if the watch lets it pass.
        """
        deadline = time.monotonic() + timeout_s
        while not condition():
            if self.watch is not None:
                self.watch()
            try:
                self.check_alive()
            except NodeDied:
                if self.watch is not None:
                    self.watch()
                raise
            if time.monotonic() > deadline:
                raise HarnessError(f"timed out after {timeout_s} s waiting for {what}")
            self.probe.spin_pending(0.02)

    def publish_until(self, publish: Callable[[], None], condition: Callable[[], bool], timeout_s: float,
                      what: str, resend_s: float = RESEND_PERIOD_S) -> None:
        """``publish()``, then again every ``resend_s`` until ``condition()`` (e.g. the node's answer).

        The probe's view of a match (:meth:`wait_for_publishers`) does not say that the node's
        writer has matched the probe's reader: discovery runs on each side separately, and a
        volatile sample sent before the writer's side matched never reaches that reader.  So a
        request/answer check sends its input again, as the lockstep plant re-sends its step;
        the nodes' repeat rule (a stamp already answered gets the same answer, counted once)
        makes that safe.  Resend only inputs the node answers that way, not rejected ones.
        """
        publish()
        due = time.monotonic() + resend_s

        def answered() -> bool:
            nonlocal due
            if condition():
                return True
            if time.monotonic() >= due:
                publish()
                due = time.monotonic() + resend_s
            return False
        self.wait_until(answered, timeout_s, what)

    def wait_for_message(self, topic: str, msg_type: type, timeout_s: float,
                         qos: Any = None) -> Any:
        """The first message on ``topic`` (subscribing now)."""
        return self.wait_for_messages({topic: msg_type}, timeout_s, qos)[topic]

    def wait_for_messages(self, topics: dict[str, type], timeout_s: float, qos: Any = None) -> dict[str, Any]:
        """The first message on each of ``topics`` ({name: type})."""
        recorders = {name: self.probe.record(name, t, qos) for name, t in topics.items()}
        self.wait_until(lambda: all(r.messages for r in recorders.values()), timeout_s,
                        f"first messages on {sorted(n for n, r in recorders.items() if not r.messages)}")
        return {name: r.messages[0] for name, r in recorders.items()}

    def wait_for_publishers(self, topic: str, count: int, timeout_s: float) -> None:
        """Until at least ``count`` publishers of ``topic`` are discovered and every probe
        subscription on it has matched that many (discovery alone does not say the probe's
        reader was matched: a node's first message could still be lost)."""
        node = self.probe.node
        self.wait_until(lambda: node.count_publishers(topic) >= count and all(
            s.get_publisher_count() >= count for s in node.subscriptions if s.topic_name == topic),
            timeout_s, f"{count} publisher(s) on {topic}")

    def wait_for_subscribers(self, topic: str, count: int, timeout_s: float) -> None:
        """Until at least ``count`` subscribers of ``topic`` are discovered and every probe
        publisher on it has matched that many (a message published before its writer matched a
        reader never reaches that reader: a loaded CI run lost a test's first state so)."""
        node = self.probe.node
        self.wait_until(lambda: node.count_subscribers(topic) >= count and all(
            p.get_subscription_count() >= count for p in node.publishers if p.topic_name == topic),
            timeout_s, f"{count} subscriber(s) on {topic}")

    def add_closer(self, closer: Callable[[], None]) -> None:
        """Call ``closer`` when the graph closes, after its processes stopped (e.g. a watcher's probe)."""
        self._closers.append(closer)

    def close(self) -> None:
        """Stop processes that still run, shut the probes down, release the domain id."""
        if any(p.popen.poll() is None for p in self.processes):
            self.stop()
        for closer in self._closers:
            closer()
        self._closers.clear()
        if self._probe is not None:
            self._probe.shutdown()
            self._probe = None
        self._lease.release()

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


PENDING_LIMIT = 1000  # queued messages a wait takes between two checks of its condition


def drain_queued(spin_once: Callable[[float], None], taken: Callable[[], int], limit: int) -> None:
    """Spin (without waiting) until nothing more is taken, at most ``limit`` times.

    ``taken()`` counts the messages handled so far.  One spin that takes nothing does not
    mean the queue is empty: rclpy's executor ends its previous wait's round of ready handles
    on such a spin (every other spin with a zero timeout takes nothing while messages are
    still queued), so draining stops only after two spins in a row took nothing.
    """
    idle = 0
    for _ in range(limit):
        before = taken()
        spin_once(0.0)
        idle = idle + 1 if taken() == before else 0
        if idle >= 2:
            return


class Recorder:
    """Keeps every message of one subscription, in arrival order."""

    def __init__(self) -> None:
        self.messages: list[Any] = []

    def __call__(self, msg: Any) -> None:
        self.messages.append(msg)


class Probe:
    """An rclpy node in its own context on the graph's domain, for waiting and poking."""

    def __init__(self, domain_id: int, name: str = "harness_probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        # Read by the middleware when the context initialises: this process too stays local.
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
        os.environ.pop("ROS_LOCALHOST_ONLY", None)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(f"{name}_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received = 0  # messages taken by this probe's recordings

    def record(self, topic: str, msg_type: type, qos: Any = None,
               on_matched: Callable[[int], None] | None = None) -> Recorder:
        """Subscribe to ``topic`` and keep every message (reliable, keep-all by default).

        Keep-all: the middleware's own threads take and acknowledge what arrives while this
        process's Python thread is busy (a loaded machine, a long check); a keep-last queue
        would keep only its newest messages of such a burst (a lockstep plant does not wait
        for this probe, and ``ship-gnc run``'s hull judge must see every step).
        """
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        recorder = Recorder()
        qos = qos or QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)

        def take(msg: Any) -> None:
            recorder(msg)
            self.received += 1
        events = None
        if on_matched is not None:  # every publisher ever matched, even one gone before a scan saw it
            from rclpy.event_handler import SubscriptionEventCallbacks

            events = SubscriptionEventCallbacks(matched=lambda info: on_matched(int(info.total_count)))
        self.node.create_subscription(msg_type, topic, take, qos, event_callbacks=events)
        return recorder

    def watch_matched(self, topic: str, msg_type: type, on_matched: Callable[[int], None]) -> None:
        """Subscribe to ``topic`` only to count its publishers: ``on_matched`` gets the total
        ever matched (a publisher gone before any scan listed it too).  Best effort, so no
        publisher of the graph ever waits for it (a best-effort reader matches reliable and
        latched writers alike); the newest message kept and dropped unread (raw: nothing
        deserialised), but each still costs this probe one callback."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        events = SubscriptionEventCallbacks(matched=lambda info: on_matched(int(info.total_count)))
        self.node.create_subscription(msg_type, topic, lambda _data: None, qos, event_callbacks=events, raw=True)

    def spin_once(self, timeout_s: float) -> None:
        """Handle one thing that has arrived, waiting at most ``timeout_s``."""
        self.executor.spin_once(timeout_sec=timeout_s)

    def spin_pending(self, timeout_s: float, limit: int = PENDING_LIMIT) -> None:
        """Handle what has arrived (waiting at most ``timeout_s`` for it), then every recorded
        message already queued behind it (at most ``limit``): a waiter that handled one message
        per check fell behind a lockstep graph on a loaded machine by hundreds of steps, and
        the graph stepped on that far past the end of its run."""
        self.spin_once(timeout_s)
        drain_queued(self.spin_once, lambda: self.received, limit)

    def shutdown(self) -> None:
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
