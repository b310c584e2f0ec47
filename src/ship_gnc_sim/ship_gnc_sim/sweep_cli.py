"""``ship-gnc sweep STUDY``: a study of many docking cases, run in parallel, resumable.

    ship-gnc sweep STUDY [--out DIR] [--workers N] [--dask ADDRESS|local] [--graph] [--restart]

The study file (``sweep_study``) is checked completely before the first case runs (one
line naming file, key and accepted range; exit 2).  Cases run in direct mode on a local
process pool of all cores by default; ``--dask`` runs the same cases on a Dask cluster;
``--graph`` runs each through ``ship-gnc run``'s processes instead (the reference).  Each
finished case is appended to ``DIR/results.csv`` at once, so running the same command
again after an interruption runs only the cases not in it.  At the end: a summary
(``summary.txt``, ``summary.csv``) and the envelope figures.

Exit codes: 0 every case ran (whatever its outcome), 2 bad study file or option, 3 some case
could not run (its row says why: ``error`` or ``node failed``), 6 the output could not be
written (the recorder-failed code: a full or failing disk), 130 interrupted by SIGINT
(Ctrl-C), 143 by SIGTERM (the table is kept: resume by running again).  docs/sweeps.md.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from ship_gnc_common.errors import ConfigError
from ship_gnc_run.outcome import EXIT_RECORDER_FAILED

EXIT_OK, EXIT_BAD_INPUT, EXIT_CASE_FAILED, EXIT_INTERRUPTED = 0, 2, 3, 130
EXIT_OUTPUT_FAILED = EXIT_RECORDER_FAILED  # the sweep's table is its recording
FAILED_OUTCOMES = ("error", "node failed", "bad input", "recorder failed", "interference")
STOP_DEADLINE_S = 20.0  # after a signal: the workers are killed at once; this bounds the rest


class _Signals:
    """SIGINT and SIGTERM while a sweep runs: the first raises KeyboardInterrupt in the main
    thread (wherever it waits), later ones are noted and ignored, so the stop (kill the
    workers, close the table) is not itself interrupted; a watchdog ends the process with the
    signal's code if the stop takes longer than ``STOP_DEADLINE_S``."""

    def __init__(self) -> None:
        self.received: int | None = None
        self._saved: dict[int, object] = {}

    def __enter__(self) -> _Signals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._saved[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: object) -> None:
        if self.received is not None:
            return
        self.received = signum
        timer = threading.Timer(STOP_DEADLINE_S, os._exit, args=(self.exit_code(),))
        timer.daemon = True
        timer.start()
        raise KeyboardInterrupt

    def exit_code(self) -> int:
        return 128 + (self.received or signal.SIGINT)

    def __exit__(self, *exc: object) -> None:
        if self.received is None:  # after a signal, later ones stay ignored until the process ends
            for sig, handler in self._saved.items():
                signal.signal(sig, handler)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The sweep subcommand's arguments (``ship-gnc sweep``)."""
    parser.add_argument("study", help="a name in config/studies or a path to a sweep YAML")
    parser.add_argument("--out", default=None, help="directory for results.csv, summary and figures "
                        "(default runs/sweep_<study name>); an existing table there is resumed")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel cases (default: all cores in direct mode, 1 with --graph)")
    parser.add_argument("--dask", default=None, metavar="ADDRESS",
                        help="run on a Dask cluster: a scheduler address (tcp://host:8786) or 'local'")
    parser.add_argument("--graph", action="store_true", help="run each case through ship-gnc run's processes")
    parser.add_argument("--restart", action="store_true", help="discard the table in --out and run every case")
    parser.add_argument("--no-figures", action="store_true", help="summary table only")
    parser.add_argument("--check", action="store_true",
                        help="check the study and the options (everything done before the first case), run nothing")


def cmd_sweep(args: argparse.Namespace) -> int:
    """Validate, run what is not done yet, summarise (signals: see :class:`_Signals`)."""
    with _Signals() as signals:
        try:
            return _sweep(args)
        except KeyboardInterrupt:
            out = _out_dir(args, None)
            where = f" the finished cases are in {out / 'results.csv'};" if out else ""
            print(f"\ninterrupted:{where} run the same command to resume", file=sys.stderr, flush=True)
            return signals.exit_code() if signals.received else EXIT_INTERRUPTED
        except _OutputFailed as exc:
            print(f"ship-gnc sweep: output failed: {exc}", file=sys.stderr)
            return EXIT_OUTPUT_FAILED


class _OutputFailed(Exception):
    pass


def _out_dir(args: argparse.Namespace, name: str | None) -> Path | None:
    if args.out:
        return Path(args.out)
    name = name or getattr(args, "_study_name", None)
    return Path("runs") / f"sweep_{name}" if name else None


def check_sweep(args: argparse.Namespace):
    """Everything checked before the first case: the study, the options, every scenario
    variant (ConfigError in one line otherwise).  The study."""
    from ship_gnc_sim.sweep import check_cases, check_dask_address
    from ship_gnc_sim.sweep_study import load_study, resolve_study_file

    study = load_study(resolve_study_file(args.study))
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise ConfigError("--workers", "workers", f"must be in [1, 1024], got {args.workers}")
    if args.graph and args.dask:
        raise ConfigError("--graph", "graph", "runs cases as local processes; it does not combine with --dask")
    if args.dask is not None:
        check_dask_address(args.dask)
    check_cases(study, graph=args.graph)
    return study


def _sweep(args: argparse.Namespace) -> int:
    from ship_gnc_sim.sweep import GraphRunner, OutputError, Progress, run_case_direct, run_sweep

    study = check_sweep(args)
    args._study_name = study.name
    out = _out_dir(args, study.name)
    if args.check:
        print(f"sweep '{study.name}': {len(study.cases)} cases ({', '.join(study.axes)}), study {study.study_hash}: "
              "checked, nothing run")
        return EXIT_OK
    workers = args.workers or (1 if args.graph else len(os.sched_getaffinity(0)))
    runner = GraphRunner(str(out.resolve())) if args.graph else run_case_direct
    where = (f"a Dask LocalCluster of {workers} workers" if args.dask == "local" else f"the Dask cluster at {args.dask}"
             if args.dask else f"{workers} local workers" if workers > 1 else "this process")
    print(f"sweep '{study.name}': {len(study.cases)} cases ({', '.join(study.axes)}), "
          f"{'graph' if args.graph else 'direct'} mode on {where}; table {out / 'results.csv'}", flush=True)
    progress = Progress(len(study.cases), 0)
    try:
        done = run_sweep(study, out, runner, workers=workers, dask=args.dask, progress=progress,
                         restart=args.restart)
    except OutputError as exc:
        raise _OutputFailed(str(exc)) from None
    except RuntimeError as exc:  # a worker process died (the pool is broken)
        print(f"ship-gnc sweep: {exc}", file=sys.stderr)
        return EXIT_CASE_FAILED
    print(f"{done.ran} cases run in {done.wall_s:.1f} s"
          + (f", {done.resumed} were already in the table" if done.resumed else ""))
    try:
        return _summarise(args, study, out, done.table)
    except OSError as exc:
        raise _OutputFailed(str(exc)) from None


def _summarise(args: argparse.Namespace, study, out: Path, table: Path) -> int:
    from ship_gnc_sim.sweep_report import per_axis, read_table, summary_text, write_envelope_figures

    frame = read_table(table, study)
    skipped = frame.attrs.get("skipped") or []
    if skipped:
        print(f"{table}: {len(skipped)} lines are not rows of this study and are not counted in the summary "
              f"(first: line {skipped[0][0]}: {skipped[0][1]})", file=sys.stderr)
    text = summary_text(frame, list(study.axes))
    (out / "summary.txt").write_text(text + "\n")
    per_axis(frame, list(study.axes)).to_csv(out / "summary.csv", index=False)
    print(text)
    if not args.no_figures and len(frame):
        for path in write_envelope_figures(frame, out, study.name):
            print(f"figure: {path}")
    failed = frame["outcome"].isin(FAILED_OUTCOMES).sum()
    if failed:
        print(f"{failed} cases could not run (see the 'error' column of {table})", file=sys.stderr)
    return EXIT_CASE_FAILED if failed else EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """``ship-gnc sweep`` on its own (the same as through ``ship-gnc``)."""
    parser = argparse.ArgumentParser(prog="ship-gnc sweep", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return cmd_sweep(args)
    except (ConfigError, FileNotFoundError) as exc:
        print(f"ship-gnc sweep: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
