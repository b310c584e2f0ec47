"""``ship-gnc sweep STUDY``: a study of many docking cases, run in parallel, resumable.

    ship-gnc sweep STUDY [--out DIR] [--workers N] [--dask ADDRESS|local] [--graph] [--restart]

The study file (``sweep_study``) is checked completely before the first case runs (one
line naming file, key and accepted range; exit 2).  Cases run in direct mode on a local
process pool of all cores by default; ``--dask`` runs the same cases on a Dask cluster;
``--graph`` runs each through ``ship-gnc run``'s processes instead (the reference).  Each
finished case is appended to ``DIR/results.csv`` at once, so running the same command
again after an interruption runs only the cases not in it.  At the end: a summary
(``summary.txt``, ``summary.csv``) and the envelope figures.

Exit codes: 0 every case ran (whatever its outcome), 2 bad study file, 3 some case could not
run (its row says why: ``error`` or ``node failed``), 130 interrupted (resume by running again).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ship_gnc_common.errors import ConfigError

EXIT_OK, EXIT_BAD_INPUT, EXIT_CASE_FAILED, EXIT_INTERRUPTED = 0, 2, 3, 130
FAILED_OUTCOMES = ("error", "node failed", "bad input", "recorder failed", "interference")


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


def cmd_sweep(args: argparse.Namespace) -> int:
    """Validate, run what is not done yet, summarise."""
    from ship_gnc_bringup.sweep import GraphRunner, Progress, check_cases, run_case_direct, run_sweep
    from ship_gnc_bringup.sweep_report import per_axis, read_table, summary_text, write_envelope_figures
    from ship_gnc_bringup.sweep_study import load_study, resolve_study_file

    study = load_study(resolve_study_file(args.study))
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", "workers", f"must be >= 1, got {args.workers}")
    if args.graph and args.dask:
        raise ConfigError("--graph", "graph", "runs cases as local processes; it does not combine with --dask")
    if args.dask:
        import importlib.util

        if importlib.util.find_spec("distributed") is None:  # an optional extra: requirements-dev.txt
            raise ConfigError("--dask", "dask", "needs dask and distributed, which `make demo` does not install: "
                                                ".venv/bin/pip install -r requirements-dev.txt")
    check_cases(study, graph=args.graph)
    out = Path(args.out) if args.out else Path("runs") / f"sweep_{study.name}"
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
    except KeyboardInterrupt:
        print(f"\ninterrupted: the finished cases are in {out / 'results.csv'}; run the same command to resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except RuntimeError as exc:  # a worker process died (the pool is broken)
        print(f"ship-gnc sweep: {exc}", file=sys.stderr)
        return EXIT_CASE_FAILED
    print(f"{done.ran} cases run in {done.wall_s:.1f} s"
          + (f", {done.resumed} were already in the table" if done.resumed else ""))
    frame = read_table(done.table)
    text = summary_text(frame, list(study.axes))
    (out / "summary.txt").write_text(text + "\n")
    per_axis(frame, list(study.axes)).to_csv(out / "summary.csv", index=False)
    print(text)
    if not args.no_figures and len(frame):
        for path in write_envelope_figures(frame, out, study.name):
            print(f"figure: {path}")
    failed = frame["outcome"].isin(FAILED_OUTCOMES).sum()
    if failed:
        print(f"{failed} cases could not run (see the 'error' column of {done.table})", file=sys.stderr)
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
