"""``docking_study STUDY``: one scenario docked under a list of disturbance cases, as a table.

A study file (YAML, validated by :class:`StudyFile`: strict keys and types) names a base
scenario and cases; each case replaces any of the scenario's ``disturbances``,
``navigation``, ``guidance``, ``mpc``, ``plant`` and ``limits`` sections::

    study:
      name: south_harbour_disturbances
      scenario: south_harbour                     # a name in config/scenarios or a path
      cases:
        - {name: calm, disturbances: {}}
        - {name: beam wind 15 m/s, disturbances: {wind: {speed_mps: 15.0, from_deg: 270.0}}}

Every case is checked (scenario keys, map, route, navigation parameters) before the first
run starts; then each runs as ``ship-gnc run`` would (its own processes, lockstep, a bag and
a report per case) and the table shows whether and how it docked.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BeforeValidator, Field

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import load_yaml_file
from ship_gnc_common.schemas import StrictModel, Text, validate

CASE_SECTIONS = ("disturbances", "navigation", "guidance", "mpc", "plant", "limits")
DEFAULT_STUDY = "south_harbour_disturbances"
MAX_CASES = 500


def _section(value: object) -> object:
    """A case's section: a mapping (its keys are checked as the case's scenario)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ValueError(f"expected a mapping, got {value!r:.60}")
    return value


Section = Annotated[dict[str, Any], BeforeValidator(_section)]


class StudyCase(StrictModel):
    """One case: a name and the scenario sections it replaces (checked as its scenario)."""

    name: Text(200)
    disturbances: Section = None
    navigation: Section = None
    guidance: Section = None
    mpc: Section = None
    plant: Section = None
    limits: Section = None


class StudyBody(StrictModel):
    name: Text(200) = None
    scenario: Text(4096)
    cases: Annotated[list[StudyCase], Field(min_length=1, max_length=MAX_CASES)]


class StudyFile(StrictModel):
    """A study file: ``study: {name, scenario, cases: [...]}``."""

    study: StudyBody


@dataclass(frozen=True)
class Case:
    """One row of a study: its name and the scenario file written for it."""

    name: str
    slug: str
    scenario_file: Path


def resolve_study_file(name_or_path: str) -> Path:
    """A study given as a file path, or by name from ``config/studies/<name>.yaml``."""
    from ship_gnc_common.stack_config import config_dir

    candidate = Path(name_or_path)
    return candidate if candidate.suffix in (".yaml", ".yml") else config_dir() / "studies" / f"{name_or_path}.yaml"


def prepare_cases(study_file: Path, out: Path) -> list[Case]:
    """Write one scenario file per case under ``out`` and check each as ``ship-gnc run``
    would before it starts a node; ConfigError names the study file and the case."""
    from ship_gnc_common.stack_config import resolve_scenario_file
    from ship_gnc_run.stack import check_run_inputs

    source = str(study_file)
    doc = load_yaml_file(study_file)
    if not isinstance(doc, dict) or set(doc) != {"study"} or not isinstance(doc["study"], dict):
        raise ConfigError(source, "", "expected one top-level mapping 'study'")
    study = validate(StudyFile, doc, source).study
    cases = [case.model_dump(exclude_none=True) for case in study.cases]
    base_file = resolve_scenario_file(study.scenario)
    try:
        base = load_yaml_file(base_file)
    except ConfigError as exc:
        raise ConfigError(source, "study.scenario", str(exc)) from None
    if not isinstance(base, dict) or not isinstance(base.get("scenario"), dict):
        raise ConfigError(source, "study.scenario", f"{base_file}: expected one top-level mapping 'scenario'")
    out.mkdir(parents=True, exist_ok=True)
    prepared, slugs = [], set()
    for index, case in enumerate(cases):
        where = f"study.cases[{index}]"
        slug = re.sub(r"[^a-z0-9]+", "_", case["name"].lower()).strip("_") or f"case{index}"
        if slug in slugs:
            raise ConfigError(source, f"{where}.name", f"two cases are both named like '{slug}'")
        slugs.add(slug)
        scenario = dict(base["scenario"])
        scenario["name"] = f"{scenario.get('name', 'scenario')}_{slug}"
        scenario["map"] = str((base_file.parent / str(scenario.get("map", ""))).resolve())
        scenario.update({k: case[k] for k in CASE_SECTIONS if k in case})
        path = out / slug / "scenario.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml.safe_dump({"scenario": scenario}, sort_keys=False))
        try:
            check_run_inputs(path)
        except ConfigError as exc:
            raise ConfigError(source, f"{where} ('{case['name']}')", str(exc)) from None
        prepared.append(Case(case["name"], slug, path))
    return prepared


def run_case(case: Case, out: Path, extra_args: list[str]) -> dict:
    """``ship-gnc run`` on the case; its report (or what is known) and the exit code."""
    from ship_gnc_common.executables import executable_path

    run_dir = out / case.slug / "run"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    argv = [str(executable_path("ship_gnc_bringup", "ship-gnc")), "run", str(case.scenario_file),
            "--out", str(run_dir), *extra_args]
    done = subprocess.run(argv, capture_output=True, text=True, env=env)
    (out / case.slug / "run.log").write_text(done.stdout + done.stderr)
    report_file = run_dir / "report.json"
    report = json.loads(report_file.read_text()) if report_file.is_file() else {}
    outcome = next((line.split(":", 1)[1].split(";")[0].strip() for line in done.stdout.splitlines()
                    if line.startswith("outcome:")), f"exit {done.returncode}")
    return {"case": case.name, "exit_code": done.returncode, "outcome": outcome, "run_dir": str(run_dir), **report}


def table(rows: list[dict]) -> str:
    """The study as a fixed-width table."""
    def number(row: dict, key: str, fmt: str) -> str:
        value = row.get(key)
        return format(value, fmt) if isinstance(value, (int, float)) else "-"

    lines = [f"{'case':40} {'outcome':12} {'dock s':>7} {'final m':>8} {'deg':>6} {'hull m':>7} "
             f"{'sway sat':>8} {'energy GJ':>9}"]
    for r in rows:
        saturated = r.get("saturated_share") or []
        sway = f"{100 * saturated[1]:7.0f}%" if len(saturated) > 1 else "-"
        energy = f"{r['energy_j'] / 1e9:9.2f}" if isinstance(r.get("energy_j"), (int, float)) else "-"
        final = f"{number(r, 'final_position_error_m', '8.2f'):>8} {number(r, 'final_heading_error_deg', '6.2f'):>6}"
        lines.append(f"{r['case'][:40]:40} {r['outcome'][:12]:12} {number(r, 'time_to_dock_s', '7.0f'):>7} "
                     f"{final} {number(r, 'min_hull_clearance_m', '7.2f'):>7} {sway:>8} {energy}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``docking_study``: exit 0 when every case ran (docked or not), 2 on a
    bad study file, 3 when a case could not run (a node failed)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", default=DEFAULT_STUDY, help="a name in config/studies or a path")
    parser.add_argument("--out", default="runs/study", help="directory for the cases' scenarios, bags, reports")
    parser.add_argument("--json", default=None, help="also write the rows to this file")
    parser.add_argument("--low-latency", action="store_true", help="passed to ship-gnc run")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        cases = prepare_cases(resolve_study_file(args.study), out)
    except ConfigError as exc:
        print(f"docking_study: {exc}", file=sys.stderr)
        return 2
    rows = []
    for case in cases:
        rows.append(run_case(case, out, ["--low-latency"] if args.low_latency else []))
        print(f"{case.name}: {rows[-1]['outcome']}", flush=True)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 3 if any(r["exit_code"] not in (0, 1) for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
