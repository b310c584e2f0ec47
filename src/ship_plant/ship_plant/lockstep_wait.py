"""The lockstep plant's wait for a step's command, without rclpy (the node passes its spin).

``lockstep_wait_timeout_s`` bounds how long the *graph* may take to answer a step.  Time in
which the plant's own process did not run -- held up by a loaded machine: a spin that came
back far later than it was asked to -- is not the graph being late, and is not counted:
without that, a plant descheduled past its deadline while the command already waited in
its queue called the step missed, held the last command, and the lockstep run was no longer
the deterministic one (the direct run's twin).
"""

from __future__ import annotations

import time
from collections.abc import Callable

# a spin that returns this much (wall s) later than its timeout: this process was held up
# (far above a spin's own overhead, well below any lockstep_wait_timeout_s worth setting)
HELD_UP_S = 0.1


def wait_for_command(received: Callable[[], bool], spin_once: Callable[[float], None],
                     republish: Callable[[], None], ok: Callable[[], bool], timeout_s: float,
                     republish_s: float, clock: Callable[[], float] = time.monotonic,
                     held_up_s: float = HELD_UP_S) -> bool:
    """Spin until ``received()`` (True) or until the graph has had ``timeout_s`` of wall time
    (``math.inf``: no limit) while this process ran (False); ``republish()`` every
    ``republish_s`` meanwhile.  Also returns (``received()``) when ``ok()`` turns False."""
    start = clock()
    deadline = start + timeout_s
    next_republish = start + republish_s
    due_back = start  # when control should be back here at the latest
    while ok() and not received():
        now = clock()
        late = now - due_back
        if late > held_up_s:  # this process did not run meanwhile: not the graph's delay
            deadline += late
        if now >= deadline:
            break
        if now >= next_republish:
            republish()
            next_republish = now + republish_s
        wait_s = min(deadline, next_republish) - now
        due_back = now + wait_s
        spin_once(wait_s)
    return received()
