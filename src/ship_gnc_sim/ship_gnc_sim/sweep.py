"""Running a sweep: case runners (direct, graph), executors (process pool, Dask), the
append-only result table that lets an interrupted sweep resume, and a progress line.

A case runner is any picklable callable ``Case -> row`` (a flat dict of the table's
columns).  ``run_case_direct`` runs the case in this process through
``ship_gnc_sim.direct.run_direct``; ``GraphRunner`` runs it as ``ship-gnc run`` does,
five processes and a bag, and reads the run's ``report.json`` (it parses no output).
Executors only map a runner over cases and yield rows as they finish, so the process pool
and a Dask cluster run exactly the same function on exactly the same cases.
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import yaml

from ship_gnc_common.errors import ConfigError
from ship_gnc_sim.sweep_study import AXES, Case, Study, merged_scenario

CaseRunner = Callable[[Case], dict]

ERROR = "error"  # the runner raised: not an outcome of the run, the message is in 'error'
RESULT_COLUMNS = (
    "outcome", "exit_code", "sim_s", "wall_s", "cpu_s", "time_to_dock_s", "final_position_error_m",
    "final_heading_error_deg", "min_hull_clearance_m", "energy_j", "saturated_surge", "saturated_sway",
    "saturated_yaw", "max_slack", "waypoint_switches", "worker_pid", "worker_cases", "worker_rss_mb",
    "worker_peak_rss_mb", "error",
)
REPORT_FIELDS = ("time_to_dock_s", "final_position_error_m", "final_heading_error_deg", "min_hull_clearance_m",
                 "energy_j", "max_slack", "waypoint_switches")
CURRENT_COLUMNS = ("current_speed_mps", "current_toward_deg")  # always there: the envelope figures' axes
_cases_in_this_process = 0


def table_columns(study: Study) -> list[str]:
    """The result table's header: index, id, the study's hash, the axes, the effective
    current, the results."""
    extra = [c for c in CURRENT_COLUMNS if c not in study.axes]
    return ["index", "case_id", "study", *study.axes, *extra, *RESULT_COLUMNS]


def _worker_memory() -> dict:
    """This process's current and peak resident set (MB) and how many cases it has run."""
    import psutil

    global _cases_in_this_process
    _cases_in_this_process += 1
    rss = psutil.Process().memory_info().rss / 2**20
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10  # kB on Linux
    return {"worker_pid": os.getpid(), "worker_cases": _cases_in_this_process,
            "worker_rss_mb": round(rss, 1), "worker_peak_rss_mb": round(peak, 1)}


def result_row(case: Case, outcome: str, exit_code: int, report: Mapping | None, sim_s: float | None,
               wall_s: float | None, error: str = "", cpu_s: float | None = None) -> dict:
    """One table row from what a run produced (report fields absent in the report stay empty).
    ``cpu_s``: the CPU seconds the case took (all its processes), which unlike its wall time
    does not grow with what else the machine runs."""
    report = dict(report or {})
    current = (merged_scenario(case).get("disturbances") or {}).get("current") or {}
    row: dict[str, Any] = {"index": case.index, "case_id": case.case_id, **case.values}
    row.setdefault("current_speed_mps", float(current.get("speed_mps", 0.0)))
    row.setdefault("current_toward_deg", float(current.get("set_toward_deg", 0.0)))
    saturated = report.get("saturated_share") or [None, None, None]
    row.update({"outcome": outcome, "exit_code": exit_code, "sim_s": sim_s, "wall_s": wall_s, "cpu_s": cpu_s,
                **{k: report.get(k) for k in REPORT_FIELDS},
                "saturated_surge": saturated[0], "saturated_sway": saturated[1], "saturated_yaw": saturated[2],
                "error": error.replace("\n", " ")[:300]})
    row.update(_worker_memory())
    return row


def run_case_direct(case: Case) -> dict:
    """The case through the direct simulator (one process, same objects as the graph)."""
    from ship_gnc_run.outcome import BAD_INPUT, EXIT_CODES
    from ship_gnc_sim.direct import run_direct

    started, cpu = time.monotonic(), time.process_time()
    try:
        result = run_direct(case.scenario, case.overrides)
    except ConfigError as exc:
        return result_row(case, BAD_INPUT, EXIT_CODES[BAD_INPUT], None, None, time.monotonic() - started, str(exc),
                          time.process_time() - cpu)
    except Exception as exc:  # noqa: BLE001 - one case's failure is a row, not the end of the sweep
        return result_row(case, ERROR, -1, None, None, time.monotonic() - started, f"{type(exc).__name__}: {exc}",
                          time.process_time() - cpu)
    return result_row(case, result.outcome, result.exit_code, result.report, result.sim_s, result.wall_s,
                      cpu_s=time.process_time() - cpu)


def _outcome_of_exit(code: int) -> str:
    """The outcome named by ``ship-gnc run``'s exit code (contract 8), for a run without a
    report that names it."""
    try:
        from ship_gnc_run.outcome import EXIT_CODES
    except ImportError:  # before the outcome table exists
        EXIT_CODES = {"docked": 0, "time limit": 1, "bad input": 2, "node failed": 3}  # noqa: N806
    names = {v: k for k, v in EXIT_CODES.items()}
    return names.get(code, f"exit {code}")


@dataclass(frozen=True)
class GraphRunner:
    """The case through ``ship-gnc run``'s processes (the reference transport).

    Writes the case's scenario file under ``out/cases/<index>_<id>/``, runs ``ship-gnc run``
    on it there, and reads the outcome and figures from the run's ``report.json`` (and its
    exit code); the run's output is kept in ``run.log`` and never parsed.
    """

    out: str
    extra_args: tuple[str, ...] = ()
    wall_timeout_s: float = 3600.0

    def case_dir(self, case: Case) -> Path:
        return Path(self.out) / "cases" / f"{case.index:06d}_{case.case_id}"

    def __call__(self, case: Case) -> dict:
        from ship_gnc_common.executables import executable_path

        started = time.monotonic()
        case_dir = self.case_dir(case)
        if case_dir.exists():  # left by an interrupted attempt: that run did not finish
            shutil.rmtree(case_dir)
        case_dir.mkdir(parents=True)
        scenario_file = case_dir / "scenario.yaml"
        scenario_file.write_text(yaml.safe_dump({"scenario": merged_scenario(case)}, sort_keys=False))
        run_dir = case_dir / "run"
        argv = [str(executable_path("ship_gnc_bringup", "ship-gnc")), "run", str(scenario_file), "--out",
                str(run_dir), "--progress-period", "3600", "--wall-timeout", str(self.wall_timeout_s),
                *self.extra_args]
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        from ship_gnc_sim import sweep_worker

        with open(case_dir / "run.log", "w") as log:
            child = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env,
                                     preexec_fn=sweep_worker.child_death_signal(signal.SIGINT))
            sweep_worker._children.add(child)  # stopped by the worker's lifeline if the sweep dies
            try:
                code = child.wait()
            finally:
                sweep_worker._children.discard(child)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)  # ship-gnc run and the nodes it waited for
        cpu_s = after.ru_utime + after.ru_stime - children.ru_utime - children.ru_stime
        report_file = run_dir / "report.json"
        report = json.loads(report_file.read_text()) if report_file.is_file() else {}
        outcome = report.get("outcome") or _outcome_of_exit(code)
        sim_s = report.get("duration_s")
        error = "" if report_file.is_file() else f"no report.json (see {case_dir / 'run.log'})"
        return result_row(case, str(outcome), code, report, sim_s, time.monotonic() - started, error, cpu_s)


# Each worker is one case at a time: a BLAS thread pool per worker only adds threads that
# spin while the other workers want the cores (Dask's nanny sets the same for its workers).
SINGLE_THREADED = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def _start_fork_server() -> multiprocessing.context.BaseContext:
    """The fork server the pool's workers come from, started (once per process) with
    single-threaded BLAS unless the user set those variables; this process's own
    environment is left as it was.  It loads :mod:`ship_gnc_sim.sweep_worker` (the
    direct simulator and numba's compiled RK4) once, so each worker forks with them loaded
    instead of loading them before its first case."""
    import multiprocessing.forkserver

    from ship_gnc_sim.sweep_worker import SWEEP_PID_ENV

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["ship_gnc_sim.sweep", "ship_gnc_sim.sweep_worker"])
    extra = {**SINGLE_THREADED, SWEEP_PID_ENV: str(os.getpid())}  # the fork server dies with this process
    saved = {name: os.environ.get(name) for name in extra}
    os.environ.update({k: v for k, v in extra.items() if saved[k] is None or k == SWEEP_PID_ENV})
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    return context


def run_pool(cases: Iterable[Case], runner: CaseRunner, workers: int) -> Iterator[dict]:
    """Rows of ``runner`` over ``cases`` on a local process pool, in the order they finish.

    Workers start from a fork server (no threads of this process are copied) and end with
    this process however it ends (``sweep_worker.end_with``).  A runner that raises makes an
    ``error`` row; a worker process that dies ends the sweep with an error (the rows finished
    so far are in the table: running again resumes).  On an interrupt (Ctrl-C) or when the
    consumer stops, the cases not started are dropped and the workers are killed (what they
    were running would only be thrown away), without waiting on the pool's threads.
    """
    from concurrent.futures.process import BrokenProcessPool

    from ship_gnc_sim.sweep_worker import worker_init

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_start_fork_server(), initializer=worker_init,
                               initargs=(os.getpid(),))
    finished = False
    try:
        futures = {pool.submit(runner, case): case for case in cases}
        for future in as_completed(futures):
            try:
                row = future.result()
            except BrokenProcessPool:
                raise RuntimeError("a worker process died; the finished cases are in the table, "
                                   "run the sweep again to resume") from None
            except Exception as exc:  # noqa: BLE001 - the runner raised: one row, the sweep goes on
                row = _error_row(futures[future], exc)
            yield row
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:  # interrupted, a broken pool, or the consumer stopped
            processes = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.kill()
            for process in processes:
                process.join(5.0)


def _error_row(case: Case, exc: BaseException) -> dict:
    row = {"index": case.index, "case_id": case.case_id, **case.values, "outcome": ERROR, "exit_code": -1,
           "error": f"{type(exc).__name__}: {exc}"[:300]}
    return row


DASK_SCHEMES = ("tcp", "tls", "inproc", "ws", "wss", "ucx")
DASK_CONNECT_TIMEOUT_S = 10.0
_DASK_ADDRESS = re.compile(r"(?P<scheme>[a-z]+)://(?P<host>[A-Za-z0-9.\-_\[\]:]+?)(:(?P<port>[0-9]{1,5}))?/?")


def check_dask_address(address: str) -> None:
    """``local`` or ``SCHEME://HOST[:PORT]`` with a scheme Dask speaks; ConfigError otherwise."""
    if address == "local":
        return
    match = _DASK_ADDRESS.fullmatch(address)
    if match is None or match["scheme"] not in DASK_SCHEMES or (match["port"] and not 0 < int(match["port"]) < 65536):
        shown = address.encode("ascii", "backslashreplace").decode()[:80]
        raise ConfigError("--dask", "dask", f"{shown!r} is not 'local' or a scheduler address "
                          f"SCHEME://HOST:PORT with SCHEME one of {', '.join(DASK_SCHEMES)}")


def run_dask(cases: Iterable[Case], runner: CaseRunner, address: str, workers: int) -> Iterator[dict]:
    """The same rows on a Dask distributed cluster: ``address`` of a scheduler, or ``local``
    for a LocalCluster of ``workers`` single-threaded worker processes."""
    import logging

    from distributed import Client, LocalCluster
    from distributed import as_completed as dask_completed

    from ship_gnc_sim.sweep_worker import SweepLifeline

    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
        client.register_plugin(SweepLifeline(os.getpid()))  # its workers end with this process
    else:
        check_dask_address(address)
        try:
            client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise ConfigError("--dask", "dask", f"no Dask scheduler answered at {address} within "
                              f"{DASK_CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}: {exc})") from None
    try:
        cases = list(cases)
        futures = client.map(runner, cases, pure=False)
        by_key = {f.key: c for f, c in zip(futures, cases)}
        for future in dask_completed(futures):
            try:
                row = future.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker or a raising runner: one row
                row = _error_row(by_key[future.key], exc)
            future.release()
            yield row
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class OutputError(Exception):
    """The sweep's output (table, summary, figures) could not be written: a disk error, not a
    bad study (``ship-gnc sweep`` exits with the recorder-failed code)."""


NUMBER_COLUMNS = ("exit_code", "sim_s", "wall_s", "cpu_s", "time_to_dock_s", "final_position_error_m",
                  "final_heading_error_deg", "min_hull_clearance_m", "energy_j", "saturated_surge",
                  "saturated_sway", "saturated_yaw", "max_slack", "waypoint_switches", "worker_pid",
                  "worker_cases", "worker_rss_mb", "worker_peak_rss_mb")
_HASH = re.compile(r"[0-9a-f]{16}")


@dataclass
class TableScan:
    """What a table holds, line by line: the rows kept (one per case, the first), and the
    lines skipped with why (a garbage or duplicated row is never counted)."""

    header: list[str]
    kept: dict[str, tuple[int, list[str]]]  # case id -> (line number, cells)
    skipped: list[tuple[int, str]]  # (line number, why)
    earlier: int = 0  # kept rows written by an earlier version of the study (another study hash)
    foreign: list[tuple[int, str]] = field(default_factory=list)  # well-formed rows of another study

    def message(self, path: Path) -> str:
        """One line on what was skipped, or ''."""
        if not self.skipped:
            return ""
        shown = "; ".join(f"line {n}: {why}" for n, why in self.skipped[:3])
        more = f"; and {len(self.skipped) - 3} more" if len(self.skipped) > 3 else ""
        return f"{path}: {len(self.skipped)} lines skipped, not counted ({shown}{more})"


def _cells(line: str) -> list[str]:
    """One CSV line's cells (an unterminated quote ends at the line's end)."""
    try:
        return next(csv.reader([line]), [])
    except csv.Error:
        return []


def _row_problem(cells: list[str], columns: list[str]) -> str | None:
    """Why a line of the table is not a row of it, or None (checks only the form)."""
    if len(cells) != len(columns):
        return f"{len(cells)} fields, not {len(columns)}"
    row = dict(zip(columns, cells))
    if not row["index"].isdigit():
        return f"index {row['index'][:20]!r} is not a case number"
    if not row["case_id"]:
        return "no case id"
    if not row.get("outcome", "x"):
        return "no outcome"
    for name in NUMBER_COLUMNS:
        text = row.get(name, "")
        if text:
            try:
                float(text)
            except ValueError:
                return f"{name} {text[:20]!r} is not a number"
    return None


def scan_table(text: str, columns: list[str], study: Study | None = None) -> TableScan:
    """The rows of a table's text.  With ``study``: a row's case must be one of the study's
    cases (by id, and its ``study`` hash is the study's or an earlier version's); a
    well-formed row of a case the study does not have, under another study hash, is another
    study's (``foreign``); one that claims this study's hash is skipped as garbage."""
    lines = text.split("\n")  # a row is one line (no cell holds a line break: the study refuses them)
    header = _cells(lines[0])
    scan = TableScan(header, {}, [])
    if header != columns:
        return scan
    ids = {c.case_id: c for c in study.cases} if study is not None else {}
    for number, line in enumerate(lines[1:], start=2):
        if not line:
            continue
        cells = _cells(line)
        problem = _row_problem(cells, columns)
        row = dict(zip(columns, cells))
        if problem is None and study is not None:
            if not _HASH.fullmatch(row["case_id"]) or not _HASH.fullmatch(row.get("study", "")):
                problem = "case id or study hash is not 16 hex digits"
            elif row["case_id"] not in ids:
                if row["study"] != study.study_hash:
                    scan.foreign.append((number, f"case {row['case_id']} of study {row['study']}"))
                    continue
                problem = f"case {row['case_id']} is not a case of this study"
            elif row["study"] == study.study_hash and int(row["index"]) != ids[row["case_id"]].index:
                problem = f"index {row['index']} is not the index of case {row['case_id']}"
        if problem is None and row["case_id"] in scan.kept:
            problem = f"a second row of case {row['case_id']} (line {scan.kept[row['case_id']][0]} counts)"
        if problem is not None:
            scan.skipped.append((number, problem))
            continue
        scan.kept[row["case_id"]] = (number, cells)
        if study is not None and row["study"] != study.study_hash:
            scan.earlier += 1
    return scan


class ResultTable:
    """The sweep's CSV table: one row per finished case, appended and flushed at once, so
    what is in the file survives a kill; reopening it gives the ids already done.

    With ``study``, each row carries the study's hash (column ``study``) and reopening checks
    every line (:func:`scan_table`): a table of another study is refused, a garbage or a
    duplicated line is skipped and said (``scan.message``), never counted.  Every write
    error is an :class:`OutputError`."""

    def __init__(self, path: Path, columns: list[str], study: Study | None = None) -> None:
        self.path = Path(path)
        self.columns = columns
        self.study = study
        self.scan = TableScan(columns, {}, [])
        self._file: TextIO | None = None

    def open(self) -> set[str]:
        """Open for appending; the ids of the cases already in the table.  A table with
        another header is refused (it belongs to another study); a last line cut by a kill
        is dropped (its case runs again)."""
        try:
            return self._open()
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot be read or written: {exc}") from None

    def _open(self) -> set[str]:
        if self.path.is_file() and self.path.stat().st_size:
            raw = self.path.read_bytes()
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError:
                raise ConfigError(str(self.path), "table", "not UTF-8 text: not a sweep's table; choose "
                                  "another --out or --restart") from None
            if not text.endswith("\n"):
                text = text[: text.rfind("\n") + 1]
                self.path.write_text(text)
            self.scan = scan_table(text, self.columns, self.study)
            if self.scan.header != self.columns:
                raise ConfigError(str(self.path), "header", "the table has other columns: it is from another "
                                  "study or version; choose another --out or --restart")
            if self.scan.foreign:
                line, what = self.scan.foreign[0]
                study = self.study.study_hash if self.study is not None else "?"
                raise ConfigError(str(self.path), "study", f"{len(self.scan.foreign)} rows are of another "
                                  f"study (line {line}: {what}; this study is {study}): choose another --out "
                                  "or --restart")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fresh = not self.path.is_file() or not self.path.stat().st_size
        self._file = open(self.path, "a", newline="")  # noqa: SIM115 - held open for the whole sweep
        if fresh:
            self._write(self.columns)
        return set(self.scan.kept)

    def append(self, row: Mapping) -> None:
        """Write one row (missing columns empty) and flush it to the OS."""
        if self.study is not None:
            row = {**row, "study": self.study.study_hash}
        self._write([_cell(row.get(c)) for c in self.columns])

    def _write(self, cells: list) -> None:
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerow(cells)
        assert self._file is not None
        try:
            self._file.write(buffer.getvalue())  # one write per line: a kill cannot split a row
            self._file.flush()
        except OSError as exc:
            raise OutputError(f"{self.path}: a row could not be written: {exc}") from None

    def close(self) -> None:
        if self._file is not None:
            file, self._file = self._file, None
            try:
                file.close()
            except OSError as exc:
                raise OutputError(f"{self.path}: could not be closed: {exc}") from None


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, float):
        return repr(value)
    return value


class Progress:
    """One status line: cases done of total, rate, ETA and the outcomes so far (redrawn in
    place on a terminal, a line every few seconds otherwise)."""

    def __init__(self, total: int, resumed: int, stream: TextIO = sys.stderr, period_s: float = 5.0) -> None:
        self.total, self.resumed, self.done = total, resumed, resumed
        self.stream, self.period_s = stream, period_s
        self.started = time.monotonic()
        self.last = -math.inf
        self.outcomes: dict[str, int] = {}
        self.tty = getattr(stream, "isatty", lambda: False)()

    def update(self, row: Mapping) -> None:
        self.done += 1
        outcome = str(row.get("outcome", "?")).split(":")[0]
        self.outcomes[outcome] = self.outcomes.get(outcome, 0) + 1
        now = time.monotonic()
        if self.done == self.total or now - self.last >= (0.2 if self.tty else self.period_s):
            self.last = now
            self.stream.write(("\r" if self.tty else "") + self.line() + ("" if self.tty else "\n"))
            self.stream.flush()

    def line(self) -> str:
        ran = self.done - self.resumed
        elapsed = time.monotonic() - self.started
        rate = ran / elapsed if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = _clock(left / rate) if rate > 0 else "?"
        width = 24
        filled = int(width * self.done / max(self.total, 1))
        counts = " ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        resumed = f", {self.resumed} from before" if self.resumed else ""
        return (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} cases{resumed}  "
                f"{rate:.2f}/s  ETA {eta}  ({counts})")

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def check_cases(study: Study, graph: bool = False) -> None:
    """Everything checkable before the first case, by the code the cases will run: each
    distinct scenario variant (everything but the range-checked disturbance axes: vessel,
    start, berth, guidance, navigation, MPC and plant parameters) is merged, planned and
    turned into every node's parameters as ``run_direct`` (or, with ``graph``,
    ``ship-gnc run`` on the case's scenario file) will do it.  ConfigError names the study
    file and the first case of the variant."""
    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import merged_scenario_file

    ranged = {n for n, a in AXES.items() if a.kind in ("float", "int")}
    disturbances_ranged = all(a in ranged or not a.startswith("disturbances.") for a in study.axes)
    variants: dict[str, Case] = {}
    for case in study.cases:
        key = dict(case.overrides)
        if disturbances_ranged:
            key.pop("disturbances", None)
        variants.setdefault(json.dumps(key, sort_keys=True, default=str), case)
    with tempfile.TemporaryDirectory(prefix="ship_gnc_sweep_check_") as tmp:
        for number, case in enumerate(variants.values()):
            workdir = Path(tmp) / str(number)
            workdir.mkdir()
            try:
                if graph:
                    path = workdir / "scenario.yaml"
                    path.write_text(yaml.safe_dump({"scenario": merged_scenario(case)}, sort_keys=False))
                    stack_parameters(path)
                else:
                    path, extra = merged_scenario_file(case.scenario, case.overrides, workdir)
                    stack_parameters(path, extra=extra)
            except ConfigError as exc:
                problem = f"{exc.key}: {exc.problem}" if exc.source.startswith(tmp) else str(exc)
                raise ConfigError(study.source, f"case {case.index} ({case.values})", problem) from None


@dataclass
class SweepRun:
    """What one invocation did: cases in the study, found done, run now, and the table."""

    total: int
    resumed: int
    ran: int
    table: Path
    wall_s: float


def run_sweep(study: Study, out: Path, runner: CaseRunner, *, workers: int, dask: str | None = None,
              progress: Progress | None = None, restart: bool = False) -> SweepRun:
    """Run every case of ``study`` not yet in ``out/results.csv``, appending each row as it
    finishes.  ``dask``: a scheduler address or ``local``; otherwise a local process pool of
    ``workers`` (1: in this process, no pool)."""
    out = Path(out)
    table = ResultTable(out / "results.csv", table_columns(study), study)
    try:
        if restart and table.path.exists():
            table.path.unlink()
    except OSError as exc:
        raise OutputError(f"{table.path}: cannot be removed: {exc}") from None
    started = time.monotonic()
    done = table.open()
    if table.scan.skipped:
        print(table.scan.message(table.path), file=sys.stderr)
    todo = [c for c in study.cases if c.case_id not in done]
    resumed = len(study.cases) - len(todo)
    if progress is not None:
        progress.total, progress.resumed, progress.done = len(study.cases), resumed, resumed
    try:
        (out / "study.json").write_text(json.dumps({"name": study.name, "source": study.source, "study_hash":
                                                    study.study_hash, "cases": len(study.cases),
                                                    "axes": list(study.axes)}, indent=1))
    except OSError as exc:
        table.close()
        raise OutputError(f"{out / 'study.json'}: cannot be written: {exc}") from None
    if dask:
        rows = run_dask(todo, runner, dask, workers)
    elif workers <= 1:
        rows = (runner(case) for case in todo)
    else:
        rows = run_pool(todo, runner, workers)
    ran = 0
    try:
        for row in rows:
            table.append(row)
            ran += 1
            if progress is not None:
                progress.update(row)
    finally:
        if hasattr(rows, "close"):
            rows.close()  # stops the executor now (an interrupt may have come between rows)
        table.close()
        if progress is not None:
            progress.finish()
    return SweepRun(len(study.cases), resumed, ran, table.path, time.monotonic() - started)
