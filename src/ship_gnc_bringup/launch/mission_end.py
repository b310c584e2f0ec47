"""How ``docking.launch.py`` ends: the first event that ends the run sets the launch's exit code.

Plain Python (no launch, no ROS): the launch file loads it by path, so it works in whatever
interpreter runs ``ros2 launch``, and the test suite checks its rules directly.

The codes are ``ship-gnc run``'s (``ship_gnc_bringup/outcome.py``, checked equal by a test):
0 docked, 1 time limit (also an interrupted run), 2 bad input, 3 node failed, 4 collision,
5 aborted, 6 recorder failed, 7 interference.

``ros2 launch`` itself returns only 0, or 1 after an exception in the launch
(``LaunchService.run``); so :meth:`RunEnding.exit_at_interpreter_end` makes the process end
with the run's code once the launch service has shut every process down and ``ros2``
returned.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import sys

DOCKED, TIME_LIMIT, BAD_INPUT, NODE_FAILED, COLLISION, ABORTED, RECORDER_FAILED, INTERFERENCE = range(8)
NAMES = {DOCKED: "docked", TIME_LIMIT: "time limit", BAD_INPUT: "bad input", NODE_FAILED: "node failed",
         COLLISION: "collision", ABORTED: "aborted", RECORDER_FAILED: "recorder failed",
         INTERFERENCE: "interference"}
SUPERVISOR = "supervisor"


class RunEnding:
    """The run's outcome as the launch learns it: ``code`` and ``reason`` of the first ending."""

    def __init__(self) -> None:
        self.code: int | None = None
        self.reason = ""
        self._registered = False

    def _set(self, code: int, reason: str) -> bool:
        if self.code is not None:
            return False
        self.code, self.reason = code, reason
        return True

    def bad_input(self, message: str) -> bool:
        """The launch's inputs were refused before any node started."""
        return self._set(BAD_INPUT, message)

    def process_exited(self, name: str, returncode: int | None, shutting_down: bool) -> bool:
        """A process of the launch exited; True when that ended the run (the launch must shut
        down).  The supervisor's code is the run's outcome; any other process that exits
        before it is a failed node (the recorder with its own code: a recorder failure); once
        the launch is shutting down (Ctrl-C) a first exit is an interrupted run.  So is a
        node's exit 0 before that: a node exits 0 only on its clean stop after SIGINT or
        SIGTERM, and a terminal's Ctrl-C signals every process of the group at once, so the
        recorder's clean exit could reach the launch before its own SIGINT did ("node
        failed", exit 3, in 1 of 4 interop runs)."""
        if self.code is not None:
            return False
        code = -1 if returncode is None else returncode
        if shutting_down:
            return self._set(TIME_LIMIT, "interrupted: the launch was shut down before the run ended")
        if name == SUPERVISOR:
            if code in NAMES:
                return self._set(code, f"the supervisor judged the run: {NAMES[code]}")
            return self._set(NODE_FAILED, f"the supervisor itself failed ({describe(code)})")
        if code == 0:
            return self._set(TIME_LIMIT, f"interrupted: '{name}' was stopped (exit 0 after a stop signal) "
                                         "before the run ended")
        if name == "recorder" and code == RECORDER_FAILED:
            return self._set(RECORDER_FAILED, "the recorder could not write its bag")
        return self._set(NODE_FAILED, f"'{name}' {describe(code)} before the run ended")

    def summary(self) -> str:
        """One line for the launch's log."""
        if self.code is None:
            return "the run did not end"
        return f"run outcome: {NAMES.get(self.code, '?')} (exit code {self.code}): {self.reason}"

    def exit_at_interpreter_end(self) -> None:
        """End the ``ros2 launch`` process with ``code`` (once, at interpreter exit, after
        the launch service has stopped every process): ``ros2 launch``'s own code is only
        0 or 1.  A docked run leaves the launch's own code (an error in the launch stays 1)."""
        if not self._registered:
            self._registered = True
            atexit.register(self._exit)

    def _exit(self) -> None:
        if not self.code:
            return
        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):
                stream.flush()
        os._exit(self.code)


def describe(returncode: int) -> str:
    """``exited with code 3`` or ``was killed by signal 9``."""
    return f"was killed by signal {-returncode}" if returncode < 0 else f"exited with code {returncode}"
