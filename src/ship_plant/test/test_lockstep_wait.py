"""The lockstep plant's wait for a command (ship_plant.lockstep_wait), on a fake clock: the
graph's delay is bounded, time in which the plant's own process did not run is not."""

from __future__ import annotations

import math

from ship_plant.lockstep_wait import HELD_UP_S, wait_for_command


class FakeLoop:
    """A clock and a spin: a spin returns when the command has arrived (``arrives_at``; one
    that arrived earlier is waiting in the queue), else after the time asked; after spin k the
    process is descheduled for ``held_up[k]`` seconds (a loaded machine)."""

    def __init__(self, arrives_at: float, held_up: dict[int, float] | None = None) -> None:
        self.now = 0.0
        self.arrives_at = arrives_at
        self.held_up = held_up or {}
        self.spins = 0
        self.got = False
        self.republished: list[float] = []

    def spin_once(self, timeout_s: float) -> None:
        if self.arrives_at <= self.now + timeout_s:
            self.got = True
            self.now = max(self.arrives_at, self.now)
        else:
            self.now += timeout_s
        self.now += self.held_up.get(self.spins, 0.0)
        self.spins += 1

    def wait(self, timeout_s: float, republish_s: float = 0.25) -> bool:
        return wait_for_command(lambda: self.got, self.spin_once, lambda: self.republished.append(self.now),
                                lambda: True, timeout_s, republish_s, clock=lambda: self.now)


def test_a_command_within_the_window_is_taken_and_republishing_goes_on_meanwhile():
    loop = FakeLoop(arrives_at=1.6)
    assert loop.wait(2.0) is True and loop.now == 1.6
    assert loop.republished == [0.25, 0.5, 0.75, 1.0, 1.25, 1.5]


def test_a_graph_later_than_the_window_is_a_missed_step_at_the_deadline():
    loop = FakeLoop(arrives_at=2.5)
    assert loop.wait(2.0) is False and loop.now == 2.0


def test_time_the_plant_itself_was_held_up_does_not_count_against_the_graph():
    """The command came 0.3 s after the measurement, while the plant's process, its spin just
    ended, did not run for 3 s (a loaded machine): the deadline passed meanwhile with the
    command in the queue.  It is taken, not called missed (the plant would have held the last
    command, and the lockstep run would no longer be the deterministic one)."""
    loop = FakeLoop(arrives_at=0.3, held_up={0: 3.0})
    assert loop.wait(2.0) is True and loop.now == 3.25
    # a graph that is late while the plant runs is still bounded, the hold-up added on
    late = FakeLoop(arrives_at=10.0, held_up={2: 3.0})
    assert late.wait(2.0) is False and math.isclose(late.now, 2.0 + 3.0)


def test_overhead_below_the_hold_up_threshold_is_not_credited():
    """A spin's own overhead is no hold-up: the window stays the window."""
    loop = FakeLoop(arrives_at=10.0, held_up={k: 0.5 * HELD_UP_S for k in range(100)})
    assert loop.wait(2.0) is False and 2.0 <= loop.now <= 2.0 + 0.5 * HELD_UP_S + 1e-9


def test_the_first_command_is_waited_for_without_limit():
    loop = FakeLoop(arrives_at=600.0)
    assert loop.wait(math.inf) is True and loop.now == 600.0
