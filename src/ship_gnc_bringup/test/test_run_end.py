"""Where a graph run ends: in simulated time, whatever order its messages arrive in (a watcher
that fell behind a lockstep graph takes the newest mission state before hundreds of queued
ground truths).  Found as a loaded run of test_direct_and_lockstep_graph_give_the_same_run
that printed 'outcome: docked' for a run whose time limit (1800 s) came before docking (4390 s)."""

from __future__ import annotations

import shapely

from ship_gnc_bringup.run_end import RunEnd
from ship_gnc_run.outcome import EXIT_CODES, HullJudge

LAND_X = 1000.0  # land east of x = 1000 m; the 100 m x 20 m hull at x touches it from x = 950 m
STEP_S = 10.0


def run_end(time_limit_s: float = 1800.0, abort_hold_s: float = 600.0) -> RunEnd:
    land = shapely.box(LAND_X, -5000.0, LAND_X + 1000.0, 5000.0)
    return RunEnd(HullJudge(land, [], 100.0, 20.0), time_limit_s, abort_hold_s)


def feed(end: RunEnd, until_s: float, x_at=lambda t: 0.0) -> None:
    """Ground truths every step from t = 0 to ``until_s`` (heading east), as a probe takes them."""
    t = 0.0
    while t <= until_s:
        end.truth(t, x_at(t), 0.0, 0.0)
        t += STEP_S


def test_a_docked_state_stamped_after_the_time_limit_is_a_time_limit_whenever_it_arrives():
    end = run_end(time_limit_s=1800.0)
    end.mission("docked", 4390.0)  # taken first: its queue is short, the ground truths' long
    feed(end, 2160.0)
    assert (end.kind, end.ended_at_s) == ("time limit", 1800.0)
    assert end.outcome() == ("time limit", EXIT_CODES["time limit"])


def test_a_contact_before_the_docked_step_wins_over_a_docked_state_that_came_first():
    end = run_end()
    end.mission("docked", 600.0)
    feed(end, 700.0, x_at=lambda t: 960.0 if t >= 300.0 else 0.0)  # aground from t = 300 s
    assert (end.kind, end.ended_at_s) == ("contact", 300.0)
    outcome, code = end.outcome()
    assert outcome.startswith("collision") and code == EXIT_CODES["collision"]


def test_docked_counts_once_every_step_up_to_its_stamp_is_judged():
    end = run_end()
    end.mission("docked", 600.0)
    feed(end, 590.0)
    assert not end.ended  # the steps up to 600 s may still hold a contact
    end.truth(600.0, 0.0, 0.0, 0.0)
    assert (end.kind, end.ended_at_s) == ("docked", 600.0) and end.outcome() == ("docked", 0)
    end.truth(610.0, 960.0, 0.0, 0.0)  # the graph stepped on while it was being stopped: not judged
    assert end.outcome() == ("docked", 0)


def test_a_docked_state_after_its_step_ends_the_run_on_arrival():
    end = run_end()
    feed(end, 600.0)
    assert not end.ended
    end.mission("docked", 600.0)
    assert (end.kind, end.ended_at_s) == ("docked", 600.0)


def test_a_docked_step_whose_ground_truth_never_came_ends_at_the_next_one():
    end = run_end()
    feed(end, 590.0)
    end.mission("docked", 600.0)
    end.truth(610.0, 960.0, 0.0, 0.0)  # the truth of 600 s was lost; 610 s is after the end
    assert (end.kind, end.ended_at_s) == ("docked", 600.0)


def test_the_abort_hold_ends_on_the_step_it_is_complete_unless_the_time_limit_comes_first():
    end = run_end(time_limit_s=4000.0, abort_hold_s=600.0)
    end.mission("aborted", 500.0, since_s=500.0, reason="thrust authority: sway")
    feed(end, 1500.0)
    assert (end.kind, end.ended_at_s) == ("aborted", 1100.0)
    assert end.outcome() == ("aborted: thrust authority: sway", EXIT_CODES["aborted"])
    end = run_end(time_limit_s=1000.0, abort_hold_s=600.0)
    end.mission("aborted", 500.0, since_s=500.0, reason="thrust authority: sway")
    feed(end, 1500.0)
    assert (end.kind, end.ended_at_s) == ("time limit", 1000.0)


def test_a_contact_on_the_time_limit_step_is_a_collision():
    end = run_end(time_limit_s=500.0)
    feed(end, 600.0, x_at=lambda t: 960.0 if t >= 500.0 else 0.0)
    assert end.kind == "contact" and end.ended_at_s == 500.0


def test_a_fresh_status_is_one_that_arrives_after_everything_already_queued():
    """ship-gnc run stops the plant, then waits for one more MPC status so that the bag's
    statistics cover every step.  A status already queued at the probe (published while the
    plant still stepped, during the stop's wait) is not that one: the wait takes the queue
    first, and returns on a status that arrives after it."""
    from types import SimpleNamespace

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from ship_gnc_bringup.cli import _wait_for_fresh_status

    def status(steps: int) -> DiagnosticArray:
        return DiagnosticArray(status=[DiagnosticStatus(name="mpc: controller", message=str(steps))])

    diags = SimpleNamespace(messages=[status(10)])
    queued = [status(11), status(12)]  # arrived during the plant's stop, not taken yet
    later = [status(20)]  # published after the plant's last step

    def spin_pending(_timeout_s: float) -> None:
        diags.messages.extend(queued)
        queued.clear()

    def spin_once(_timeout_s: float) -> None:
        if queued:  # one queued message per spin, as rclpy takes them
            diags.messages.append(queued.pop(0))
        elif later:
            diags.messages.append(later.pop(0))

    mpc = SimpleNamespace(spec=SimpleNamespace(label="mpc"), alive=True)
    graph = SimpleNamespace(processes=[mpc], probe=SimpleNamespace(spin_pending=spin_pending, spin_once=spin_once))
    _wait_for_fresh_status(graph, diags, "mpc", timeout_s=5.0)
    assert diags.messages[-1].status[0].message == "20"


def test_a_missed_step_before_the_end_is_said_and_none_or_a_later_one_is_not():
    """ship-gnc run and the launch's supervisor say the same when the plant held a command."""
    from ship_gnc_bringup.run_end import missed_steps_warning

    values = {"missed_steps": "2", "first_missed_step_s": "2760.000", "sim_time_s": "3120.000"}
    warning = missed_steps_warning(values, 3120.0)
    assert warning is not None and warning.startswith("warning: the plant missed the step at t = 2760 s (2 missed")
    assert "not the deterministic one" in warning
    assert missed_steps_warning(values, 2750.0) is None  # missed only after the run's end
    assert missed_steps_warning({"missed_steps": "0", "sim_time_s": "3110.000"}, 3110.0) is None
    assert missed_steps_warning({}, 3110.0) is None
    assert missed_steps_warning({"first_missed_step_s": "garbled"}, 3110.0) is None
