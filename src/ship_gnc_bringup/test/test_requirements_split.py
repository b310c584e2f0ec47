"""`make demo` installs what the packages need to run, not the benchmarks' or the test tools' extras.

requirements.txt is closed under dependencies (every requirement of a pinned distribution is
pinned there too, as installed in this venv), and holds none of cvxpy, do-mpc, casadi, dask;
requirements-dev.txt and requirements-bench.txt add to it, each closed over what came before;
the Makefile installs each only for the targets that need it.
"""

from __future__ import annotations

import re

import pytest
from requirements_levels import level_problems, pinned

from gnc_testkit import REPO  # noqa: E402

BENCH_ONLY = {"cvxpy", "do-mpc", "casadi"}
NOT_AT_RUNTIME = BENCH_ONLY | {"dask", "distributed", "hypothesis", "ruff"}


def test_the_runtime_requirements_hold_no_benchmark_or_test_extras():
    runtime = pinned("requirements.txt")
    assert not NOT_AT_RUNTIME & set(runtime), sorted(NOT_AT_RUNTIME & set(runtime))
    assert set(pinned("requirements-bench.txt")) >= BENCH_ONLY
    assert {"dask", "distributed", "hypothesis", "ruff"} <= set(pinned("requirements-dev.txt"))
    assert (REPO / "requirements-dev.txt").read_text().count("-r requirements.txt") == 1
    assert (REPO / "requirements-bench.txt").read_text().count("-r requirements-dev.txt") == 1


@pytest.mark.parametrize("files", [("requirements.txt",), ("requirements.txt", "requirements-dev.txt")])
def test_each_level_make_test_installs_is_closed_under_its_dependencies(files):
    """What a level pins needs nothing outside it and the levels below (as installed here).

    The bench level is installed by `make bench` only, which checks it with the same rule
    before it runs a benchmark (bench/run_all.py).
    """
    assert level_problems(files) == []


def test_a_level_that_needs_an_unpinned_distribution_is_reported(tmp_path, monkeypatch):
    """The rule can fail: a level pinning rosbags without its dependencies is not closed."""
    import requirements_levels

    (tmp_path / "r.txt").write_text("rosbags==" + pinned("requirements.txt")["rosbags"] + "\n")
    monkeypatch.setattr(requirements_levels, "REPO", tmp_path)
    problems = level_problems(("r.txt",))
    assert problems and "needed but not pinned" in problems[-1]
    (tmp_path / "r.txt").write_text("no-such-distribution-here==1.0\n")
    assert level_problems(("r.txt",)) == ["no-such-distribution-here: pinned 1.0, not installed"]


def test_make_bench_checks_the_bench_level_before_it_runs():
    text = (REPO / "bench" / "run_all.py").read_text()
    assert "level_problems(LEVELS)" in text


def test_the_makefile_installs_each_level_only_for_its_targets():
    text = (REPO / "Makefile").read_text()
    rules = {m.group(1): m.group(2) for m in re.finditer(r"^([\w$().\-/]+):([^\n]*)\n", text, re.M)}
    recipe = {m.group(1): m.group(2) for m in re.finditer(r"^([\w$().\-/]+):[^\n]*\n((?:\t[^\n]*\n)*)", text, re.M)}
    assert "-r requirements.txt" in recipe["$(VENV)/.deps-installed"]
    assert "requirements-dev" not in recipe["$(VENV)/.deps-installed"]
    assert "-r requirements-dev.txt" in recipe["$(VENV)/.dev-installed"]
    assert "-r requirements-bench.txt" in recipe["$(VENV)/.bench-installed"]
    # the demo's chain: demo -> setup -> stamp -> deps, never the dev or bench stamps
    for target in ("demo", "setup", "$(STAMP)", "$(VENV)/.deps-installed"):
        assert ".dev-installed" not in rules[target] and ".bench-installed" not in rules[target], target
    assert ".dev-installed" in rules["test"] and ".bench-installed" in rules["bench"]


def test_every_benchmark_has_its_sizes_in_make_bench():
    """``make bench`` refuses to start when a benchmark in bench/ has no sizes (three added in
    session 3 had none, so it ended at once with exit 2): each has a quick and a full plan."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("run_all", REPO / "bench" / "run_all.py")
    run_all = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(run_all)
    benches = {p.name for p in (REPO / "bench").glob("*.py")} - {"run_all.py"}
    assert set(run_all.QUICK) == benches, sorted(benches ^ set(run_all.QUICK))
    assert set(run_all.FULL) == benches
