"""Safe YAML loading (no code is ever evaluated) that reads ``6e6`` as a number.

PyYAML follows YAML 1.1, where ``6e6`` or ``3.6e3`` (no sign in the exponent) are
strings; YAML 1.2, ROS 2 parameter files and most humans read them as floats.  This
loader adds the YAML 1.2 float pattern to ``yaml.SafeLoader`` and nothing else.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from ship_gnc_common.errors import ConfigError


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def load_yaml_text(text: str, source: str) -> object:
    """Parse YAML text; a syntax error becomes a :class:`ConfigError` naming ``source``."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as exc:
        raise ConfigError(source, "", f"not valid YAML: {exc}") from None


def load_yaml_file(path: str | Path) -> object:
    """Read and parse a YAML file, naming the file in any error."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "", "file does not exist")
    return load_yaml_text(path.read_text(), str(path))
