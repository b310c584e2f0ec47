"""The files a run was planned with (scenario, map, vessel) as one text (no rclpy).

Guidance publishes it latched on ``guidance/run_files`` (std_msgs/String), so any recorder,
rosbag2's own included, puts the run's inputs into the bag; the ship-gnc recorder also
stores each file as an MCAP attachment.  ``ship-gnc report`` reads the vessel's size and
thrust limits from there (hull clearance, saturation), not from a file beside the bag.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import load_yaml_text

ROLES = ("scenario", "map", "vessel")
MEDIA_TYPES = {"scenario": "application/yaml", "map": "application/geo+json", "vessel": "application/yaml"}
MAX_FILE_BYTES = 4 * 1024 * 1024  # one file; the project's maps are a few kB


@dataclass(frozen=True)
class RunFile:
    """One input file of the run: its role, file name and text."""

    role: str
    name: str
    text: str

    @property
    def media_type(self) -> str:
        return MEDIA_TYPES[self.role]


def read_run_files(scenario_file: str | Path, map_file: str | Path, vessel_file: str | Path,
                   map_text: str | None = None) -> list[RunFile]:
    """The three files (the ones the mission was just planned from): the map as the text the
    checked loader read (``map_text``, ``HarbourMap.text``: never a second read of a file that
    may have changed since), the others as they are on disk now."""
    out = []
    for role, path in zip(ROLES, (scenario_file, map_file, vessel_file)):
        path = Path(path)
        if role == "map" and map_text:
            out.append(RunFile(role, path.name, map_text))
            continue
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError(str(path), "", f"larger than {MAX_FILE_BYTES} bytes: not put into the bag")
        out.append(RunFile(role, path.name, path.read_text()))
    return out


def run_files_text(files: list[RunFile]) -> str:
    """The one YAML text of ``guidance/run_files``."""
    return yaml.safe_dump({"run_files": [{"role": f.role, "name": f.name, "text": f.text} for f in files]},
                          sort_keys=False, allow_unicode=True)


def parse_run_files(text: str, source: str) -> list[RunFile]:
    """The files of a ``guidance/run_files`` text; a ConfigError naming ``source`` when damaged."""
    doc = load_yaml_text(text, source)
    entries = doc.get("run_files") if isinstance(doc, dict) else None
    if not isinstance(entries, list):
        raise ConfigError(source, "run_files", "expected a list of {role, name, text}")
    out = []
    for i, entry in enumerate(entries):
        if not (isinstance(entry, dict) and entry.get("role") in ROLES
                and all(isinstance(entry.get(k), str) for k in ("name", "text"))):
            raise ConfigError(source, f"run_files[{i}]", f"expected role (one of {list(ROLES)}), name and text")
        out.append(RunFile(entry["role"], entry["name"], entry["text"]))
    return out
