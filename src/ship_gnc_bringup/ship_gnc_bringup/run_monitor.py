"""Watch a running graph for runtime faults and name the first one as the run's outcome.

What ``ship-gnc run`` checks on every wait (``Graph.watch``):

* **process liveness**: a node process that exited (code and signal named), or one the
  kernel holds stopped (``SIGSTOP``, state ``T`` in ``/proc/<pid>/stat``);
* **heartbeats**: every node publishes its diagnostics on a wall-clock timer
  (:data:`HEARTBEAT_PERIOD_S` under ``ship-gnc run``); a node whose last status is older
  than the freeze limit, while other nodes' statuses still arrive, stopped answering;
* **recorder health**: a recorder status at level ERROR (disk full, permission), or a
  recorder that exited with :data:`RECORDER_EXIT_CODE`;
* **interference**: a publisher on one of the graph's topics that is not one of its own
  nodes, or one of its node names with two publishers on one topic (a second graph on the
  same ROS domain), including a second ``/clock``.
  The topics the run judges from (``/guidance/mission_state``, ``/ship/ground_truth``,
  ``/diagnostics``) also count every publisher their subscriptions ever matched (the
  middleware's matched event): a publisher that came, delivered and left between two scans
  (a foreign latched "docked", issue 18) is still one more than the scans ever saw, and is
  named (:func:`unseen_publishers`).

The first fault raises :class:`RunStopped` carrying the outcome (from ``outcome.py``'s table)
and its exit code.  The decisions live in small functions of plain data (ages, states,
endpoint lists), tested without ROS; :class:`RunMonitor` only feeds them from the probe.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ship_gnc_bringup.harness import describe_exit, drain_queued
from ship_gnc_run.outcome import EXIT_CODES, INTERFERENCE, NODE_FAILED, RECORDER_FAILED, exit_code

# every node's diagnostics period (wall s) under ship-gnc run: its heartbeat
HEARTBEAT_PERIOD_S = 0.5
# a node is named within max(2 control steps, this) of wall time after it stops answering
MIN_FREEZE_DEADLINE_S = 3.0
# detection happens this long before the deadline: the freeze came after the last heartbeat,
# a stale node is confirmed STALE_CONFIRM_S later, the probe polls every 20 ms
FREEZE_MARGIN_S = 0.5
# a process the kernel keeps stopped this long is frozen (a debugger's brief stop is not)
STOPPED_FOR_S = 0.5
# a suspicious publisher must still be there after this long (discovery transients, such as
# an endpoint seen before its node's name, last milliseconds)
INTERFERENCE_CONFIRM_S = 1.0
# a node stale in one check must still be stale this long later (after draining every
# heartbeat that arrived meanwhile) before it is named: after the whole machine stalled, the
# heartbeats queued in the middleware arrive in a burst
STALE_CONFIRM_S = 0.25
# the recorder is named after this long without a heartbeat: it is not in the control loop,
# and its disk writes and topic discovery may hold its one thread for seconds (a fresh CI
# clone saw 2.8 s on its first graph run, against the control nodes' 2.5 s limit)
RECORDER_FREEZE_S = 10.0
# at most this many queued heartbeats are taken per check
DRAIN_LIMIT = 500
# wall seconds between two scans of the graph's publishers
INTERFERENCE_PERIOD_S = 0.25
# the recorder's exit code when it could not create or write its bag (before it could say so
# on /diagnostics)
RECORDER_EXIT_CODE = EXIT_CODES[RECORDER_FAILED]
# topics every node has; other programs on the domain (ros2cli, a viewer) publish there too
INFRASTRUCTURE_TOPICS = frozenset({"/rosout", "/parameter_events"})
DIAGNOSTICS_TOPIC = "/diagnostics"
ERROR_LEVEL = 2  # diagnostic_msgs/DiagnosticStatus.ERROR


class RunStopped(RuntimeError):
    """A runtime fault ended the run: ``outcome`` (an ``outcome.py`` name with its reason),
    ``exit_code`` from the one table, ``node`` the process to blame (or None).  Not a
    HarnessError: code that rewraps harness errors (timeouts) passes it through unchanged."""

    def __init__(self, outcome: str, node: str | None = None, details: str = "") -> None:
        super().__init__(outcome)
        self.outcome = outcome
        self.exit_code = exit_code(outcome)
        self.node = node
        self.details = details  # e.g. the last lines of the node's log (not part of the outcome)


def freeze_limit_s(step_wall_s: float) -> float:
    """Heartbeat age (wall s) at which a node is declared frozen: the deadline
    max(2 control steps, 3 s) less the detection margin."""
    return max(2.0 * max(step_wall_s, 0.0), MIN_FREEZE_DEADLINE_S) - FREEZE_MARGIN_S


def process_state(pid: int) -> str | None:
    """The kernel's one-letter state of ``pid`` (``R``, ``S``, ``T`` stopped, ...), or None
    where ``/proc`` does not tell (the process is gone, or not Linux)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[-1].split()
    return fields[0] if fields else None


def is_stopped(state: str | None) -> bool:
    """True for a process stopped by a signal or a tracer."""
    return state in ("T", "t")


def stale_nodes(last_beat_s: Mapping[str, float], now_s: float, limit_s: float,
                own_limits: Mapping[str, float] | None = None) -> list[tuple[str, float]]:
    """Nodes whose newest heartbeat is older than ``limit_s`` (or their entry in
    ``own_limits``), oldest first, as (name, age).

    Only while some other node's heartbeat is fresh (younger than ``limit_s / 2``): when every
    heartbeat is old at once, it is the watcher that fell behind, not every node.
    """
    own = own_limits or {}
    ages = {name: now_s - t for name, t in last_beat_s.items()}
    stale = sorted(((n, a) for n, a in ages.items() if a > own.get(n, limit_s)), key=lambda item: -item[1])
    fresh = [n for n, a in ages.items() if a <= limit_s / 2.0]
    return stale if fresh else []


@dataclass(frozen=True)
class Endpoint:
    """One publisher as discovery reports it: node (namespace/name) and endpoint GID."""

    node: str
    gid: tuple[int, ...]

    @property
    def pid16(self) -> int | None:
        """The low 16 bits of the publishing process's id, where the GID carries it (Fast DDS
        GUID prefix: vendor 01.0f, host id, then the process id little-endian), else None."""
        if len(self.gid) >= 6 and tuple(self.gid[:2]) == FASTDDS_VENDOR:
            return self.gid[4] | (self.gid[5] << 8)
        return None


FASTDDS_VENDOR = (0x01, 0x0F)
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # Fast DDS: an endpoint seen before its participant's names


@dataclass(frozen=True)
class Suspect:
    """A publisher that is not the graph's: why, and whether that is certain (the GID names
    another process) or only likely (a name rule, confirmed by persistence)."""

    reason: str
    certain: bool


def suspicious_publishers(publishers: Mapping[str, Iterable[Endpoint]], own_nodes: set[str],
                          own_pids: Iterable[int] = ()) -> dict[tuple[str, tuple[int, ...]], Suspect]:
    """Publishers on the graph's topics that are not the graph's own, keyed (topic, GID).

    ``publishers`` maps each of the graph's topics to its publishers; ``own_nodes`` are the
    fully qualified names of the graph's nodes (``/plant``) and ``own_pids`` the process ids
    of its nodes and of the watcher.  Where the GID carries the process id, a publisher is
    foreign exactly when that process is not one of the graph's (certain).  Otherwise, by
    name: a node that is not one of the graph's, or one of its names with more than one
    publisher on the topic (a second graph with the same node names on the same domain).
    """
    pids16 = {pid & 0xFFFF for pid in own_pids}
    found: dict[tuple[str, tuple[int, ...]], Suspect] = {}
    for topic, endpoints in publishers.items():
        if topic in INFRASTRUCTURE_TOPICS:
            continue
        by_node: dict[str, list[Endpoint]] = {}
        for e in endpoints:
            if e.pid16 is not None and pids16:
                if e.pid16 not in pids16:
                    who = "a node whose name is not known yet" if UNKNOWN_NODE in e.node else f"node '{e.node}'"
                    found[(topic, e.gid)] = Suspect(
                        f"{topic} has a publisher in another process ({who}, not one of this graph's "
                        f"processes{'; a second clock' if topic == '/clock' else ''})", True)
                continue
            by_node.setdefault(e.node, []).append(e)
        for node, group in by_node.items():
            if node not in own_nodes:
                who = "a node whose name is not known yet" if UNKNOWN_NODE in node else f"node '{node}'"
                for e in group:
                    found[(topic, e.gid)] = Suspect(f"{topic} has a publisher from {who}, not from this graph",
                                                    False)
            elif len(group) > 1:
                for e in group:
                    found[(topic, e.gid)] = Suspect(f"{topic} has {len(group)} publishers from node '{node}' "
                                                    "(another graph on this ROS domain?)", False)
    return found


@dataclass
class InterferenceWatch:
    """Reports a certain suspect at once, a likely one once it persisted for
    :data:`INTERFERENCE_CONFIRM_S` (same topic and GID in scans that far apart)."""

    confirm_s: float = INTERFERENCE_CONFIRM_S
    first_seen_s: dict[tuple[str, tuple[int, ...]], float] = field(default_factory=dict)

    def update(self, suspects: Mapping[tuple[str, tuple[int, ...]], Suspect], now_s: float) -> str | None:
        """Record one scan; the reason to stop, or None."""
        self.first_seen_s = {key: self.first_seen_s.get(key, now_s) for key in suspects}
        for key in sorted(suspects):
            if suspects[key].certain:
                return suspects[key].reason
        confirmed = [(t, key) for key, t in self.first_seen_s.items() if now_s - t >= self.confirm_s]
        if not confirmed:
            return None
        return suspects[min(confirmed)[1]].reason


def unseen_publishers(matched_total: Mapping[str, int], seen: Mapping[str, set]) -> dict[str, int]:
    """Per topic, how many publishers a subscription of the run matched (``matched_total``: the
    middleware's cumulative count) beyond every publisher a scan ever listed on that topic
    (``seen``: GIDs, the graph's own and suspects alike): publishers no scan saw, come and gone
    in between.  Only topics with such publishers."""
    out = {}
    for topic, total in matched_total.items():
        extra = int(total) - len(seen.get(topic, ()))
        if extra > 0:
            out[topic] = extra
    return out


def recorder_failure_reason(output: str, code: int) -> str:
    """Why a recorder that exited with its own code failed: its last ``recorder failed:`` line
    (it prints one before exiting), else the exit code."""
    lines = [ln for ln in output.splitlines() if RECORDER_FAILED in ln]
    return lines[-1].split(f"{RECORDER_FAILED}:", 1)[-1].strip() if lines else f"exit code {code}"


def stop_reason(output: str, label: str) -> str | None:
    """Why a node ended itself, from its last ``<label>: stopping: <why>`` line (the plant
    prints one when its state diverged), else None."""
    prefix = f"{label}: stopping:"
    lines = [ln.strip() for ln in output.splitlines() if ln.strip().startswith(prefix)]
    return lines[-1].removeprefix(prefix).strip() or None if lines else None


def recorder_problem(statuses: Iterable[tuple[str, int, str]]) -> str | None:
    """What went wrong, from the first recorder status at level ERROR among (name, level,
    message), without the recorder's own ``recorder failed:`` prefix; else None."""
    for name, level, message in statuses:
        if name.split(":", 1)[0] == "recorder" and level >= ERROR_LEVEL:
            return message.removeprefix(f"{RECORDER_FAILED}:").strip() or "error status without a reason"
    return None


def safe_write_text(path: Path, text: str, what: str) -> bool:
    """Write ``text`` to ``path``; on a full disk or a refused write say so in one line on
    stderr, remove what part of the file got written, and return False instead of raising
    (the run's outcome must still be printed and its exit code returned)."""
    try:
        Path(path).write_text(text)
    except OSError as exc:
        print(f"could not write {what} {path}: {exc.strerror or exc}", file=sys.stderr)
        with contextlib.suppress(OSError):
            Path(path).unlink()
        return False
    return True


def known_topics() -> frozenset[str]:
    """The graph's topic names from ``ship_gnc_common.topics`` (absolute, as discovery lists
    them): watched while the graph's nodes start up, so a graph that finds another one on
    its domain stops before its own nodes publish into it."""
    from ship_gnc_common import topics

    names = [v for k, v in vars(topics).items() if k.isupper() and isinstance(v, str) and not k.endswith("_QOS")]
    return frozenset(n if n.startswith("/") else f"/{n}" for n in names)


def _level(value: Any) -> int:
    return value[0] if isinstance(value, (bytes, bytearray)) else int(value)


class RunMonitor:
    """Feeds the fault checks above from a :class:`~ship_gnc_bringup.harness.Graph`.

    Create it as the node processes start (they take seconds to publish); it installs itself
    as ``graph.watch``, so every ``graph.wait_until`` checks it.  Heartbeats come in on a probe of
    its own (``heartbeat_probe``, own context and executor), drained completely before ages
    are judged: a heartbeat queued behind other messages is never taken for a missing one.
    Heartbeat ages count only after :meth:`arm` (start-up, e.g. route planning, is not a
    freeze).  ``clock`` and ``heartbeat_probe`` are injectable for tests.
    """

    def __init__(self, graph: Any, step_wall_s: float = 0.0, clock: Callable[[], float] = time.monotonic,
                 heartbeat_probe: Any = None) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from ship_gnc_bringup.harness import Probe

        self.graph = graph
        self.clock = clock
        self.limit_s = freeze_limit_s(step_wall_s)
        self.armed_at: float | None = None
        self.last_beat: dict[str, float] = {}
        self.stopped_since: dict[str, float] = {}
        self.recorder_error: str | None = None
        self.interference = InterferenceWatch()
        self._next_scan = 0.0
        self.failure: RunStopped | None = None
        self.topics = known_topics()
        self.stale_since: dict[str, float] = {}
        self.received = 0
        self.matched_total: dict[str, int] = {}  # topic -> publishers its subscription ever matched
        self.seen_gids: dict[str, set] = {}  # topic -> every publisher GID a scan listed on it
        self.unseen_since: dict[str, float] = {}
        self.heartbeat_probe = heartbeat_probe or Probe(graph.domain_id, name="run_monitor")
        self.heartbeat_probe.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics,
                                                      QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        graph.watch = self.check
        if hasattr(graph, "add_closer"):
            graph.add_closer(self.close)

    def close(self) -> None:
        """Shut the heartbeat probe down (its own context)."""
        if self.graph.watch == self.check:
            self.graph.watch = None
        self.heartbeat_probe.shutdown()

    def drain(self) -> None:
        """Take every heartbeat that has arrived (bounded), so ages are judged on all of them
        (it took one per check: after a stall, a node's fresh heartbeat queued behind the
        others' was not yet seen when its age was judged)."""
        drain_queued(self.heartbeat_probe.spin_once, lambda: self.received, DRAIN_LIMIT)

    @property
    def node_labels(self) -> list[str]:
        """The graph's node processes (their labels are their node names)."""
        return [p.spec.label for p in self.graph.processes]

    def arm(self) -> None:
        """Start counting heartbeat ages (call once the graph runs)."""
        now = self.clock()
        self.armed_at = now
        for label in self.node_labels:
            self.last_beat[label] = max(self.last_beat.get(label, now), now)

    def _on_diagnostics(self, msg: Any) -> None:
        self.received += 1
        now = self.clock()
        for status in msg.status:
            node = status.name.split(":", 1)[0]
            self.last_beat[node] = now
            if self.recorder_error is None:
                self.recorder_error = recorder_problem([(status.name, _level(status.level), status.message)])

    # --- the checks, in order of precedence ----------------------------------------------
    def check(self) -> None:
        """Raise :class:`RunStopped` for the first fault found (and keep it as ``failure``)."""
        if self.failure is None:
            self.failure = self._find()
        if self.failure is not None:
            raise self.failure

    def _find(self) -> RunStopped | None:
        for proc in self.graph.processes:  # first and cheapest: a death is named at once
            code = proc.popen.poll()
            if code is not None:
                if proc.spec.label != "recorder" and self.recorder_error is None:
                    return self._exited(proc, code)
                self.drain()  # a recorder that said why before it went
                if self.recorder_error is not None:
                    return RunStopped(f"{RECORDER_FAILED}: {self.recorder_error}", "recorder")
                return self._exited(proc, code)
        self.drain()
        now = self.clock()
        if self.recorder_error is not None:
            return RunStopped(f"{RECORDER_FAILED}: {self.recorder_error}", "recorder")
        stopped_now = set()
        for proc in self.graph.processes:
            label = proc.spec.label
            if is_stopped(process_state(proc.popen.pid)):
                stopped_now.add(label)
                since = self.stopped_since.setdefault(label, now)
                if now - since >= STOPPED_FOR_S:
                    return self._froze(label, now)
            else:
                self.stopped_since.pop(label, None)
        if self.armed_at is not None:
            beats = {label: self.last_beat.get(label, self.armed_at) for label in self.node_labels}
            stale = dict(stale_nodes(beats, now, self.limit_s, {"recorder": max(self.limit_s, RECORDER_FREEZE_S)}))
            self.stale_since = {label: self.stale_since.get(label, now) for label in stale}
            confirmed = [label for label, t in self.stale_since.items() if now - t >= STALE_CONFIRM_S]
            if confirmed:
                label = max(confirmed, key=lambda n: stale[n])
                if label in stopped_now:
                    # the same freeze, its heartbeat's age confirmed first (this process ran
                    # late, its first look at the stopped state was just now): one wording
                    return self._froze(label, now)
                return RunStopped(f"{NODE_FAILED}: '{label}' stopped answering (no heartbeat for {stale[label]:.1f} s, "
                                  f"limit {self.limit_s:.1f} s)", label)
        if now >= self._next_scan:
            self._next_scan = now + INTERFERENCE_PERIOD_S
            reason = self.interference.update(self._suspicious(), now)
            if reason is not None:
                return RunStopped(f"{INTERFERENCE}: {reason} (ROS_DOMAIN_ID {self.graph.domain_id})")
            unseen = unseen_publishers(self.matched_total, self.seen_gids)
            self.unseen_since = {topic: self.unseen_since.get(topic, now) for topic in unseen}
            # confirmed like a likely suspect: the graph's own publisher may be matched a moment
            # before discovery lists it; a foreign one that left is never listed
            confirm_s = self.interference.confirm_s
            for topic in sorted(t for t, since in self.unseen_since.items() if now - since >= confirm_s):
                return RunStopped(f"{INTERFERENCE}: {topic} had {unseen[topic]} publisher(s) that no scan of this "
                                  "graph's publishers listed (matched this run's subscription, then gone: not "
                                  f"one of this graph's) (ROS_DOMAIN_ID {self.graph.domain_id})")
        return None

    def scan_now(self) -> None:
        """Make the next check scan the graph's publishers (not one scan period later)."""
        self._next_scan = -math.inf

    def matched(self, topic: str) -> Callable[[int], None]:
        """The matched-event hook for a subscription of the run on ``topic`` (``Probe.record``)."""
        def note(total: int) -> None:
            self.matched_total[topic] = max(self.matched_total.get(topic, 0), total)
        return note

    def settle(self, spin: Callable[[float], None], timeout_s: float = INTERFERENCE_CONFIRM_S + 0.5) -> None:
        """Before the outcome is taken: scan until no publisher is pending confirmation (a
        likely suspect, or a matched publisher no scan has listed yet), raising
        :class:`RunStopped` for interference found meanwhile; ``spin`` handles what arrived."""
        deadline = self.clock() + timeout_s
        while True:
            self.scan_now()
            self.check()
            if not (self.interference.first_seen_s or self.unseen_since) or self.clock() >= deadline:
                return
            spin(0.05)

    def _froze(self, label: str, now: float) -> RunStopped:
        age = now - self.last_beat[label] if label in self.last_beat else math.nan
        return RunStopped(f"{NODE_FAILED}: '{label}' froze (its process is stopped, e.g. by SIGSTOP; "
                          f"last heartbeat {age:.1f} s ago)", label)

    def _exited(self, proc: Any, code: int) -> RunStopped:
        label = proc.spec.label
        tail = "\n".join(proc.output().splitlines()[-20:])
        if label == "recorder" and code == RECORDER_EXIT_CODE:
            return RunStopped(f"{RECORDER_FAILED}: {recorder_failure_reason(proc.output(), code)}", label, tail)
        why = stop_reason(proc.output(), label) if code > 0 else None
        if why is not None:  # the node said why it stopped: the direct run's words ('plant: <why>')
            return RunStopped(f"{NODE_FAILED}: {label}: {why}", label, tail)
        return RunStopped(f"{NODE_FAILED}: {describe_exit(label, code)}", label, tail)

    def _suspicious(self) -> dict[tuple[str, tuple[int, ...]], Suspect]:
        node = self.graph.probe.node
        own = {f"/{label}" for label in self.node_labels}
        pids = [p.popen.pid for p in self.graph.processes] + [os.getpid()]
        pids16 = {pid & 0xFFFF for pid in pids}

        def ours(info: Any) -> bool:
            pid16 = Endpoint(_qualified(info), tuple(info.endpoint_gid)).pid16
            return pid16 in pids16 if pid16 is not None else _qualified(info) in own

        publishers: dict[str, list[Endpoint]] = {}
        for topic, _types in node.get_topic_names_and_types():
            if topic in INFRASTRUCTURE_TOPICS:
                continue
            pubs = node.get_publishers_info_by_topic(topic)
            subs = node.get_subscriptions_info_by_topic(topic)
            if topic not in self.topics and not any(ours(i) for i in (*pubs, *subs)
                                                    if _qualified(i) != f"/{node.get_name()}"):
                continue  # not one of this graph's topics (the watcher's own subscriptions aside)
            publishers[topic] = [Endpoint(_qualified(i), tuple(i.endpoint_gid)) for i in pubs]
        for topic, endpoints in publishers.items():
            self.seen_gids.setdefault(topic, set()).update(e.gid for e in endpoints)
        return suspicious_publishers(publishers, own, pids)


def _qualified(info: Any) -> str:
    namespace = info.node_namespace.rstrip("/")
    return f"{namespace}/{info.node_name}"


def heartbeat_overrides() -> dict[str, float]:
    """The parameter override that makes a node's diagnostics its heartbeat."""
    return {"diagnostics_period_s": HEARTBEAT_PERIOD_S}

