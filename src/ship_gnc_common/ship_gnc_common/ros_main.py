"""The one ``main()`` of every ship-gnc node: init, build, spin, and a clean stop.

It turns a :class:`ConfigError` into one line on stderr and exit code 2 (the node refuses
to start), and treats SIGINT/SIGTERM as a clean stop (exit 0), including the races of a
signal arriving while the executor takes a message or while shutdown runs.

Signals: rclpy's handler shuts the context down on the first SIGINT or SIGTERM (the spin
ends) and then calls the Python handler that was installed before ``rclpy.init``.  That
handler is this module's :func:`_note_signal`, not Python's default (which raises
KeyboardInterrupt wherever the main thread happens to be, e.g. half way through a
recorder writing its bag's footer).  So a second signal -- a terminal's Ctrl-C under
``ros2 launch`` delivers two SIGINTs, the shell's and launch's; a supervisor escalates to
SIGTERM -- only lets the teardown finish, which the watchdog bounds.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from ship_gnc_common.errors import ConfigError

EXIT_OK = 0
EXIT_CONFIG = 2
SIGNAL_SHUTDOWN_GRACE_S = 1.0  # how long a signal's shutdown may trail the error it caused
TEARDOWN_TIMEOUT_S = 5.0  # longer than any clean teardown seen (< 0.5 s), shorter than the harness's wait


def run_node(label: str, factory: Callable[[], Node],
             spin: Callable[[Node, SingleThreadedExecutor], None] | None = None,
             args: list[str] | None = None) -> int:
    """Create the node with ``factory`` and spin it (or run ``spin(node, executor)``)."""
    install_stop_signal_handlers()
    rclpy.init(args=args)
    # built before the node: a stop signal while the node is built (guidance plans for
    # seconds) shuts the context down, and an executor made after that would fail half
    # way through its constructor (rclpy then prints a traceback from its __del__)
    executor = SingleThreadedExecutor()
    node = None
    try:
        node = factory()
        executor.add_node(node)
        if spin is None:
            executor.spin()
        else:
            spin(node, executor)
    except ConfigError as exc:
        print(f"{label}: refusing to start: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # SIGINT arriving while the executor is inside a take surfaces as a RuntimeError
        # ("Unable to convert call argument") just before rclpy's handler shuts the
        # context down: a clean stop.  If the context is still up after the grace period,
        # the error was real and surfaces.
        deadline = time.monotonic() + SIGNAL_SHUTDOWN_GRACE_S
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.01)
        if rclpy.ok():
            raise
    except Exception:
        # a signal during start-up: building the node on a context the signal already
        # shut down fails; that is the requested stop, not an error
        if rclpy.ok():
            raise
    finally:
        _teardown_watchdog(label)
        if node is not None:
            node.destroy_node()
        _shutdown()
        # the work is done: a signal still arriving while the interpreter exits (which
        # resets Python-handled signals to their default, fatal action) must not turn
        # the clean stop into a death by signal
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    return EXIT_OK


STOP_SIGNALS: list[str] = []  # the stop signals received, in order


def _note_signal(signum: int, _frame: object) -> None:
    """Python-level SIGINT/SIGTERM handler: remember, never raise (rclpy stops the spin)."""
    name = signal.Signals(signum).name
    STOP_SIGNALS.append(name)
    if len(STOP_SIGNALS) > 1:
        # the note is best effort: stderr is the node's log file, which may be on the disk that
        # is full (the recorder's failure); a handler that raised would break the teardown
        with contextlib.suppress(OSError):
            os.write(2, f"{name} again: still stopping cleanly\n".encode())


def install_stop_signal_handlers() -> None:
    """Put :func:`_note_signal` behind rclpy's handlers (call before ``rclpy.init``)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _note_signal)


def _teardown_watchdog(label: str) -> None:
    """Exit the process if the middleware's teardown hangs (seen once in many runs: a node
    needed SIGKILL after a clean stop).  The node's own clean-up (a recorder closes its
    bag first) runs before the middleware's; only the hang is cut short, and it is said."""
    def expire() -> None:
        with contextlib.suppress(OSError):  # a full disk under the log must not keep the process
            print(f"{label}: middleware teardown did not finish in {TEARDOWN_TIMEOUT_S} s; exiting",
                  file=sys.stderr, flush=True)
        os._exit(EXIT_OK)

    timer = threading.Timer(TEARDOWN_TIMEOUT_S, expire)
    timer.daemon = True
    timer.start()


def _shutdown() -> None:
    """``rclpy.try_shutdown()``, tolerating the signal handler having shut down first."""
    try:
        rclpy.try_shutdown()
    except RuntimeError as exc:  # RCLError: "rcl_shutdown already called"
        if "already called" not in str(exc):
            raise
