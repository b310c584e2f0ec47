"""A sweep is safe to kill (issue 18, item 5), as real processes: SIGKILL of the command alone
(not its process group) leaves no fork server, worker or Dask process behind; SIGINT ends
it with exit 130, the table kept and valid, nothing left running; a disk error exits with the
recorder-failed code.  Every wait is on a condition with a deadline."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest

from ship_gnc_run.outcome import EXIT_RECORDER_FAILED

pytestmark = pytest.mark.graph  # starts processes

REPO = Path(__file__).resolve().parents[3]  # src/<package>/test/ -> the repository
STUDY = "open_water_quick"  # 24 short open-water cases: ~10 s and more on 2 workers
LEFT_DEADLINE_S = 20.0  # the kernel's parent-death signal and the pidfd lifeline act in milliseconds


def sweep_command(*args: str) -> list[str]:
    from ship_gnc_bringup.harness import executable_path

    return [str(executable_path("ship_gnc_bringup", "ship-gnc")), "sweep", *args]


def data_rows(table: Path) -> int:
    return max(table.read_text().count("\n") - 1, 0) if table.is_file() else 0


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, ppid, process group) of a live process, None when gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rfind(")") + 2:].split()
    return fields[0], int(fields[1]), int(fields[2])


def _start_time(pid: int) -> str:
    """The process's start time (clock ticks after boot), '' when gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    return text[text.rfind(")") + 2:].split()[19]


def living(pgid: int) -> list[int]:
    """Processes of process group ``pgid`` that are not zombies (a /proc scan: orphans
    reparented to init are found too)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None and stat[2] == pgid and stat[0] not in ("Z", "X"):
                found.append(int(entry.name))
    return found


def descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (by parent links in /proc)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None:
                children.setdefault(stat[1], []).append(int(entry.name))
    out, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.add(child)
            todo.append(child)
    return out


def wait_for(condition, deadline_s: float, what: str) -> None:
    deadline = time.monotonic() + deadline_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def start_sweep(out: Path, *options: str, preexec_fn=None) -> subprocess.Popen:
    # its own session: the test's own process group is never signalled, and every process the
    # sweep starts that stays in its group is found by the scan
    return subprocess.Popen(sweep_command(STUDY, "--out", str(out), "--no-figures", *options),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=preexec_fn)


def cleanup(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    for pid in living(proc.pid):
        os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("executor", [("--workers", "2"), ("--workers", "2", "--dask", "local")],
                         ids=["pool", "dask"])
def test_sigkill_of_the_sweep_alone_leaves_nothing_behind(tmp_path, executor):
    out = tmp_path / "out"
    proc = start_sweep(out, *executor)
    try:
        wait_for(lambda: data_rows(out / "results.csv") >= 1 or proc.poll() is not None, 180.0, "a first row")
        assert proc.poll() is None, proc.stderr.read()
        below = descendants(proc.pid)
        assert len(below) >= 2  # the workers (and the fork server, or the Dask workers)
        assert set(living(proc.pid)) >= below  # all in the sweep's process group
        proc.send_signal(signal.SIGKILL)  # the command only: no cleanup code of it runs
        proc.wait(10)
        wait_for(lambda: not living(proc.pid), LEFT_DEADLINE_S, f"the sweep's processes {living(proc.pid)} to end")
    finally:
        cleanup(proc)
    rows = pd.read_csv(out / "results.csv")
    assert len(rows) >= 1 and rows["case_id"].is_unique


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("when, target, executor", [
    ("after two rows", "command", ("--workers", "2")),
    ("after two rows", "group", ("--workers", "2")),  # a terminal's Ctrl-C: every process of the group
    ("at start-up", "command", ("--workers", "2")),
    ("launched ignoring SIGINT", "command", ("--workers", "2")),  # as `sweep &` in a script: SIG_IGN inherited
    ("after two rows", "group", ("--workers", "2", "--dask", "local")),
    ("after two rows", "sigterm", ("--workers", "2")),  # exit 143, the same stop
], ids=["pool-command", "pool-group", "pool-start-up", "pool-inherited-ignore", "dask-group", "pool-sigterm"])
def test_sigint_exits_130_keeps_the_table_and_leaves_nothing(tmp_path, when, target, executor):
    """SIGINT (or SIGTERM: 143) at several moments and to the command or its whole group."""
    out = tmp_path / "out"
    table = out / "results.csv"
    proc = start_sweep(out, *executor, preexec_fn=_ignore_sigint if "ignoring" in when else None)
    try:
        if when == "at start-up":  # the table exists before the pool has started
            wait_for(lambda: table.is_file() or proc.poll() is not None, 180.0, "the table")
        else:
            wait_for(lambda: data_rows(table) >= 2 or proc.poll() is not None, 180.0, "two rows")
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        if target == "group":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM if target == "sigterm" else signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == (143 if target == "sigterm" else 130), err
        assert "run the same command to resume" in err and "Traceback" not in err, err
        wait_for(lambda: not living(proc.pid), LEFT_DEADLINE_S, f"the sweep's processes {living(proc.pid)} to end")
    finally:
        cleanup(proc)
    rows = pd.read_csv(table)
    assert len(rows) < 24 and rows["case_id"].is_unique and (rows["outcome"] != "error").all()
    if when != "after two rows" or target != "command":
        return  # resumed once below (a whole run of the study)
    done = subprocess.run(sweep_command(STUDY, "--out", str(out), "--no-figures", "--workers", "2"),
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    after = pd.read_csv(table)
    assert len(after) == 24 and after["case_id"].is_unique
    assert f"{len(rows)} were already in the table" in done.stdout


def test_a_disk_error_exits_with_the_recorder_failed_code(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").symlink_to("/dev/full")  # every write fails with ENOSPC
    done = subprocess.run(sweep_command(STUDY, "--out", str(out), "--workers", "1"), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == EXIT_RECORDER_FAILED == 6, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "output failed" in lines[0] and "No space left" in lines[0], done.stderr
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where the output directory should be")
    done = subprocess.run(sweep_command(STUDY, "--out", str(blocked / "out"), "--workers", "1"), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == EXIT_RECORDER_FAILED, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def test_sigkill_of_a_graph_sweep_stops_its_runs_and_their_nodes(tmp_path):
    """--graph on the pool: each worker runs a case's ``ship-gnc run``, whose nodes are in
    sessions of their own (not the sweep's process group), so every process below the sweep
    is taken from /proc before the kill and each must end (the runs stop their nodes on the
    SIGINT of their parent-death signal; before, a pool worker's ignored SIGINT was inherited
    and the runs went on)."""
    study = tmp_path / "graph.yaml"
    scenario = REPO / "config" / "scenarios" / "open_water_step.yaml"
    study.write_text(f"sweep:\n  name: graph_kill\n  scenario: {scenario}\n"
                     "  base: {limits: {time_s: 600.0}}\n  grid: {current_speed_mps: [0.1, 0.2]}\n")
    proc = subprocess.Popen(sweep_command(str(study), "--graph", "--workers", "2", "--out", str(tmp_path / "out"),
                                          "--no-figures"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    below: set[int] = set()
    started: dict[int, str] = {}  # pid -> its start time: a pid reused by another process is not ours

    def note(pids: set[int]) -> None:
        below.update(pids)
        for pid in pids:
            started.setdefault(pid, _start_time(pid))
    try:
        def both_graphs_up() -> bool:
            note(descendants(proc.pid))
            runs = [p for p in below if " run " in _cmdline(p) and "ship-gnc" in _cmdline(p)]
            return proc.poll() is not None or (len(runs) == 2 and len(below) >= 2 + 2 + 2 * 5)
        wait_for(both_graphs_up, 300.0, "two graphs (pool, fork server, two ship-gnc run with five nodes each)")
        assert proc.poll() is None
        note(descendants(proc.pid))
        proc.kill()
        proc.wait(10)

        def alive() -> list[int]:
            return [p for p in below if (s := _stat(p)) is not None and s[0] not in ("Z", "X")]
        wait_for(lambda: not alive(), 90.0, "every process of the graph sweep to end")
    finally:
        cleanup(proc)
        for pid in below:
            if _stat(pid) is not None and _start_time(pid) == started.get(pid):
                os.kill(pid, signal.SIGKILL)
