"""Inject a runtime fault into a running ``ship-gnc run`` and time what the user sees.

Used by the fault tests and ``bench/fault_latency.py``: start ``ship-gnc run`` as a user
would, wait for the graph to run, send a signal to one node process (``SIGSTOP`` freezes
it, ``SIGKILL`` kills it), and record when each line of output arrived (wall, monotonic),
so the latency from the fault to the outcome line and to the exit is measured, not guessed.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SHIP_GNC = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"
NODE_EXECUTABLES = {"plant": "plant_node", "guidance": "guidance_node", "navigation": "navigation_node",
                    "mpc": "mpc_node", "recorder": "recorder_node"}


def children(pid: int) -> dict[str, int]:
    """{executable or script name: pid} of the direct children of ``pid`` (from /proc)."""
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
        except (OSError, IndexError, ValueError):
            continue
        if ppid == pid:
            for arg in cmd[:2]:  # the executable, or the script a Python interpreter runs
                if arg:
                    out[Path(arg.decode(errors="replace")).name] = int(entry.name)
    return out


@dataclass
class FaultRun:
    """One ``ship-gnc run`` subprocess whose output lines are kept with their arrival time."""

    args: list[str]
    env: dict[str, str] | None = None
    lines: list[tuple[float, str]] = field(default_factory=list)
    exited_at: float | None = None

    def __post_init__(self) -> None:
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", **(self.env or {})}
        self.proc = subprocess.Popen([str(SHIP_GNC), "run", *self.args], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=env)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append((time.monotonic(), line.rstrip("\n")))
        self.proc.wait()
        self.exited_at = time.monotonic()

    @property
    def output(self) -> str:
        return "\n".join(text for _, text in self.lines)

    def line_time(self, needle: str) -> float | None:
        """Arrival time of the first line containing ``needle``."""
        return next((t for t, text in self.lines if needle in text), None)

    def last_progress_s(self) -> float:
        """The simulated time of the run's latest progress line (``t = ... s``), or -inf."""
        times = [float(m.group(1)) for _, text in list(self.lines) if (m := re.match(r"t = +(\d+) s", text))]
        return times[-1] if times else -math.inf

    def wait_for_line(self, needle: str, timeout_s: float) -> float:
        """Wait for a line containing ``needle``; its arrival time."""
        deadline = time.monotonic() + timeout_s
        while (found := self.line_time(needle)) is None:
            if self.exited_at is not None or time.monotonic() > deadline:
                raise TimeoutError(f"no line with {needle!r} within {timeout_s} s:\n{self.output[-3000:]}")
            time.sleep(0.01)
        return found

    def node_pid(self, label: str) -> int:
        """The process id of node ``label`` (plant, mpc, ...)."""
        pid = children(self.proc.pid).get(NODE_EXECUTABLES[label])
        if pid is None:
            raise LookupError(f"no {label} process under ship-gnc run (pid {self.proc.pid})")
        return pid

    def signal_node(self, label: str, sig: signal.Signals) -> float:
        """Send ``sig`` to node ``label``; the time it was sent."""
        pid = self.node_pid(label)
        os.kill(pid, sig)
        return time.monotonic()

    def wait(self, timeout_s: float) -> int:
        """Wait for the exit (and the last output line); the exit code."""
        code = self.proc.wait(timeout=timeout_s)
        self._reader.join(timeout=5.0)
        return code

    def kill(self) -> None:
        """Stop the run and its nodes if a test failed half-way (the nodes run in their own sessions)."""
        if self.proc.poll() is None:
            for pid in children(self.proc.pid).values():
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            self.proc.kill()
            self.proc.wait()


@contextlib.contextmanager
def foreign_run(args: list[str]) -> Iterator[tuple[FaultRun, Callable[[], Any]]]:
    """``ship-gnc run <args>`` on a leased domain, and a maker of probes on that domain in this
    process (foreign to the run's graph: an attacker); afterwards the run is killed if it still
    runs, the probes shut down and the lease released."""
    from ship_gnc_bringup.harness import FORCE_DOMAIN_ENV, DomainLease, Probe

    lease = DomainLease()
    probes: list[Any] = []

    def probe() -> Any:
        probes.append(Probe(lease.domain_id))
        return probes[-1]
    try:
        run = FaultRun(args, env={FORCE_DOMAIN_ENV: str(lease.domain_id)})
        try:
            yield run, probe
        finally:
            run.kill()
            for made in probes:
                made.shutdown()
    finally:
        lease.release()


def interference_outcome(run: FaultRun, code: int, topic: str) -> str:
    """The run's outcome line, asserted to be interference on ``topic`` (a publisher a scan
    listed, or one only the matched count saw), exit 7 and no traceback."""
    outcome = next((text for _, text in run.lines if text.startswith("outcome:")), "")
    assert code == 7, run.output[-3000:]
    assert outcome.startswith((f"outcome: interference: {topic} has a publisher",
                               f"outcome: interference: {topic} had 1 publisher(s)")), outcome
    assert "Traceback" not in run.output
    return outcome
