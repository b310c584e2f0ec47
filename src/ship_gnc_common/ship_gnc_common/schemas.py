"""The one validation layer of ship-gnc's files: strict pydantic models and the limits.

Every file a user writes (scenario, map, vessel, study) is validated here, or by a model
built from these pieces in the package that owns the file type
(``ship_guidance.file_schemas`` for scenarios and maps, ``ship_gnc_sim.study`` for
studies, the vessel model below), before anything uses it:

* **types, strictly**: no bool for a number (``true`` is not a time limit), no float for
  an integer (seed ``1.5`` is refused, not truncated), no number for a string;
* **finiteness**: NaN and infinities are refused everywhere;
* **physical ranges**: each number has an accepted range, and an error names it;
* **strict keys**: an unknown key is refused by name, a missing one too.

A :class:`pydantic.ValidationError` becomes one :class:`ConfigError`: one line with the
file, the dotted key and the accepted range.  Why pydantic: the schemas are declarative
(one line per key), strict mode gives exactly the type rules above, and its validator is
compiled, so a map with 10^5 vertices validates in milliseconds.
"""

from __future__ import annotations

import math
import types
import typing
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError

from ship_gnc_common.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


class StrictModel(BaseModel):
    """Strict types, unknown keys refused, immutable."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)


def _show(value: object) -> str:
    """A short repr for error messages (a huge value must not make a huge line)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _fmt(value: float) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


def range_text(lo: float, hi: float, unit: str = "", lo_open: bool = False, hi_open: bool = False) -> str:
    """``[0, 5] m/s`` / ``(0, 1e+06] s``: an accepted range as the errors state it."""
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"
    return f"{left}{_fmt(lo)}, {_fmt(hi)}{right}" + (f" {unit}" if unit else "")


def _as_float(value: object, accepted: str) -> float:
    """``value`` as a finite float; bool, strings, None and non-finite numbers are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"expected a number in {accepted}, got {_show(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise ValueError(f"{_show(value)} is outside the accepted range {accepted}") from None
    if not math.isfinite(number):
        raise ValueError(f"{_show(value)} is not finite; accepted range {accepted}")
    return number


def number_check(lo: float, hi: float, unit: str = "", *, lo_open: bool = False,
                 hi_open: bool = False) -> Callable[[object], float]:
    """A check that returns ``value`` as a float in the range, or raises ValueError naming it."""
    accepted = range_text(lo, hi, unit, lo_open, hi_open)

    def check(value: object) -> float:
        number = _as_float(value, accepted)
        low_ok = number > lo if lo_open else number >= lo
        high_ok = number < hi if hi_open else number <= hi
        if not (low_ok and high_ok):
            raise ValueError(f"{_show(value)} is outside the accepted range {accepted}")
        return number

    return check


def Number(lo: float, hi: float, unit: str = "", *, lo_open: bool = False, hi_open: bool = False) -> Any:  # noqa: N802
    """A finite float field in ``[lo, hi]`` (open ends optional), ints accepted, bool refused."""
    return Annotated[float, BeforeValidator(number_check(lo, hi, unit, lo_open=lo_open, hi_open=hi_open))]


def Integer(lo: int, hi: int) -> Any:  # noqa: N802
    """An int field in ``[lo, hi]``: bool and floats (even ``1.0``) refused."""
    accepted = range_text(lo, hi)

    def check(value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"expected an integer in {accepted}, got {_show(value)}")
        if not lo <= value <= hi:
            raise ValueError(f"{_show(value)} is outside the accepted range {accepted}")
        return value

    return Annotated[int, BeforeValidator(check)]


def Text(max_length: int = 200) -> Any:  # noqa: N802
    """A non-empty string of at most ``max_length`` characters, one line."""
    def check(value: object) -> str:
        if not isinstance(value, str):
            raise ValueError(f"expected a string, got {_show(value)}")
        if not value.strip():
            raise ValueError("expected a non-empty string")
        if len(value) > max_length:
            raise ValueError(f"a string of {len(value)} characters, more than the limit of {max_length}")
        return value

    return Annotated[str, BeforeValidator(check)]


def Flag() -> Any:  # noqa: N802
    """A bool field: only ``true``/``false`` (not 0/1, not "yes")."""
    def check(value: object) -> bool:
        if not isinstance(value, bool):
            raise ValueError(f"expected true or false, got {_show(value)}")
        return value

    return Annotated[bool, BeforeValidator(check)]


# ---- from a pydantic error to one line naming the key ---------------------------------

_TYPE_WORDS = {
    "dict_type": "expected a mapping", "model_type": "expected a mapping",
    "model_attributes_type": "expected a mapping",
    "list_type": "expected a list", "tuple_type": "expected a list", "string_type": "expected a string",
    "bool_type": "expected true or false", "int_type": "expected an integer", "float_type": "expected a number",
}


def dotted_key(root: str, loc: tuple) -> str:
    """``('start', 'x_east_m')`` under ``scenario`` -> ``scenario.start.x_east_m``; ints as ``[i]``."""
    key = root
    for part in loc:
        if isinstance(part, int):
            key += f"[{part}]"
        else:
            key = f"{key}.{part}" if key else str(part)
    return key


def _known_keys(model: type[BaseModel], loc: tuple) -> list[str] | None:
    """The keys the model accepts where ``loc`` (minus its last part) points, when it is a model."""
    current: Any = model
    for part in loc[:-1]:
        current = _unwrap(current)
        if isinstance(part, int):
            args = typing.get_args(current)
            current = args[0] if args else None
        elif isinstance(current, type) and issubclass(current, BaseModel) and part in current.model_fields:
            current = current.model_fields[part].annotation
        else:
            return None
    current = _unwrap(current)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return sorted(current.model_fields)
    return None


def _unwrap(annotation: Any) -> Any:
    """Strip Annotated and Optional around a model or list type."""
    for _ in range(10):
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
            continue
        if origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(args) == 1:
                annotation = args[0]
                continue
        return annotation
    return annotation


def problem_text(error: dict, model: type[BaseModel] | None = None) -> str:
    """One pydantic error as a short problem statement."""
    kind, msg = error.get("type", ""), str(error.get("msg", ""))
    if kind == "missing":
        return "missing key"
    if kind == "extra_forbidden":
        known = _known_keys(model, tuple(error.get("loc", ()))) if model is not None else None
        return "unknown key" + (f" (known: {', '.join(known)})" if known else "")
    if kind == "value_error":
        return msg.removeprefix("Value error, ")
    if kind == "literal_error":
        return f"{msg.replace('Input should be', 'expected')}, got {_show(error.get('input'))}"
    if kind in _TYPE_WORDS:
        return f"{_TYPE_WORDS[kind]}, got {_show(error.get('input'))}"
    if kind in ("too_short", "too_long"):
        return f"{msg.replace('Input should', 'should')}"
    return f"{msg}, got {_show(error.get('input'))}"


def validate(model: type[M], data: object, source: str, root: str = "") -> M:
    """``model`` validated from ``data``; the first error as one :class:`ConfigError` line."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        error = exc.errors(include_url=False)[0]
        raise ConfigError(source, dotted_key(root, tuple(error["loc"])), problem_text(error, model)) from None
    except RecursionError:
        raise ConfigError(source, root, "nested too deeply") from None


# ---- physical ranges shared by the scenario schema and the plant's own parameter check ----

ANGLE_DEG = (-360.0, 360.0, "deg")
# flat plant parameter name -> (lo, hi, unit): what a scenario's ``disturbances`` (or a
# parameter file) may set; the plant refuses the same values at its own start-up.
# The bounds are estimates of what is physical, generous on purpose: currents up to 10 m/s
# (the fastest tidal races run at about 20 kn), wind up to 70 m/s (hurricane force starts
# at 32.7 m/s on the Beaufort scale), air density 0.9-1.6 kg/m^3 (sea-level air is about
# 1.2-1.4 over -30..+40 C), bias forces two orders of magnitude above a 25 000 t ferry's
# thrusters, noise far above any position sensor a ship docks with.
PLANT_RANGES: dict[str, tuple[float, float, str]] = {
    "current.speed_mps": (0.0, 10.0, "m/s"),
    "current.set_toward_deg": ANGLE_DEG,
    "current.variation_sigma_mps": (0.0, 5.0, "m/s"),
    "current.variation_time_constant_s": (1.0, 1.0e6, "s"),
    "wind.speed_mps": (0.0, 70.0, "m/s"),
    "wind.from_deg": ANGLE_DEG,
    "wind.air_density_kg_m3": (0.9, 1.6, "kg/m^3"),
    "bias.force_north_n": (-1.0e8, 1.0e8, "N"),
    "bias.force_east_n": (-1.0e8, 1.0e8, "N"),
    "bias.moment_down_nm": (-1.0e11, 1.0e11, "N*m"),
    "noise.position_sigma_m": (0.0, 100.0, "m"),
    "noise.heading_sigma_deg": (0.0, 45.0, "deg"),
    "noise.velocity_sigma_mps": (0.0, 10.0, "m/s"),
    "noise.yaw_rate_sigma_degps": (0.0, 10.0, "deg/s"),
}
SEED_RANGE = (0, 2**63 - 1)  # a ROS integer parameter is int64


def check_plant_ranges(params: dict[str, object], source: str) -> None:
    """Refuse a plant parameter of :data:`PLANT_RANGES` outside its range (one line, named)."""
    for name, (lo, hi, unit) in PLANT_RANGES.items():
        if name in params:
            try:
                number_check(lo, hi, unit)(params[name])
            except ValueError as exc:
                raise ConfigError(source, name, str(exc)) from None
    if "seed" in params:
        seed = params["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or not SEED_RANGE[0] <= seed <= SEED_RANGE[1]:
            raise ConfigError(source, "seed", f"expected an integer in {range_text(*SEED_RANGE)}, got {_show(seed)}")


# ---- vessel files (config/vessels/*.yaml) ----------------------------------------------
# The structure is checked here; each {value, unit} quantity is converted and checked for
# its dimension by ship_gnc_common.units, and the SI values against VESSEL_RANGES in
# ship_gnc_model.vessel (ranges there depend on the vessel's own length and mass).

class Quantity(StrictModel):
    """``{value: ..., unit: ...}``; value and unit are checked with the key's dimension."""

    value: Any
    unit: Any


MatrixEntry = Number(-1.0e16, 1.0e16)
Matrix3 = Annotated[list[Annotated[list[MatrixEntry], BeforeValidator(lambda v: _length3(v, "row"))]],
                    BeforeValidator(lambda v: _length3(v, "matrix"))]


def _length3(value: object, what: str) -> object:
    if not isinstance(value, list) or len(value) != 3:
        raise ValueError(f"expected a 3x3 list of lists (a {what} of 3), got {_show(value)}")
    return value


class RigidBodyFile(StrictModel):
    x_g: Quantity
    radius_of_gyration_z: Quantity


class QuadraticDampingFile(StrictModel):
    surge: Quantity
    sway: Quantity
    yaw: Quantity


class ThrustersFile(StrictModel):
    time_constants: Quantity
    min: Quantity
    max: Quantity
    max_rate: Quantity
    # the largest surge force astern (N, a magnitude); default: the surge bound of ``min``
    astern_max_force_n: Number(0.0, 1.0e8, "N", lo_open=True) = None


class WindageFile(StrictModel):
    frontal_area: Quantity
    lateral_area: Quantity
    cx: Quantity
    cy: Quantity
    cn: Quantity


class VesselBody(StrictModel):
    name: Text(100)
    description: Text(500) = None
    source: Text(1000)
    length: Quantity
    beam: Quantity
    draft: Quantity
    mass: Quantity
    gravity: Quantity
    rigid_body: RigidBodyFile
    mass_matrix_bis: Matrix3 = None  # absent: None; an explicit null is refused
    damping_matrix_bis: Matrix3 = None
    mass_matrix_si: Matrix3 = None
    damping_matrix_si: Matrix3 = None
    quadratic_damping: QuadraticDampingFile
    thrusters: ThrustersFile
    windage: WindageFile


class VesselFile(StrictModel):
    vessel: VesselBody
