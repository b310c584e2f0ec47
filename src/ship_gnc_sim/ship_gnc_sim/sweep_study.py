"""Sweep study files: a base scenario and axes, expanded into cases (no rclpy, no running).

::

    sweep:
      name: south_harbour_envelope
      scenario: south_harbour              # a name in config/scenarios or a path
      base: {limits: {time_s: 4000.0}}     # overrides for every case (sections as in run_direct)
      grid:                                # every combination of these values
        current_speed_mps: [0.0, 0.5, 1.0]
        current_toward_deg: {start: 0.0, stop: 315.0, step: 45.0}
      random:                              # and/or seeded draws (crossed with the grid)
        draws: 20
        seed: 1
        axes:
          wind_speed_mps: {uniform: [0.0, 20.0]}
          noise_seed: {integers: [0, 999]}

One validation pass runs before anything is expanded or run (:func:`check_document`): no
NaN or infinity anywhere, integers within 64 bits, text without lone surrogates, the name a
safe path component (it names the default output directory), and the number of cases
counted from the axes' lengths (a range's from its start, stop and step) before a single
case is made, so a 10^7-case grid or a ``step: 1e-9`` range is refused in milliseconds.

Axes (the accepted range is checked for every value before the first case runs):
current, wind, bias per DOF, noise seeds, the estimator, vessels, start poses, time limits,
and named presets (``weights``: Qf1/Qf2..., ``soft_constraints``: S1/S2, ``switching``:
cv1-cv3) looked up in ``config/studies/presets.yaml`` or the study's own ``presets``.  Any
other parameter is an axis by its dotted path: ``guidance.safety_margin_m``,
``mpc.horizon_steps``, ``disturbances.current.variation_sigma_mps``.

A case is a plain picklable description: the scenario file and the nested overrides that
``run_direct`` deep-merges into it.  Its id is a hash of both, so a resumed sweep knows
which cases are done even when the study grew (draw *i* stays the same draw when ``draws``
grows: each draw has its own seed).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import load_yaml_file

SECTIONS = ("disturbances", "guidance", "navigation", "mpc", "plant", "limits", "start", "berth", "vessel")
PARAMETER_SECTIONS = ("guidance", "navigation", "mpc", "plant")  # flat ROS parameter names inside
REPLACED_WHOLE = ("start", "berth")  # a pose given as lat/lon must not merge with x/y
PRESET_GROUPS = ("weights", "soft_constraints", "switching")
MAX_CASES = 100_000  # expanding 100 000 cases took 25 s of CPU here; running them, ~4 h on 32 cores
MAX_RANGE_VALUES = 10_000  # values of one range (start/stop/step or num)
MAX_INT = 2**63 - 1  # integers beyond 64 bits are no parameter of a run
CONTROL = re.compile(r"[\x00-\x1f\x7f]")
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")
NAME_ACCEPTED = ("1-128 characters from letters, digits, '_', '-' and '.', starting with a letter or digit "
                 "(it names the output directory)")


@dataclass(frozen=True)
class Axis:
    """A named study axis: what values it accepts and which overrides a value makes."""

    kind: Literal["float", "int", "bool", "name", "pose"]
    accepted: str  # the accepted range, as the error message says it
    apply: Callable[[Any], dict]
    low: float = -math.inf
    high: float = math.inf


def _nested(path: str, value: Any) -> dict:
    """``"disturbances.current.speed_mps", v`` -> ``{"disturbances": {"current": {"speed_mps": v}}}``."""
    head, _, rest = path.partition(".")
    if head in PARAMETER_SECTIONS:  # ROS parameter names stay flat and dotted
        return {head: {rest: value}}
    return {head: _nested(rest, value)} if rest else {head: value}


def _float_axis(path: str, low: float, high: float, unit: str) -> Axis:
    return Axis("float", f"a number in [{low:g}, {high:g}] {unit}", lambda v: _nested(path, float(v)), low, high)


AXES: dict[str, Axis] = {
    "current_speed_mps": _float_axis("disturbances.current.speed_mps", 0.0, 5.0, "m/s"),
    "current_toward_deg": _float_axis("disturbances.current.set_toward_deg", 0.0, 360.0, "deg (nautical, toward)"),
    "wind_speed_mps": _float_axis("disturbances.wind.speed_mps", 0.0, 60.0, "m/s"),
    "wind_from_deg": _float_axis("disturbances.wind.from_deg", 0.0, 360.0, "deg (nautical, from)"),
    "bias_north_n": _float_axis("disturbances.bias.force_north_n", -1e8, 1e8, "N"),
    "bias_east_n": _float_axis("disturbances.bias.force_east_n", -1e8, 1e8, "N"),
    "bias_yaw_nm": _float_axis("disturbances.bias.moment_down_nm", -1e11, 1e11, "N*m"),
    "noise_seed": Axis("int", "an integer in [0, 2147483647] (turns measurement noise on)",
                       lambda v: {"disturbances": {"seed": int(v), "noise": {"enabled": True}}}, 0, 2**31 - 1),
    "estimator": Axis("bool", "true or false", lambda v: {"navigation": {"estimator.enabled": bool(v)}}),
    "vessel": Axis("name", "a vessel name in config/vessels or a .yaml path", lambda v: {"vessel": str(v)}),
    "start": Axis("pose", "a pose mapping {x_east_m, y_north_m, heading_nautical_deg}",
                  lambda v: {"start": dict(v)}),
    "time_limit_s": _float_axis("limits.time_s", 1.0, 1e6, "s"),
    # model mismatch (issue 17): the controllers' models (the estimator's and the MPC's) off the plant's
    "model_damping_scale": Axis("float", "a factor in [0.25, 4] on the vessel's damping D and d, for the "
                                "estimator's and the MPC's models (the plant keeps the vessel's)",
                                lambda v: {"navigation": {"estimator.model_damping_scale": float(v)},
                                           "mpc": {"model_damping_scale": float(v)}}, 0.25, 4.0),
    "model_added_mass_scale": Axis("float", "a factor in [0.25, 4] on the vessel's added mass M_A, for the "
                                   "estimator's and the MPC's models (the plant keeps the vessel's)",
                                   lambda v: {"navigation": {"estimator.model_added_mass_scale": float(v)},
                                              "mpc": {"model_added_mass_scale": float(v)}}, 0.25, 4.0),
}
for _group in PRESET_GROUPS:
    AXES[_group] = Axis("name", f"a preset name of group '{_group}' (config/studies/presets.yaml or the "
                        "study's presets)", lambda v: {})  # resolved against the presets table


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False, allow_inf_nan=False)


class RangeSpec(_Strict):
    """Evenly spaced values from ``start`` to ``stop`` inclusive: by ``step`` or ``num`` values."""

    start: float
    stop: float
    step: float | None = None
    num: int | None = None

    @model_validator(mode="after")
    def _one_of(self) -> RangeSpec:
        if (self.step is None) == (self.num is None):
            raise ValueError("give exactly one of 'step' (> 0) or 'num' (>= 1)")
        if self.step is not None and not self.step > 0.0:
            raise ValueError("'step' must be > 0")
        if self.num is not None and not 1 <= self.num <= 10_000:
            raise ValueError("'num' must be in [1, 10000]")
        if self.stop < self.start:
            raise ValueError("'stop' must be >= 'start'")
        if self.count() > MAX_RANGE_VALUES:
            raise ValueError(f"'step' {self.step!r} makes more than {MAX_RANGE_VALUES} values from "
                             f"{self.start!r} to {self.stop!r}; at most {MAX_RANGE_VALUES} (a larger step)")
        return self

    def count(self) -> int:
        """How many values, without making them (huge for a tiny step: checked before)."""
        if self.num is not None:
            return self.num
        span = (self.stop - self.start) / self.step
        return int(math.floor(span + 1e-9)) + 1 if math.isfinite(span) and span < 1e18 else 10**18

    def values(self) -> list[float]:
        if self.num is not None:
            return [float(v) for v in np.linspace(self.start, self.stop, self.num)]
        return [self.start + i * self.step for i in range(self.count())]


class Distribution(_Strict):
    """One random axis: ``uniform: [low, high]``, ``integers: [low, high]`` (inclusive) or
    ``choice: [values]``."""

    uniform: tuple[float, float] | None = None
    integers: tuple[int, int] | None = None
    choice: list[Any] | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> Distribution:
        given = [n for n in ("uniform", "integers", "choice") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of uniform: [low, high], integers: [low, high], choice: [...]")
        pair = self.uniform or self.integers
        if pair is not None and pair[1] < pair[0]:
            raise ValueError("high must be >= low")
        if self.uniform is not None and not math.isfinite(self.uniform[1] - self.uniform[0]):
            raise ValueError("high - low must be a finite number (|bounds| below ~1e308)")
        if self.integers is not None and not (self.integers[0] >= -MAX_INT - 1 and self.integers[1] < MAX_INT):
            raise ValueError(f"integers must lie in [{-MAX_INT - 1}, {MAX_INT - 1}]")
        if self.choice is not None and not self.choice:
            raise ValueError("choice needs at least one value")
        return self

    def draw(self, rng: np.random.Generator) -> Any:
        if self.uniform is not None:
            return float(rng.uniform(*self.uniform))
        if self.integers is not None:
            return int(rng.integers(self.integers[0], self.integers[1], endpoint=True))
        return copy.deepcopy(self.choice[int(rng.integers(len(self.choice)))])

    def support(self) -> list[Any]:
        """Values to range-check: the bounds, or every choice."""
        if self.choice is not None:
            return list(self.choice)
        return list(self.uniform or self.integers)


class RandomSpec(_Strict):
    draws: int
    seed: int = 0
    axes: dict[str, Distribution]

    @model_validator(mode="after")
    def _sizes(self) -> RandomSpec:
        if not 1 <= self.draws <= MAX_CASES:
            raise ValueError(f"'draws' must be in [1, {MAX_CASES}]")
        if self.seed < 0:
            raise ValueError("'seed' must be >= 0")
        if not self.axes:
            raise ValueError("'axes' needs at least one axis")
        return self


class SweepSpec(_Strict):
    name: str
    scenario: str
    description: str = ""
    base: dict[str, Any] = {}
    presets: dict[str, dict[str, dict[str, Any]]] = {}
    cases: list[dict[str, Any]] = []
    grid: dict[str, Any] = {}  # per axis a list of values or a RangeSpec mapping
    random: RandomSpec | None = None


@dataclass(frozen=True)
class Case:
    """One run of a sweep: picklable, self-contained (the scenario file and its overrides)."""

    index: int
    case_id: str
    scenario: str  # absolute path of the base scenario file
    overrides: dict[str, Any] = field(hash=False)  # nested, deep-merged into the scenario mapping
    values: dict[str, Any] = field(hash=False)  # the axis values, as the table shows them


@dataclass(frozen=True)
class Study:
    """A validated study: its cases and the axis names (the table's columns)."""

    name: str
    source: str
    scenario_file: Path
    axes: tuple[str, ...]
    cases: tuple[Case, ...]
    study_hash: str = ""  # of the study's definition and scenario file: marks its table's rows


def deep_merge(base: Mapping, extra: Mapping) -> dict:
    """``extra`` over ``base``, nested mappings merged key by key; poses replaced whole."""
    out = copy.deepcopy(dict(base))
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping) and key not in REPLACED_WHOLE:
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def case_id(scenario: str, overrides: Mapping) -> str:
    """Stable id of a case: a hash of its scenario file and overrides (JSON, keys sorted)."""
    text = json.dumps({"scenario": scenario, "overrides": overrides}, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def resolve_study_file(name_or_path: str) -> Path:
    """A study given as a file path, or by name from ``config/studies/<name>.yaml``."""
    from ship_gnc_common.stack_config import config_dir

    candidate = Path(name_or_path)
    return candidate if candidate.suffix in (".yaml", ".yml") else config_dir() / "studies" / f"{name_or_path}.yaml"


def load_presets(path: Path | None = None) -> dict[str, dict[str, dict]]:
    """The preset table ``group -> name -> overrides`` (``config/studies/presets.yaml``)."""
    from ship_gnc_common.stack_config import config_dir

    path = path or config_dir() / "studies" / "presets.yaml"
    doc = load_yaml_file(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("presets"), dict):
        raise ConfigError(str(path), "presets", "expected a mapping of preset groups")
    for group, table in doc["presets"].items():
        if group not in PRESET_GROUPS or not isinstance(table, dict):
            raise ConfigError(str(path), f"presets.{group}", f"a group is one of {PRESET_GROUPS}, a mapping")
    return doc["presets"]


def _axis(name: str, source: str, key: str) -> Axis:
    """The named axis, or a dotted-path axis into one of the override sections."""
    if name in AXES:
        return AXES[name]
    head = name.split(".", 1)[0]
    if "." in name and head in SECTIONS:
        return Axis("any", "a value of the parameter's type", lambda v: _nested(name, v))
    raise ConfigError(source, key, f"unknown axis (known: {', '.join(AXES)}, or a dotted path into "
                      f"{', '.join(SECTIONS)})")


def _check_cell(value: Any, source: str, key: str) -> None:
    """A value shown in the table (a case name, an axis value) holds no control character:
    the table is one row per line."""
    if isinstance(value, str) and CONTROL.search(value):
        raise ConfigError(source, key, f"{_safe_key(value)!r}: a line break or other control character; "
                          "a value shown in the table is one line of printable text")


def _check_value(axis: Axis, value: Any, presets: Mapping, group: str, source: str, key: str) -> None:
    """One value against its axis's accepted range (ConfigError in one line otherwise)."""
    def bad() -> ConfigError:
        return ConfigError(source, key, f"{_safe_key(repr(value))[:80]} is not {axis.accepted}")
    _check_cell(value, source, key)
    if axis.kind in ("float", "int"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad()
        if isinstance(value, float) and not math.isfinite(value):
            raise bad()
        if not axis.low <= value <= axis.high:  # ints compared exactly (no float() of a huge one)
            raise bad()
        if axis.kind == "int" and not float(value).is_integer():
            raise bad()
    elif axis.kind == "bool" and not isinstance(value, bool):
        raise bad()
    elif axis.kind == "name":
        if not isinstance(value, str) or not value:
            raise bad()
        if group in PRESET_GROUPS and value not in presets.get(group, {}):
            raise ConfigError(source, key, f"unknown preset '{value}' (known {group}: "
                              f"{', '.join(presets.get(group, {})) or 'none'})")
    elif axis.kind == "pose" and (not isinstance(value, dict) or "heading_nautical_deg" not in value):
        raise bad()


def _grid_lists(spec: SweepSpec) -> dict[str, list]:
    """Each grid axis's values (ranges made into lists: their count is checked before)."""
    return {n: v.values() if isinstance(v, RangeSpec) else list(v) for n, v in spec.grid.items()}


def case_count(spec: SweepSpec, named: int) -> tuple[int, str]:
    """How many cases the study makes, and the product that says so, counted from the axes'
    lengths without expanding anything (exact integers: no overflow)."""
    factors = [(n, v.count() if isinstance(v, RangeSpec) else len(v)) for n, v in spec.grid.items()]
    if spec.random is not None:
        factors.append(("random.draws", spec.random.draws))
    if named:
        factors.append(("cases", named))
    return math.prod(f for _, f in factors), " x ".join(f"{f} ({n})" for n, f in factors)


def _draws(spec: RandomSpec | None) -> tuple[list[str], list[tuple]]:
    """Draw *i* of axis *j* comes from its own seed ``(seed, i, j)``: growing ``draws`` or
    adding an axis at the end keeps earlier draws."""
    if spec is None:
        return [], [()]
    names = list(spec.axes)
    rows = []
    for i in range(spec.draws):
        rows.append(tuple(dist.draw(np.random.default_rng([spec.seed, i, j]))
                          for j, dist in enumerate(spec.axes.values())))
    return names, rows


def _problem(value: Any) -> str | None:
    """What makes one scalar unusable in a study, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"{value!r} is not a finite number (NaN and infinity are no parameter of a run)"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INT:
        return f"an integer of {value.bit_length()} bits; integers must lie in [-2^63, 2^63-1]"
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            return "text with a lone surrogate character (not valid UTF-8): write the character itself"
    if value is not None and not isinstance(value, (bool, int, float, str, dict, list)):
        return f"a YAML {type(value).__name__} is not a value of a study (numbers, text, lists, mappings)"
    return None


def _safe_key(key: Any) -> str:
    """A mapping key as it may appear in a one-line message (ASCII, short)."""
    text = key if isinstance(key, str) else repr(key)
    return text.encode("ascii", "backslashreplace").decode()[:80]


def check_document(raw: Any, source: str, prefix: str = "sweep") -> None:
    """The one pass over every value of the study before anything is built from it: no
    NaN/inf, integers within 64 bits, valid text (keys too), only YAML's plain types.
    ConfigError (one line naming file and key) on the first problem.  Iterative: the YAML
    loader already bounds the size and depth."""
    stack: list[tuple[str, Any]] = [(prefix, raw)]
    while stack:
        where, value = stack.pop()
        if isinstance(value, dict):
            for key, item in value.items():
                problem = _problem(key) if isinstance(key, (str, int, float)) else "a key is text or a number"
                if problem is not None:
                    raise ConfigError(source, f"{where}.{_safe_key(key)}", f"bad key: {problem}")
                stack.append((f"{where}.{_safe_key(key)}", item))
        elif isinstance(value, list):
            stack.extend((f"{where}[{i}]", item) for i, item in enumerate(value))
        else:
            problem = _problem(value)
            if problem is not None:
                raise ConfigError(source, where, problem)


def _check_name(name: str, source: str) -> None:
    """The study's name names ``runs/sweep_<name>``: one safe path component."""
    if not NAME_PATTERN.fullmatch(name):
        shown = name.encode("ascii", "backslashreplace").decode()[:60]
        raise ConfigError(source, "sweep.name", f"{shown!r} is not a name: {NAME_ACCEPTED}")


def _validated(model: type[BaseModel], raw: object, source: str, prefix: str) -> Any:
    """``model`` from ``raw``, or ConfigError naming the first bad key (one line)."""
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(_safe_key(p) for p in (prefix, *err["loc"]))
        problem = "a required key is missing" if err["type"] == "missing" else err["msg"]
        raise ConfigError(source, where, problem.removeprefix("Value error, ")) from None


def _named_cases(raw: list[dict[str, Any]], source: str) -> list[tuple[str, dict]]:
    """Named cases: each a ``name`` and override sections (crossed with the grid and draws)."""
    out, names = [], set()
    for index, case in enumerate(raw):
        key = f"sweep.cases[{index}]"
        if not isinstance(case, dict) or not isinstance(case.get("name"), str) or not case["name"]:
            raise ConfigError(source, key, "a case is a mapping with a non-empty 'name' and override sections")
        _check_cell(case["name"], source, f"{key}.name")
        if case["name"] in names:
            raise ConfigError(source, f"{key}.name", f"two cases are named '{case['name']}'")
        names.add(case["name"])
        for section in case:
            if section != "name" and section not in SECTIONS:
                raise ConfigError(source, f"{key}.{section}", f"unknown section (known: name, {', '.join(SECTIONS)})")
        out.append((case["name"], {k: v for k, v in case.items() if k != "name"}))
    return out


def _display(value: Any) -> Any:
    """A table cell: poses and lists as compact JSON."""
    return json.dumps(value, sort_keys=True) if isinstance(value, (dict, list)) else value


def load_study(path: str | Path, presets_file: Path | None = None) -> Study:
    """Read and validate a study file and expand its cases; ConfigError (one line naming file,
    key and the accepted range) on the first problem.  Nothing runs here."""
    from ship_gnc_common.stack_config import resolve_scenario_file

    path = Path(path)
    source = str(path)
    doc = load_yaml_file(path)
    if not isinstance(doc, dict) or set(doc) != {"sweep"}:
        raise ConfigError(source, "", "expected one top-level mapping 'sweep'")
    check_document(doc["sweep"], source)
    spec = _validated(SweepSpec, doc["sweep"], source, "sweep")
    _check_name(spec.name, source)
    for axis, values in spec.grid.items():
        if isinstance(values, dict):
            spec.grid[axis] = _validated(RangeSpec, values, source, f"sweep.grid.{axis}")
        elif not isinstance(values, list) or not values:
            raise ConfigError(source, f"sweep.grid.{axis}", "a non-empty list of values or "
                              "{start, stop, step | num}")
    for key in spec.base:
        if key not in SECTIONS:
            raise ConfigError(source, f"sweep.base.{key}", f"unknown section (known: {', '.join(SECTIONS)})")
    presets = {g: dict(t) for g, t in load_presets(presets_file).items()}
    for group, table in spec.presets.items():
        if group not in PRESET_GROUPS:
            raise ConfigError(source, f"sweep.presets.{group}", f"unknown group (known: {', '.join(PRESET_GROUPS)})")
        for name, overrides in table.items():
            for section in overrides:
                if section not in SECTIONS:
                    raise ConfigError(source, f"sweep.presets.{group}.{name}.{section}",
                                      f"unknown section (known: {', '.join(SECTIONS)})")
        presets.setdefault(group, {}).update(table)
    if not spec.grid and spec.random is None and not spec.cases:
        raise ConfigError(source, "sweep", "give named 'cases', a 'grid' of axis values, 'random' draws, or some")
    named = _named_cases(spec.cases, source)
    count, product = case_count(spec, len(named))
    if count > MAX_CASES:
        raise ConfigError(source, "sweep", f"{count} cases ({product}); at most {MAX_CASES}: split the study")
    grid = _grid_lists(spec)
    draw_names = list(spec.random.axes) if spec.random is not None else []
    both = set(grid) & set(draw_names)
    if both:
        raise ConfigError(source, f"sweep.random.axes.{sorted(both)[0]}", "this axis is also in the grid")
    checks = [(n, f"sweep.grid.{n}", values) for n, values in grid.items()]
    if spec.random is not None:
        checks += [(n, f"sweep.random.axes.{n}", spec.random.axes[n].support()) for n in draw_names]
    for name, key, values in checks:
        axis = _axis(name, source, key)
        for value in values:
            _check_value(axis, value, presets, name, source, key)
    grid_names = list(grid)
    grid_rows = list(itertools.product(*grid.values())) if grid else [()]
    draw_rows = _draws(spec.random)[1]
    scenario_file = resolve_scenario_file(spec.scenario).resolve()
    if not scenario_file.is_file():
        raise ConfigError(source, "sweep.scenario", f"no scenario file {scenario_file}")
    names = (["case"] if named else []) + grid_names + draw_names
    cases, seen = [], {}
    for index, (c, g, d) in enumerate(itertools.product(named or [("", {})], grid_rows, draw_rows)):
        overrides = deep_merge(spec.base, c[1])
        values = dict(zip(names, ((c[0],) if named else ()) + g + d))
        for name, value in values.items():
            if name == "case":
                continue
            extra = presets[name][value] if name in PRESET_GROUPS else _axis(name, source, "").apply(value)
            overrides = deep_merge(overrides, extra)
        cid = case_id(str(scenario_file), overrides)
        if cid in seen:
            raise ConfigError(source, "sweep", f"cases {seen[cid]} and {index} are the same case ({values})")
        seen[cid] = index
        cases.append(Case(index, cid, str(scenario_file), overrides, {k: _display(v) for k, v in values.items()}))
    return Study(spec.name, source, scenario_file, tuple(names), tuple(cases),
                 study_hash(doc["sweep"], scenario_file))


def study_hash(definition: Mapping, scenario_file: Path) -> str:
    """16 hex digits of the study's definition (as read, keys sorted) and its scenario file's
    path: the same file gives the same hash; any edit (a grown ``draws`` too) another."""
    text = json.dumps({"sweep": definition, "scenario_file": str(scenario_file)}, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=16)
def _base_scenario(path: str) -> dict:
    doc = load_yaml_file(Path(path))
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict):
        raise ConfigError(path, "scenario", "expected one top-level mapping 'scenario'")
    return doc["scenario"]


def merged_scenario(case: Case) -> dict:
    """The case's full ``scenario:`` mapping (base file + overrides), map path made absolute,
    for a scenario file of its own (the graph runner writes one)."""
    base_file = Path(case.scenario)
    scenario = deep_merge(_base_scenario(case.scenario), case.overrides)
    scenario["map"] = str((base_file.parent / str(scenario["map"])).resolve())
    vessel = str(scenario.get("vessel", ""))
    if vessel.endswith((".yaml", ".yml")):
        scenario["vessel"] = str((base_file.parent / vessel).resolve())
    return scenario


def effective_current(case: Case) -> tuple[float, float]:
    """The case's current speed (m/s) and set (deg toward, nautical), base file included."""
    current = merged_scenario(case).get("disturbances", {}).get("current", {}) or {}
    return float(current.get("speed_mps", 0.0)), float(current.get("set_toward_deg", 0.0))
