"""Which periodic statuses a node sends while the simulation has not started (no rclpy).

Every node publishes its status on ``/diagnostics`` on a wall-clock timer (its heartbeat).
Before the first step the sim clock reads 0, and every status of that start-up, seconds of
wall time at the heartbeat's period, is stamped and recorded at t = 0: a rosbag2 bag of a
launch held 66 of them at one instant, which ``ros2 bag play`` then published in one burst
(lost to its keep-last queues and to subscribers not yet matched).  While the clock reads 0
a status goes out only when it says something new, or after :data:`KEEP_ALIVE_S` without one
(a late subscriber, e.g. a harness waiting for the recorder, still hears it); from the
first step on, every period as before.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable

KEEP_ALIVE_S = 1.0  # wall s between two equal statuses while the clock reads 0


class StatusGate:
    """``allow(signature)``: whether to publish a status now (see the module).

    ``started()`` says whether the simulation has begun (e.g. the node's clock reads > 0);
    ``signature`` is what makes two statuses equal (level, message, values).
    """

    def __init__(self, started: Callable[[], bool], keep_alive_s: float = KEEP_ALIVE_S,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        self.started, self.keep_alive_s, self.monotonic = started, keep_alive_s, monotonic
        self._last: Hashable | None = None
        self._sent_at = -float("inf")
        self.held = 0  # statuses not sent during start-up

    def allow(self, signature: Hashable) -> bool:
        """True: publish this status (and remember it)."""
        now = self.monotonic()
        if self.started() or signature != self._last or now - self._sent_at >= self.keep_alive_s:
            self._last, self._sent_at = signature, now
            return True
        self.held += 1
        return False


def status_signature(level: int | bytes, message: str, values: dict[str, str]) -> tuple:
    """What a status says, hashable: equal statuses have equal signatures (``level`` as
    diagnostic_msgs gives it, a byte, or an int)."""
    level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
    return level, str(message), tuple(sorted((str(k), str(v)) for k, v in values.items()))
