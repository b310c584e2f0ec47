"""The requirement levels (requirements.txt, -dev.txt, -bench.txt) against the installed venv.

A level is closed when every distribution it or a level below pins is installed at that version
and needs nothing outside them. `make test` installs the runtime and dev levels and checks them
(src/ship_gnc_bringup/test/test_requirements_split.py); `make bench` installs the bench level
and checks it before any benchmark runs (bench/run_all.py), since only there is it installed.
"""

from __future__ import annotations

import importlib.metadata as metadata
import re
from pathlib import Path

from packaging.requirements import Requirement

REPO = Path(__file__).resolve().parents[1]
LEVELS = ("requirements.txt", "requirements-dev.txt", "requirements-bench.txt")
ALWAYS_THERE = {"pip", "setuptools"}  # the venv's own


def normalized(name: str) -> str:
    """A distribution name as PEP 503 compares it."""
    return re.sub(r"[-_.]+", "-", name).lower()


def pinned(name: str) -> dict[str, str]:
    """The `dist==version` lines of one requirements file."""
    out = {}
    for line in (REPO / name).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            dist, version = line.split("==")
            out[normalized(dist)] = version.strip()
    return out


def requires(dist: str) -> set[str]:
    """What an installed distribution needs without extras (its markers evaluated here)."""
    names = set()
    for text in metadata.distribution(dist).requires or []:
        req = Requirement(text)
        if req.marker is None or req.marker.evaluate({"extra": ""}):
            names.add(normalized(req.name))
    return names


def level_problems(files: tuple[str, ...]) -> list[str]:
    """Why the levels `files` (lowest first) are not closed as installed: empty when they are."""
    problems = []
    pins: dict[str, str] = {}
    for name in files:
        overlap = set(pins) & set(pinned(name))
        if overlap:
            problems.append(f"{name} pins again {sorted(overlap)}")
        pins.update(pinned(name))
    missing: dict[str, str] = {}
    for dist in pins:
        try:
            installed = metadata.version(dist)
        except metadata.PackageNotFoundError:
            problems.append(f"{dist}: pinned {pins[dist]}, not installed")
            continue
        if installed != pins[dist]:
            problems.append(f"{dist}: pinned {pins[dist]}, installed {installed}")
        for need in requires(dist) - set(pins) - ALWAYS_THERE:
            missing.setdefault(need, dist)
    if missing:
        problems.append(f"{files[-1]}: needed but not pinned at this level or below: {missing}")
    return problems
