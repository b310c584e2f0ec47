"""Runtime faults in a running `ship-gnc run`: a frozen node (SIGSTOP), a killed node
(SIGKILL, --no-report), SIGTERM to the command, a full disk, an unwritable bag, two graphs on one ROS domain and a
foreign /clock.  Each ends the run with its own outcome line and exit code (outcome.py).

Latencies are printed (the targets: frozen node named within 3 s, outcome line within 1 s
of a death, exit within 2 s with --no-report; ``bench/fault_latency.py`` repeats them); the
assertions use bounds far above them, since a loaded 2-core CI machine may be slow.
"""

from __future__ import annotations

import contextlib
import os
import re
import resource
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from fault_run import SHIP_GNC, FaultRun, foreign_run

from ship_gnc_bringup.harness import FORCE_DOMAIN_ENV, DomainLease, poll_until

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

REAL_TIME = ["--real-time", "100", "--no-report", "--progress-period", "0.5"]  # ~30 s of wall time to dock


def started(run: FaultRun) -> None:
    """Wait until the run steps (past start-up) so the fault hits a running graph."""
    run.wait_for_line("graph connected", 120.0)
    run.wait_for_line("to berth", 60.0)  # a progress line: sim time advances


@pytest.mark.parametrize("node", ["mpc", "plant"])
def test_a_frozen_node_is_named_and_the_graph_stops(tmp_path, node):
    run = FaultRun(["south_harbour", "--out", str(tmp_path / "run"), *REAL_TIME])
    try:
        started(run)
        frozen_at = run.signal_node(node, signal.SIGSTOP)
        code = run.wait(60.0)
    finally:
        run.kill()
    named_s = run.line_time("outcome:") - frozen_at
    print(f"\n{node} frozen (SIGSTOP): named after {named_s:.2f} s, exit after {run.exited_at - frozen_at:.2f} s "
          "(target: named within 3 s)")
    assert code == 3, run.output[-2000:]
    outcome = next(text for _, text in run.lines if text.startswith("outcome:"))
    assert f"node failed: '{node}' froze" in outcome
    assert named_s < 15.0  # the target is 3 s; the bound only catches a run that never names it
    # the frozen node was continued with its stop signal and exited cleanly, like the others
    exit_codes = next(text for _, text in run.lines if text.startswith("node exit codes:"))
    assert f"{node} 0" in exit_codes, exit_codes
    assert "Traceback" not in run.output


def test_a_killed_node_ends_the_run_at_once_with_no_report(tmp_path):
    run = FaultRun(["south_harbour", "--out", str(tmp_path / "run"), *REAL_TIME])
    try:
        started(run)
        killed_at = run.signal_node("mpc", signal.SIGKILL)
        code = run.wait(60.0)
    finally:
        run.kill()
    outcome_s, exit_s = run.line_time("outcome:") - killed_at, run.exited_at - killed_at
    print(f"\nmpc killed (SIGKILL): outcome line after {outcome_s:.2f} s, exit after {exit_s:.2f} s "
          "(targets 1 s and 2 s)")
    assert code == 3 and "node failed: 'mpc' exited early with code -9 (SIGKILL)" in run.output
    assert outcome_s < 10.0 and exit_s < 15.0
    assert not (tmp_path / "run" / "report.json").exists()  # --no-report


def running(pid: int) -> bool:
    """Whether process ``pid`` still runs (a zombie, exited but not yet reaped, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def test_sigterm_stops_every_node_cleanly_and_keeps_the_bag(tmp_path):
    """SIGTERM to ``ship-gnc run`` (a supervisor's stop) takes Ctrl-C's path: every node stopped
    by its SIGINT and exiting 0, the bag finalised, the run named interrupted, exit 1.  Before,
    the default action ended the command at once and left its five nodes running."""
    from diagnostic_msgs.msg import DiagnosticArray

    from ship_gnc_bag.bag_read import BagScan, read_bag

    out = tmp_path / "run"
    pids: dict[str, int] = {}
    args = ["open_water_step", "--out", str(out), "--real-time", "20", "--no-report", "--progress-period", "0.5"]
    with foreign_run(args) as (run, make_probe):
        try:
            started(run)
            pids = {label: run.node_pid(label) for label in ("plant", "guidance", "navigation", "mpc", "recorder")}
            # the recorder's own count of ground truths written past 2 before the signal: a progress
            # line past t = 30 s was not enough on a loaded machine (the recorder had written one)
            probe = make_probe()
            diags = probe.record("/diagnostics", DiagnosticArray)

            def recorded_truths() -> int:
                probe.spin_pending(0.05)
                counts = [int(kv.value) for m in diags.messages for st in m.status if st.name.startswith("recorder")
                          for kv in st.values if kv.key == "recorded /ship/ground_truth"]
                return max(counts, default=0)
            poll_until(lambda: recorded_truths() >= 2 or run.exited_at is not None, 120.0,
                       "the recorder's status counting 2 ground truths written")
            sent_at = time.monotonic()
            run.proc.send_signal(signal.SIGTERM)
            code = run.wait(60.0)
        finally:
            left = {label: pid for label, pid in pids.items() if running(pid)}
            for pid in left.values():  # (only when the test failed: the command could not stop them)
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
    print(f"\nSIGTERM: exit {code} after {run.exited_at - sent_at:.1f} s; {run.output.splitlines()[-2:]}")
    assert not left, f"still running after ship-gnc run exited: {left}\n{run.output[-2000:]}"
    assert code == 1, run.output[-3000:]
    assert "interrupted by SIGTERM: stopping every node" in run.output
    assert re.search(r"^outcome: time limit \(interrupted by SIGTERM\); \d+ s simulated", run.output, re.M), run.output
    assert "node exit codes: plant 0, guidance 0, navigation 0, mpc 0, recorder 0" in run.output, run.output
    assert "Traceback" not in run.output
    scan = BagScan(out / "bag")
    truths = sum(1 for _ in read_bag(out / "bag", scan, topics={"/ship/ground_truth"}))
    assert truths >= 2 and not scan.truncated, scan  # finalised: summary and footer read
    assert (out / "bag" / "metadata.yaml").is_file()
    info = yaml.safe_load((out / "ship_gnc_run.yaml").read_text())
    assert info["outcome"] == "time limit" and info["interrupted_by"] == "SIGTERM"


@contextlib.contextmanager
def small_filesystem(path: Path, size: str, read_only: bool = False):
    """A tmpfs of ``size`` at ``path`` (root only); yields False where mounting is refused."""
    path.mkdir(parents=True, exist_ok=True)
    options = f"size={size}" + (",ro" if read_only else "")
    mounted = os.geteuid() == 0 and subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                                                   capture_output=True).returncode == 0
    try:
        yield mounted
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(path)], check=False)


def file_size_limit(limit_bytes: int):
    """preexec_fn: every file the run and its nodes write stops at ``limit_bytes`` (EFBIG)."""
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return apply


def test_a_full_disk_ends_with_recorder_failed_and_the_bag_recovers(tmp_path):
    disk = tmp_path / "disk"
    with small_filesystem(disk, "1m") as mounted:
        out = (disk if mounted else tmp_path) / "run"
        argv = [str(SHIP_GNC), "run", "south_harbour", "--out", str(out), "--progress-period", "100"]
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        # without a mount: the same failure from a 1 MB file size limit (Python ignores SIGXFSZ)
        done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600,
                              preexec_fn=None if mounted else file_size_limit(1 << 20))
        print(f"\n{'1 MB tmpfs' if mounted else '1 MB RLIMIT_FSIZE'}: {done.stdout[-600:]}")
        assert done.returncode == 6, done.stdout[-2000:] + done.stderr[-2000:]
        outcome = next(line for line in done.stdout.splitlines() if line.startswith("outcome:"))
        reason = "disk full (ENOSPC)" if mounted else "file size limit reached (EFBIG)"
        assert outcome.startswith(f"outcome: recorder failed: {reason} writing {out / 'bag'}")
        assert "Traceback" not in done.stdout + done.stderr
        assert "Traceback" not in (out / "logs" / "recorder.log").read_text()
        recovered = tmp_path / "recovered"
        again = subprocess.run([str(SHIP_GNC), "recover", str(out / "bag" / "bag_0.mcap"), "--out", str(recovered)],
                               capture_output=True, text=True, env=env, timeout=120)
    assert again.returncode == 0, again.stdout + again.stderr
    count = int(again.stdout.split("recovered ")[1].split()[0])
    assert count > 100, again.stdout  # what the recorder wrote before the disk was full
    from ship_gnc_bag.bag_read import read_bag

    assert sum(1 for _ in read_bag(recovered, topics={"/ship/ground_truth"})) > 10


def test_an_unwritable_bag_directory_is_a_recorder_failure(tmp_path):
    out = tmp_path / "run"
    with small_filesystem(out / "bag", "64k", read_only=True) as mounted:
        if not mounted:  # as a user, a directory without write permission does the same
            (out / "bag").chmod(0o500)
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        done = subprocess.run([str(SHIP_GNC), "run", "south_harbour", "--out", str(out), "--no-report"],
                              capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 6, done.stdout[-2000:] + done.stderr[-2000:]
    said = done.stdout[-2000:] + done.stderr[-2000:]
    assert "outcome: recorder failed: cannot create the bag in" in done.stdout, said
    assert "Traceback" not in done.stdout + done.stderr


def test_two_graphs_on_one_domain_the_second_stops_with_interference(tmp_path):
    """The second graph finds the first before its own nodes publish, and stops (exit 7)."""
    lease = DomainLease()  # a free id, shared on purpose by both runs below
    try:
        env = {FORCE_DOMAIN_ENV: str(lease.domain_id)}
        first = FaultRun(["south_harbour", "--out", str(tmp_path / "first"), *REAL_TIME], env=env)
        second = None
        try:
            started(first)
            second = FaultRun(["dogleg_channel", "--out", str(tmp_path / "second"), "--no-report"], env=env)
            second_code = second.wait(120.0)
            # the first graph goes on: it keeps stepping after the second one stopped
            stopped_at = second.exited_at
            first.wait_for_line("to berth", 60.0)
            poll_until(lambda: any(t > stopped_at + 1.0 and "to berth" in text for t, text in first.lines)
                       or first.exited_at is not None, 60.0, "a progress line of the first graph")
            # seen going on: stopped the way a user stops it (Ctrl-C), not sailed to the berth
            if first.exited_at is None:
                first.proc.send_signal(signal.SIGINT)
            first_code = first.wait(120.0)
        finally:
            first.kill()
            if second is not None:
                second.kill()
    finally:
        lease.release()
    print(f"\nsecond graph: {second.output.splitlines()[-3:]}")
    both = f"first:\n{first.output[-1500:]}\nsecond:\n{second.output[-1500:]}"
    assert second_code == 7, both
    assert "outcome: interference: " in second.output and f"ROS_DOMAIN_ID {lease.domain_id}" in second.output
    # the second stopped before its nodes published: the first never saw a foreign publisher
    # (its own outcome, docked or not, depends on how loaded the machine is at 100x real time)
    assert "interference" not in first.output and "node failed" not in first.output, both
    assert first_code in (0, 1), both  # docked, or interrupted by the Ctrl-C above (every node stopped)
    assert any(t > stopped_at and "to berth" in text for t, text in first.lines), both


def test_a_foreign_clock_stops_the_run_with_interference(tmp_path):
    from rosgraph_msgs.msg import Clock

    with foreign_run(["south_harbour", "--out", str(tmp_path / "run"), *REAL_TIME]) as (run, make_probe):
        started(run)
        probe = make_probe()
        publisher = probe.node.create_publisher(Clock, "/clock", 1)
        appeared = time.monotonic()
        while run.exited_at is None and time.monotonic() < appeared + 60.0:
            publisher.publish(Clock())
            probe.spin_once(0.05)
        code = run.wait(60.0)
    print(f"\nforeign /clock: stopped {run.line_time('outcome:') - appeared:.2f} s after it appeared")
    assert code == 7, run.output[-2000:]
    assert "outcome: interference: /clock has a publisher in another process" in run.output
