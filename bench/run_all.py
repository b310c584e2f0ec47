"""Run every benchmark in bench/ in turn (make bench).

First it checks that the three requirement levels are installed as pinned and closed under
their dependencies (the suite checks the two `make test` installs; only here is the bench
level installed), so a baseline never runs against an unpinned solver.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from requirements_levels import LEVELS, level_problems  # noqa: E402

problems = level_problems(LEVELS)
if problems:
    sys.exit("requirements-bench.txt: " + "; ".join(problems))

for script in sorted(Path(__file__).parent.glob("*.py")):
    if script.name != "run_all.py":
        print(f"== {script.name}")
        runpy.run_path(str(script), run_name="__main__")
