"""Run every benchmark in bench/ in turn (make bench), each as a process of its own.

First it checks that the three requirement levels are installed as pinned and closed under
their dependencies (the suite checks the two `make test` installs; only here is the bench
level installed), so a baseline never runs against an unpinned solver.

Sizes: ``--size quick`` (``make bench``, the default) runs each benchmark on a few cases, so
the whole set ends in well under an hour on the shared 2-core machine; ``--size full``
(``make bench BENCH_SIZE=full``) runs each with its own defaults, the sizes the tables of
docs/performance.md were measured with (hours on a loaded machine).  The two benchmarks that
take inputs get them here: ``exact_traces.py`` records its runs and compares a second
recording with the first (the simulator is deterministic), ``plan_vs_flown.py`` reads the bag
of a direct South Harbour run made here.  A benchmark that fails does not stop the others;
the table at the end names it and the exit status is 1.

Run: make bench   (or .venv/bin/python bench/run_all.py [--size quick|full] [--only NAME ...])
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH.parent / "tools"))
from requirements_levels import LEVELS, level_problems  # noqa: E402

# each benchmark's arguments per size; {tmp} is a scratch directory of this run
QUICK: dict[str, list[list[str]]] = {
    "alongside_berths.py": [["--cases", "2"]],
    "corridor_tolerance.py": [["--seeds", "1"]],
    "corrupted_files.py": [[]],
    "direct_loop.py": [["--runs", "1"]],
    "direct_run.py": [["--runs", "1"]],
    "docking_run.py": [["--runs", "1"]],
    "estimator_step.py": [["--updates", "100"]],
    "exact_traces.py": [["record", "{tmp}/traces.pkl"], ["compare", "{tmp}/traces.pkl"]],
    "fault_latency.py": [["--runs", "1"]],
    "flown_vs_checked.py": [["--seeds", "2", "--alongside", "1"]],
    "fuzz_inputs.py": [["--count", "200"]],
    "generated_harbours.py": [["--seeds", "3", "--south-harbour-starts", "1"]],
    "large_island.py": [["5000", "20000"]],
    "lockstep_step.py": [["--runs", "1", "--sim-s", "600"]],
    "mpc_solve_time.py": [["--time-s", "1500"]],
    "mpc_step.py": [["--quick"]],
    "plan_vs_flown.py": [["{tmp}/direct/bag"]],
    "plant_steps.py": [[]],
    "route_planning.py": [["--large", "1"]],
    "safe_control.py": [["calm"]],
    "sweep.py": [["--cases", "40", "--ratio-cases", "20", "--chunk", "10", "--memory-cases", "100"]],
}
FULL: dict[str, list[list[str]]] = {
    **{name: [[]] for name in QUICK},
    "exact_traces.py": QUICK["exact_traces.py"],
    "plan_vs_flown.py": QUICK["plan_vs_flown.py"],
}


def _direct_bag(tmp: Path) -> int:
    """The bag plan_vs_flown.py reads: a direct South Harbour run (``ship-gnc run --direct``)."""
    ship_gnc = Path(sys.prefix) / "bin" / "ship-gnc"
    return subprocess.run([str(ship_gnc), "run", "south_harbour", "--direct", "--no-report",
                           "--out", str(tmp / "direct")], check=False).returncode


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", choices=("quick", "full"), default="quick")
    parser.add_argument("--only", nargs="*", default=None, help="benchmark file names (default: all)")
    args = parser.parse_args()
    problems = level_problems(LEVELS)
    if problems:
        print("requirements-bench.txt: " + "; ".join(problems), file=sys.stderr)
        return 1
    plan = QUICK if args.size == "quick" else FULL
    unplanned = sorted(p.name for p in BENCH.glob("*.py") if p.name != "run_all.py" and p.name not in plan)
    if unplanned:  # a new benchmark must be given its sizes here, not left out silently
        print(f"bench/run_all.py: no sizes for {unplanned}", file=sys.stderr)
        return 1
    names = [n for n in sorted(plan) if not args.only or n in args.only]
    results: list[tuple[str, str, int, float]] = []
    with tempfile.TemporaryDirectory(prefix="ship_gnc_bench_") as scratch:
        tmp = Path(scratch)
        for name in names:
            if name == "plan_vs_flown.py" and _direct_bag(tmp) != 0:
                results.append((name, "ship-gnc run --direct (its input)", 1, 0.0))
                continue
            for argv in plan[name]:
                argv = [a.format(tmp=tmp) for a in argv]
                shown = " ".join([name, *argv]).replace(str(tmp), "TMP")
                print(f"== {shown}", flush=True)
                started = time.monotonic()
                code = subprocess.run([sys.executable, str(BENCH / name), *argv], check=False).returncode
                results.append((name, shown, code, time.monotonic() - started))
    print(f"== make bench ({args.size}): {sum(c == 0 for *_, c, _ in results)} of {len(results)} ended with exit 0")
    for _, shown, code, wall in results:
        print(f"  {'ok' if code == 0 else f'EXIT {code}':7} {wall:7.0f} s  {shown}")
    return 0 if all(code == 0 for *_, code, _ in results) else 1


if __name__ == "__main__":
    sys.exit(main())
