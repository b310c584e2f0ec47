"""`make demo` installs what the packages need to run, not the benchmarks' or the test tools' extras.

requirements.txt is closed under dependencies (every requirement of a pinned distribution is
pinned there too, as installed in this venv), and holds none of cvxpy, do-mpc, casadi, dask;
requirements-dev.txt and requirements-bench.txt add to it, each closed over what came before;
the Makefile installs each only for the targets that need it.
"""

from __future__ import annotations

import importlib.metadata as metadata
import re

import pytest
from packaging.requirements import Requirement

from gnc_testkit import REPO  # noqa: E402

BENCH_ONLY = {"cvxpy", "do-mpc", "casadi"}
NOT_AT_RUNTIME = BENCH_ONLY | {"dask", "distributed", "hypothesis", "ruff"}
ALWAYS_THERE = {"pip", "setuptools"}  # the venv's own


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _pinned(name: str) -> dict[str, str]:
    out = {}
    for line in (REPO / name).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            dist, version = line.split("==")
            out[_norm(dist)] = version.strip()
    return out


def _requires(dist: str) -> set[str]:
    found = metadata.distribution(dist)
    names = set()
    for text in found.requires or []:
        req = Requirement(text)
        if req.marker is None or req.marker.evaluate({"extra": ""}):
            names.add(_norm(req.name))
    return names


def test_the_runtime_requirements_hold_no_benchmark_or_test_extras():
    runtime = _pinned("requirements.txt")
    assert not NOT_AT_RUNTIME & set(runtime), sorted(NOT_AT_RUNTIME & set(runtime))
    assert set(_pinned("requirements-bench.txt")) >= BENCH_ONLY
    assert {"dask", "distributed", "hypothesis", "ruff"} <= set(_pinned("requirements-dev.txt"))
    assert (REPO / "requirements-dev.txt").read_text().count("-r requirements.txt") == 1
    assert (REPO / "requirements-bench.txt").read_text().count("-r requirements-dev.txt") == 1


@pytest.mark.parametrize("files", [("requirements.txt",), ("requirements.txt", "requirements-dev.txt"),
                                   ("requirements.txt", "requirements-dev.txt", "requirements-bench.txt")])
def test_each_level_is_closed_under_its_dependencies(files):
    """What a level pins needs nothing outside it and the levels below (as installed here)."""
    pinned: dict[str, str] = {}
    for name in files:
        overlap = set(pinned) & set(_pinned(name))
        assert not overlap, f"{name} pins again {sorted(overlap)}"
        pinned.update(_pinned(name))
    missing = {}
    for dist in pinned:
        installed = metadata.version(dist)
        assert installed == pinned[dist], f"{dist}: pinned {pinned[dist]}, installed {installed}"
        for need in _requires(dist) - set(pinned) - ALWAYS_THERE:
            missing.setdefault(need, dist)
    assert not missing, f"{files[-1]}: needed but not pinned at this level or below: {missing}"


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
