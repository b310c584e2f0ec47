"""Which periodic statuses a node sends while the simulation has not started (no rclpy).

Every node publishes its status on ``/diagnostics`` on a wall-clock timer (its heartbeat).
Before the first step the sim clock reads 0, and every status of that start-up, seconds of
wall time at the heartbeat's period, is stamped and recorded at t = 0: a rosbag2 bag of a
launch held 66 of them at one instant, which ``ros2 bag play`` then published in one burst
(lost to its keep-last queues and to subscribers not yet matched).  A node whose clock has
not run yet has no sim time to stamp a status with (an MPC that had not yet heard ``/clock``
stamped 0 a status the recorder logged at 15 s).  So, while the clock reads 0:

* ``hold_until_started`` (the plant, guidance, navigation, the MPC): no status goes out,
  except one that says something new and is not OK (a problem is never held back);
* otherwise (the recorder, whose subscriptions' matches are the start-up handshake
  ``ship-gnc run`` waits on): a status goes out only when it says something new, or after
  :data:`KEEP_ALIVE_S` without one (a late subscriber still hears it).

From the first step on, every period as before.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable

KEEP_ALIVE_S = 1.0  # wall s between two equal statuses while the clock reads 0
OK_LEVEL = 0  # diagnostic_msgs/DiagnosticStatus.OK


class StatusGate:
    """``allow(signature)``: whether to publish a status now (see the module).

    ``started()`` says whether the simulation has begun (e.g. the node's clock reads > 0);
    ``signature`` is what makes two statuses equal (:func:`status_signature`: level first).
    """

    def __init__(self, started: Callable[[], bool], keep_alive_s: float = KEEP_ALIVE_S,
                 monotonic: Callable[[], float] = time.monotonic, hold_until_started: bool = False) -> None:
        self.started, self.keep_alive_s, self.monotonic = started, keep_alive_s, monotonic
        self.hold_until_started = hold_until_started
        self._last: Hashable | None = None
        self._sent_at = -float("inf")
        self.held = 0  # statuses not sent during start-up

    def allow(self, signature: Hashable) -> bool:
        """True: publish this status (and remember it)."""
        now = self.monotonic()
        if self.started():
            send = True
        elif self.hold_until_started:
            send = signature != self._last and _level(signature) != OK_LEVEL
        else:
            send = signature != self._last or now - self._sent_at >= self.keep_alive_s
        if send:
            self._last, self._sent_at = signature, now
            return True
        self.held += 1
        return False


def _level(signature: Hashable) -> int:
    """The level of a :func:`status_signature` (OK for any other signature)."""
    return signature[0] if isinstance(signature, tuple) and signature and isinstance(signature[0], int) else OK_LEVEL


def status_signature(level: int | bytes, message: str, values: dict[str, str]) -> tuple:
    """What a status says, hashable: equal statuses have equal signatures (``level`` as
    diagnostic_msgs gives it, a byte, or an int)."""
    level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
    return level, str(message), tuple(sorted((str(k), str(v)) for k, v in values.items()))
