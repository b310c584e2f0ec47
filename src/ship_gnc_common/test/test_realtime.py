"""Low-latency placement: the busy-polling loop (fake executor), process pinning, refused cores."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ship_gnc_bringup.harness import Graph, HarnessError, NodeSpec, poll_until
from ship_gnc_common.realtime import (
    EXECUTOR_SERVICE_PERIOD_S,
    checked_cores,
    pin_process,
    spin_busy_polling,
)


class FakeExecutor:
    """Counts blocking and non-blocking spins; a blocking spin 'delivers' one message."""

    def __init__(self, inbox: list[int]) -> None:
        self.inbox = inbox
        self.blocking = self.polling = 0

    def spin_once(self, timeout_sec: float | None = None) -> None:
        if timeout_sec is None:
            self.blocking += 1
            self.inbox.append(1)
        else:
            self.polling += 1


def run_loop(window_s: float, polls_wanted: int) -> tuple[FakeExecutor, dict]:
    inbox: list[int] = []
    executor = FakeExecutor(inbox)
    seen = {"polled": 0, "last": time.perf_counter(), "calls": 0}

    def poll_once() -> bool:
        seen["calls"] += 1
        if inbox:
            inbox.pop()
            seen["polled"] += 1
            seen["last"] = time.perf_counter()
            return True
        return False

    spin_busy_polling(executor, lambda: seen["polled"] + executor.blocking < polls_wanted, poll_once,
                      lambda: seen["last"], window_s)
    return executor, seen


def test_zero_window_is_the_ordinary_blocking_spin():
    executor, seen = run_loop(0.0, 5)
    assert executor.blocking == 5 and executor.polling == 0 and seen["calls"] == 0


def test_inside_the_window_it_polls_and_still_serves_the_executor():
    # nothing arrives by polling: the loop polls for the whole window, serving the executor
    # every EXECUTOR_SERVICE_PERIOD_S, then blocks (which 'delivers' and ends the loop)
    window = 20 * EXECUTOR_SERVICE_PERIOD_S
    start = time.perf_counter()
    executor, seen = run_loop(window, 1)
    assert time.perf_counter() - start >= window
    # every iteration polls; the executor is served on the first and then at most once a period
    assert executor.blocking == 1 and seen["calls"] >= executor.polling >= 1
    assert executor.polling <= window / EXECUTOR_SERVICE_PERIOD_S + 1


@pytest.mark.graph
def test_bad_cores_are_refused_before_anything_starts():
    with pytest.raises(ValueError, match="cores"):
        checked_cores([])
    with pytest.raises(ValueError, match="this machine has cores"):
        checked_cores([os.cpu_count() or 1])
    with Graph() as graph, pytest.raises(HarnessError, match="mpc: cpu cores"):
        graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", cpu_affinity=(4096,)))
    assert graph.processes == []


def allowed_cores(pid: int) -> list[str]:
    """Cpus_allowed_list of every thread of ``pid``."""
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for line in (task / "status").read_text().splitlines():
            if line.startswith("Cpus_allowed_list:"):
                out.append(line.split()[1])
    return out


@pytest.mark.graph
def test_pinning_covers_threads_already_running_and_started_later():
    core = max(os.sched_getaffinity(0))
    script = ("import sys, threading, time\n"
              "threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n"
              "print('ready', flush=True); sys.stdin.readline()\n"
              "threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n"
              "print('again', flush=True); sys.stdin.readline()\n")
    child = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        pin_process(child.pid, [core])
        child.stdin.write("\n")
        child.stdin.flush()
        assert child.stdout.readline().strip() == "again"
        poll_until(lambda: len(allowed_cores(child.pid)) >= 3, 10.0, "three threads")
        assert set(allowed_cores(child.pid)) == {str(core)}
    finally:
        child.kill()
        child.wait()


@pytest.mark.graph
def test_own_core_keeps_the_other_threads_of_the_process_off_it():
    # run in a child so this test process keeps its affinity
    core = max(os.sched_getaffinity(0))
    script = ("import json, os, threading, time\n"
              "threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n"
              "from ship_gnc_common.realtime import own_core\n"
              f"own_core({core})\n"
              "me = threading.get_native_id()\n"
              "print(json.dumps([sorted(os.sched_getaffinity(0)), [sorted(os.sched_getaffinity(int(t)))\n"
              "      for t in os.listdir('/proc/self/task') if int(t) != me]]))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=30, check=True)
    mine, others = json.loads(out.stdout)
    assert len(os.sched_getaffinity(0)) >= 2, "this test needs two cores to split threads"
    assert mine == [core] and others and all(o and core not in o for o in others)
