"""Start-up statuses: before the first step only news (or a keep-alive) goes out, so a bag
does not hold a flood of identical statuses at t = 0; from the first step on, every one."""

from __future__ import annotations

from ship_gnc_common.status_gate import StatusGate, status_signature


def test_before_the_first_step_only_changes_and_keep_alives_pass_then_everything():
    now = [0.0]
    started = [False]
    gate = StatusGate(lambda: started[0], keep_alive_s=1.0, monotonic=lambda: now[0])
    same = status_signature(0, "ok", {"steps": "0"})
    sent = []
    for tick in range(50):  # 5 s of start-up at a 0.1 s heartbeat
        now[0] = 0.1 * tick
        signature = status_signature(0, "ok", {"steps": "0", "matched": "1" if tick >= 25 else "0"})
        sent.append(gate.allow(signature))
    # the first, the change at tick 25, and one keep-alive a second after the last one sent
    assert [tick for tick, ok in enumerate(sent) if ok] == [0, 10, 20, 25, 35, 45] and gate.held == 44
    started[0] = True
    assert all(gate.allow(same) for _ in range(10))


def test_signatures_compare_what_a_status_says():
    assert status_signature(1, "x", {"a": "1", "b": "2"}) == status_signature(1, "x", {"b": "2", "a": "1"})
    assert status_signature(1, "x", {"a": "1"}) != status_signature(2, "x", {"a": "1"})
    assert status_signature(b"\x01", "x", {}) == status_signature(1, "x", {})  # DiagnosticStatus.WARN
    assert status_signature(1, "x", {"a": "1"}) != status_signature(1, "x", {"a": "2"})


def test_a_node_that_holds_until_started_sends_only_news_that_is_not_ok_before_its_clock_runs():
    """The plant, guidance, navigation and the MPC have no sim time to stamp a status with
    before their clock runs: nothing then, unless it is a new problem (never held back)."""
    now = [0.0]
    started = [False]
    gate = StatusGate(lambda: started[0], keep_alive_s=1.0, monotonic=lambda: now[0], hold_until_started=True)
    ok = status_signature(0, "ok", {"steps": "0"})
    warn = status_signature(b"\x01", "inputs rejected", {"rejected": "1"})
    sent = []
    for tick in range(40):  # 4 s of start-up at a 0.1 s heartbeat: OK, then a rejection from tick 20 on
        now[0] = 0.1 * tick
        sent.append(gate.allow(warn if tick >= 20 else ok))
    assert [tick for tick, ok_ in enumerate(sent) if ok_] == [20] and gate.held == 39  # no keep-alive either
    assert not gate.allow(ok)  # back to OK: nothing new to warn about
    started[0] = True
    assert all(gate.allow(ok) for _ in range(5))
