"""What a sweep's pool worker has loaded before its first case (the fork server imports this),
and the lifeline that ends every worker with the sweep.

The fork server imports it once and every worker forks from it with the direct simulator
imported (numpy, scipy, shapely, the blocks) and numba's compiled plant RK4, estimator process
model and corridor cut loop loaded from its on-disk cache, instead of each worker paying for them on its first case
(~0.6 s for the imports, ~0.3 s a kernel).

Lifeline: a sweep killed with SIGKILL runs no cleanup, and a pool worker blocked on its task
queue (it holds the queue's write end itself, so it never sees end of file) or a Dask worker
lives on.  So every process a sweep starts ties its life to the sweep's: the fork server by
a parent-death signal (Linux ``prctl(PR_SET_PDEATHSIG)``: the kernel sends SIGKILL when its
parent ends), each worker by the same signal on the fork server and by a thread that waits on
a pidfd of the sweep process (readable when it ends) and then stops the worker's own child
processes (a graph case's ``ship-gnc run``) and the worker.  That ``ship-gnc run`` also has
SIGINT, its clean stop, as its parent-death signal, so it stops its nodes when whatever
started it dies (a worker, or the sweep itself with one worker and no pool).  A Dask worker is spawned by a
start-up thread of its nanny, which ends at once (the parent-death signal follows the thread,
not the process), so it has the pidfd thread only.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import select
import signal
import subprocess
import threading
import time

import numpy as np

import ship_gnc_sim.direct  # noqa: F401 - imported for the workers that fork from here
from ship_gnc_model.dynamics import warm_compiled_rk4
from ship_guidance.corridor import INSIDE_TOLERANCE_M
from ship_guidance.corridor_cuts import compiled_cut_kernel
from ship_navigation.process_model import warm_compiled_process_model


def warm_compiled_plant() -> bool:
    """Load the compiled RK4 for the argument types the plant passes (one zero step);
    False without numba or when it fails here (the fork server must not die of it: the
    workers then compile on first use, as without this module)."""
    try:
        return warm_compiled_rk4() and warm_compiled_process_model()  # the plant's and the estimator's
    except Exception:  # noqa: BLE001 - a warm-up only
        return False


def warm_compiled_corridor() -> bool:
    """Load the compiled corridor cut loop likewise (one edge cut away from a triangle seed)."""
    try:
        kernel = compiled_cut_kernel()
        if kernel is None:
            return False
        seed = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        kernel(np.array([[[5.0, -5.0], [5.0, 5.0]]]), seed, 4, INSIDE_TOLERANCE_M)
    except Exception:  # noqa: BLE001 - a warm-up only
        return False
    return True


warm_compiled_plant()
warm_compiled_corridor()


SWEEP_PID_ENV = "SHIP_GNC_SWEEP_PID"  # set for the fork server: the sweep it belongs to
PR_SET_PDEATHSIG = 1  # linux/prctl.h
CHILD_STOP_S = 20.0  # a graph case's ship-gnc run stops its nodes on SIGINT within seconds
_children: set[subprocess.Popen] = set()  # this worker's running child processes (graph cases)


def _prctl():
    """libc's prctl, or None where there is none (not Linux)."""
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent (the thread that
    forked it) ends; False where prctl is not available (not Linux)."""
    prctl = _prctl()
    return prctl is not None and prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0


def child_death_signal(sig: int = signal.SIGINT):
    """A ``preexec_fn`` giving a child process the parent-death signal ``sig`` (a graph
    case's ``ship-gnc run`` gets SIGINT, its clean stop, when the worker or the sweep that
    started it dies).  The child's SIGINT is reset to the default: a pool worker ignores
    SIGINT, and an ignored signal stays ignored across exec (Python then installs no
    KeyboardInterrupt handler: the ``ship-gnc run`` would not stop on it).  prctl is looked up
    here, before the fork: the child only calls it."""
    prctl = _prctl()

    def preexec() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if prctl is not None:
            prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    return preexec


def _wait_for_exit(pid: int) -> None:
    """Block until process ``pid`` has ended (a pidfd; polling where there is none)."""
    try:
        fd = os.pidfd_open(pid)
    except ProcessLookupError:
        return
    except (AttributeError, OSError):  # no pidfd (old kernel): poll
        while True:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return
            except PermissionError:
                pass
            time.sleep(0.5)
    try:
        while not select.select([fd], [], [])[0]:
            pass
    finally:
        os.close(fd)


def _end_with(pid: int) -> None:
    _wait_for_exit(pid)
    for child in list(_children):  # a graph case: ship-gnc run stops its nodes on SIGINT
        try:
            child.send_signal(signal.SIGINT)
            child.wait(CHILD_STOP_S)
        except (OSError, subprocess.TimeoutExpired):
            child.kill()
    os.kill(os.getpid(), signal.SIGKILL)


def end_with(pid: int, *, pdeathsig: bool = True) -> None:
    """End this process (SIGKILL) when the sweep process ``pid`` ends, however it ends.
    ``pdeathsig``: also by the kernel's parent-death signal (when the thread that started
    this process lives as long as its process: the fork server's main thread)."""
    if pdeathsig:
        parent_death_signal()
    threading.Thread(target=_end_with, args=(pid,), name="sweep-lifeline", daemon=True).start()


def worker_init(sweep_pid: int) -> None:
    """A pool worker's initializer: SIGINT is the sweep's to handle (a Ctrl-C reaches the
    whole foreground process group; the sweep stops its workers itself), and the worker
    ends with the sweep."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    end_with(sweep_pid)


def _fork_server_lifeline() -> None:
    """In the fork server (started with SWEEP_PID_ENV naming its parent): die with the sweep.
    The check after prctl closes the race of a parent that ended before it."""
    if os.environ.pop(SWEEP_PID_ENV, None) != str(os.getppid()):
        return
    parent = os.getppid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent_death_signal() and os.getppid() != parent:
        os._exit(1)


def _lifeline_setup(self, worker: object) -> None:
    with contextlib.suppress(ValueError):  # not the main thread of the worker process
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    end_with(self.sweep_pid, pdeathsig=False)


def __getattr__(name: str) -> type:
    """``SweepLifeline``: a Dask worker plugin (the worker ends with the sweep process, pidfd
    thread only), made on first use so that the fork server and the pool's workers never
    import distributed."""
    if name != "SweepLifeline":
        raise AttributeError(name)
    from distributed import WorkerPlugin

    plugin = type("SweepLifeline", (WorkerPlugin,), {
        "__module__": __name__, "__doc__": "A Dask worker plugin: the worker ends with the sweep process.",
        "name": "ship-gnc-sweep-lifeline", "__init__": lambda self, sweep_pid: setattr(self, "sweep_pid", sweep_pid),
        "setup": _lifeline_setup})
    globals()["SweepLifeline"] = plugin
    return plugin


_fork_server_lifeline()
