"""Quantities with explicit units in YAML files, converted to SI once at load time.

A quantity is written ``{value: 6000, unit: t}`` (scalar) or
``{value: [4.0e6, 1.0e6, 4.0e8], unit: [N, N, N*m]}`` (one unit per element).
Each key of a schema says which dimension it needs, so a length given in kg is
refused with the key's name instead of silently becoming a wrong ship.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ship_gnc_common.errors import ConfigError

# unit symbol -> (dimension, factor to SI)
_UNITS: dict[str, tuple[str, float]] = {
    "1": ("dimensionless", 1.0),
    "m": ("length", 1.0),
    "km": ("length", 1000.0),
    "nmi": ("length", 1852.0),
    "m^2": ("area", 1.0),
    "kg": ("mass", 1.0),
    "t": ("mass", 1000.0),
    "s": ("time", 1.0),
    "min": ("time", 60.0),
    "N": ("force", 1.0),
    "kN": ("force", 1.0e3),
    "MN": ("force", 1.0e6),
    "N*m": ("moment", 1.0),
    "kN*m": ("moment", 1.0e3),
    "MN*m": ("moment", 1.0e6),
    "m/s": ("speed", 1.0),
    "kn": ("speed", 1852.0 / 3600.0),
    "m/s^2": ("acceleration", 1.0),
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "rad/s": ("angular_speed", 1.0),
    "deg/s": ("angular_speed", math.pi / 180.0),
    "kg/m": ("mass_per_length", 1.0),
    "kg*m": ("mass_length", 1.0),
    "kg*m^2": ("inertia", 1.0),
    "kg/m^3": ("density", 1.0),
    "N/s": ("force_rate", 1.0),
    "kN/s": ("force_rate", 1.0e3),
    "N*m/s": ("moment_rate", 1.0),
    "MN*m/s": ("moment_rate", 1.0e6),
}


@dataclass(frozen=True)
class Where:
    """Location of a value for error messages: the file and the dotted key."""

    source: str
    key: str

    def child(self, name: str | int) -> Where:
        """The location of a nested key or list element."""
        suffix = f"[{name}]" if isinstance(name, int) else f".{name}"
        return Where(self.source, f"{self.key}{suffix}" if self.key else str(name))


def to_si(raw: object, dims: str | list[str], where: Where) -> float | list[float]:
    """Convert one ``{value, unit}`` mapping to SI.

    ``dims`` is one dimension for a scalar, or one dimension per element for a list.
    Raises :class:`ConfigError` naming ``where`` for a missing value or unit, a unit
    that does not exist, a unit of the wrong dimension, or a non-finite number.
    """
    if not isinstance(raw, dict) or set(raw) != {"value", "unit"}:
        raise ConfigError(where.source, where.key, "expected a mapping {value: ..., unit: ...}")
    value, unit = raw["value"], raw["unit"]
    if isinstance(dims, str):
        if isinstance(value, list):
            raise ConfigError(where.source, where.key, "expected a single number, got a list")
        return _convert(value, unit, dims, where)
    if not isinstance(value, list) or len(value) != len(dims):
        raise ConfigError(where.source, where.key, f"expected a list of {len(dims)} numbers")
    units = unit if isinstance(unit, list) else [unit] * len(dims)
    if len(units) != len(dims):
        raise ConfigError(where.source, where.key, f"expected {len(dims)} units, got {len(units)}")
    return [_convert(v, u, d, where.child(i)) for i, (v, u, d) in enumerate(zip(value, units, dims))]


def _convert(value: object, unit: object, dim: str, where: Where) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(where.source, where.key, f"value {value!r} is not a number")
    try:  # an integer beyond the float range (YAML reads 1e400 as inf, but 10**400 written out as an int)
        number = float(value)
    except OverflowError:
        raise ConfigError(where.source, where.key, f"value {str(value)[:20]}... is beyond the float range") from None
    if not math.isfinite(number):
        raise ConfigError(where.source, where.key, f"value {value!r} is not finite")
    if not isinstance(unit, str) or unit not in _UNITS:
        raise ConfigError(where.source, where.key, f"unknown unit {unit!r}")
    unit_dim, factor = _UNITS[unit]
    if unit_dim != dim:
        raise ConfigError(
            where.source, where.key, f"unit {unit!r} is a {unit_dim} unit, expected a {dim} unit"
        )
    return float(value) * factor
