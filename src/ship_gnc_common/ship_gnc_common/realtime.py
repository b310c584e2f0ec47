"""Low-latency placement of a node: CPU affinity and a busy-polling spin loop. No rclpy import.

Why: on a machine whose cores idle between control steps (measured on this project's
2-vCPU VM), the first ~0.3 ms after a wake-up run about three times slower than a warm
core - the same MPC callback costs 0.08 ms after a 0.5 ms busy wait and 0.30 ms after a
0.5 ms sleep (``bench/mpc_step.py`` prints both).  A control loop that must answer fast
keeps its core awake for a short window after each step and owns that core.  Both are
opt-in: they trade CPU for latency.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable, Iterable
from typing import Protocol

EXECUTOR_SERVICE_PERIOD_S = 0.002  # while polling, timers and other callbacks still run this often


class SpinsOnce(Protocol):
    """What :func:`spin_busy_polling` needs of an executor (rclpy's have it)."""

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Run at most one ready callback, waiting up to ``timeout_sec`` (None: forever)."""
        ...


def spin_busy_polling(executor: SpinsOnce, ok: Callable[[], bool], poll_once: Callable[[], bool],
                      last_activity_s: Callable[[], float], window_s: float) -> None:
    """Spin until ``ok()`` is false.  For ``window_s`` after the last activity
    (``last_activity_s()``, a ``time.perf_counter()`` value) call ``poll_once()`` - take and
    handle one message if there is one, True if it did - in a tight loop, and serve the
    executor without blocking every :data:`EXECUTOR_SERVICE_PERIOD_S`; otherwise block in
    the executor as usual.  ``window_s = 0`` is the ordinary blocking spin.

    The tight loop is the point: an rclpy ``spin_once(0)`` costs ~0.17 ms of interpreter
    work per call and leaves the caches as cold as a sleep would; a failed take costs a few
    microseconds.
    """
    last_service = 0.0
    while ok():
        now = time.perf_counter()
        if now - last_activity_s() >= window_s:
            executor.spin_once(timeout_sec=None)
        elif not poll_once() and now - last_service >= EXECUTOR_SERVICE_PERIOD_S:
            executor.spin_once(timeout_sec=0.0)
            last_service = time.perf_counter()


def checked_cores(cores: Iterable[int]) -> set[int]:
    """``cores`` as a set; ValueError if empty or if this machine lacks one of them."""
    wanted = set(cores)
    count = os.cpu_count() or 1
    if not wanted or not wanted <= set(range(count)):
        raise ValueError(f"cpu cores {sorted(wanted)}: this machine has cores 0..{count - 1}")
    return wanted


def pin_process(pid: int, cores: Iterable[int]) -> None:
    """Restrict every thread of process ``pid`` (and the threads it starts later) to ``cores``.

    ``os.sched_setaffinity`` acts on one thread; a ROS process already runs middleware
    threads, so each task in ``/proc/<pid>/task`` is set.  ValueError names a core that
    this machine does not have.
    """
    wanted = checked_cores(cores)
    try:
        tasks = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    except FileNotFoundError:
        tasks = [pid]
    for tid in tasks:
        try:
            os.sched_setaffinity(tid, wanted)
        except ProcessLookupError:
            pass  # a thread that ended meanwhile
        except OSError as exc:  # e.g. a cpuset that excludes the cores
            raise ValueError(f"cpu cores {sorted(wanted)}: {exc}") from None


def own_core(core: int) -> None:
    """Run the calling thread on ``core`` alone among this process's threads: it is pinned
    there and every other thread of the process (the middleware's) is moved to the other
    allowed cores, so message reception never preempts the control thread.  Other
    processes are kept off ``core`` by whoever starts them (``taskset``, the harness)."""
    checked_cores([core])
    others = os.sched_getaffinity(0) - {core} or set(range(os.cpu_count() or 1)) - {core}
    me = threading.get_native_id()
    for task in os.listdir("/proc/self/task"):
        tid = int(task)
        if tid != me and others:
            with contextlib.suppress(ProcessLookupError):  # a thread that ended meanwhile
                os.sched_setaffinity(tid, others)
    os.sched_setaffinity(0, {core})
