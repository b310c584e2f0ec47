"""Benchmark: the corrupted-file and damaged-bag corpora (issue 11 targets), counted.

Generates both corpora (tools/file_corpus.py: scenario, map, vessel and study files;
tools/bag_corpus.py: bags made from a small bag written here), puts every case through the
check path with a per-case wall bound, and prints the counts the targets name: cases,
tracebacks, hangs, accepted wrongly, multi-line errors (target: 0 of each but cases).
Times are put beside the checks of the valid controls in the same run (the baseline):
no refusal should cost much more than accepting a good file.
Run: make bench  (or .venv/bin/python bench/corrupted_files.py)
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tools"))
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from bag_corpus import bag_counts, format_bag_counts, run_bag_corpus  # noqa: E402
from file_corpus import Counts, build_corpus, format_counts, run_corpus  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="ship_gnc_corpus_") as tmp:
        results = run_corpus(build_corpus(), Path(tmp) / "files")
        counts = Counts.of(results)
        print(format_counts("corrupted files", counts))
        for r in results:
            if r.wrong:
                print(f"  WRONG {r.wrong}: {r.case.name}: {r.message[-200:]}")
        base = statistics.median(r.seconds for r in results if r.case.valid)  # the valid controls
        refused = [r.seconds for r in results if r.outcome == "refused"]
        slowest = max(results, key=lambda r: r.seconds if not r.case.valid else 0.0)
        print(f"  check time: valid controls median {1e3 * base:.0f} ms (baseline); refusals median "
              f"{1e3 * statistics.median(refused):.1f} ms = {statistics.median(refused) / base:.2f}x, slowest "
              f"{1e3 * slowest.seconds:.0f} ms = {slowest.seconds / base:.2f}x ({slowest.case.name})")
        bags = run_bag_corpus(Path(tmp) / "bags")
        print(format_bag_counts(bag_counts(bags)))
        for case, _, problems in bags:
            if problems:
                print(f"  WRONG {case.name}: {problems}")
        control = [a["seconds"] for c, a, _ in bags if not c.damaged][-1]  # the second: imports are warm
        worst = max(a.get("seconds", 0.0) for c, a, _ in bags if c.damaged)
        print(f"  check time: intact bag {1e3 * control:.0f} ms (baseline), slowest damaged "
              f"{1e3 * worst:.0f} ms = {worst / control:.2f}x")


if __name__ == "__main__":
    main()
