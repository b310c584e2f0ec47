"""Range checks of flat parameters, with errors that name the parameter (no rclpy)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import ParamValue


@dataclass(frozen=True)
class ParamChecks:
    """``p[name]`` as a float, refused with a :class:`ConfigError` unless in range."""

    p: dict[str, ParamValue]
    source: str

    def finite(self, name: str) -> float:
        value = float(self.p[name])
        if not math.isfinite(value):
            raise ConfigError(self.source, name, f"must be finite, got {value}")
        return value

    def non_negative(self, name: str) -> float:
        value = float(self.p[name])
        if not (math.isfinite(value) and value >= 0.0):
            raise ConfigError(self.source, name, f"must be >= 0 (and finite), got {value}")
        return value

    def positive(self, name: str) -> float:
        value = float(self.p[name])
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(self.source, name, f"must be > 0 (and finite), got {value}")
        return value
