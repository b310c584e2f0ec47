"""The stack's parameter file (``config/ship_gnc.yaml``): find, read, flatten (no rclpy).

One YAML keyed by node name with ``ros__parameters`` (Nav2's convention) holds the
default of every tunable.  Nodes declare exactly the keys found there, so a key in a
user's file that the defaults do not know is an error, not a silent no-op.
"""

from __future__ import annotations

import copy
import functools
import math
import os
import sys
from pathlib import Path

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_specs import finite_number
from ship_gnc_common.safe_yaml import load_yaml_file

PACKAGE = "ship_gnc_common"
STACK_FILE = "ship_gnc.yaml"
ParamValue = bool | int | float | str | list


def config_dir() -> Path:
    """Installed config directory (``share/ship_gnc_common/config``).

    ``SHIP_GNC_CONFIG_DIR`` overrides it, e.g. to run against a working copy.
    """
    override = os.environ.get("SHIP_GNC_CONFIG_DIR")
    if override:
        return Path(override)
    if not os.environ.get("AMENT_PREFIX_PATH"):
        # Not sourced: the interpreter's own prefix (the venv) is the install prefix.
        return Path(sys.prefix) / "share" / PACKAGE / "config"
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(PACKAGE)) / "config"


def default_stack_file() -> Path:
    """Path of the default stack parameter file."""
    return config_dir() / STACK_FILE


def resolve_vessel_file(name_or_path: str) -> Path:
    """A vessel given as a file path, or by name from ``config/vessels/<name>.yaml``."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml"):
        return candidate
    return config_dir() / "vessels" / f"{name_or_path}.yaml"


def flatten(tree: dict, prefix: str = "") -> dict[str, ParamValue]:
    """Nested mapping to ROS dotted parameter names (``a: {b: 1}`` -> ``a.b``)."""
    flat: dict[str, ParamValue] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def node_defaults(node_name: str, path: str | Path | None = None) -> dict[str, ParamValue]:
    """Flat defaults of ``node_name`` from the stack file (the installed one by default)."""
    path = Path(path) if path is not None else default_stack_file()
    stat = path.stat() if path.is_file() else None
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size) if stat else None
    # a sweep builds every node's defaults per case: parse the file once per version of it
    doc = copy.deepcopy(_parsed_stack_file(*key)) if key else load_yaml_file(path)
    if not isinstance(doc, dict):
        raise ConfigError(str(path), "", "expected a mapping of node names")
    section = doc.get(node_name)
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        raise ConfigError(str(path), f"{node_name}.ros__parameters", "missing")
    return flatten(section["ros__parameters"])


@functools.lru_cache(maxsize=8)
def _parsed_stack_file(path: str, mtime_ns: int, size: int) -> object:
    return load_yaml_file(path)


def check_known(given: dict[str, object], known: dict[str, ParamValue], source: str) -> None:
    """Refuse any parameter name in ``given`` that ``known`` does not declare."""
    ignored = {"use_sim_time"}
    for name in sorted(set(given) - set(known) - ignored):
        raise ConfigError(source, name, "unknown parameter (not in config/ship_gnc.yaml)")


def resolve_scenario_file(name_or_path: str) -> Path:
    """A scenario given as a file path, or by name from ``config/scenarios/<name>.yaml``."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml"):
        return candidate
    return config_dir() / "scenarios" / f"{name_or_path}.yaml"


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def coerce(value: object, default: ParamValue, source: str, name: str) -> ParamValue:
    """Check ``value`` has the type of ``default`` (strictly: no bool for a number, no float
    for an integer, finite floats, list elements of the default's element type); integers
    are accepted for floats."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, float):
        ok = finite_number(value)
        value = float(value) if ok else value
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, str):
        ok = isinstance(value, str)
    else:
        ok = isinstance(value, (list, tuple)) and len(value) == len(default)
        if ok and default and isinstance(default[0], float):
            ok = all(_is_number(v) and math.isfinite(float(v)) for v in value)
            value = [float(v) for v in value] if ok else value
        elif ok and default:
            kind = type(default[0])
            ok = all(type(v) is kind for v in value)
    if not ok:
        shown = repr(value)
        shown = shown if len(shown) <= 60 else shown[:57] + "..."
        raise ConfigError(source, name, f"expected {type(default).__name__} like {default!r}, got {shown}"
                          + (" (finite)" if isinstance(default, float) else ""))
    return value
