"""Where ``ros2 run <package> <executable>`` finds an installed executable.

Below every package that starts one: the harness starts node processes with it, and the
studies and sweeps run ``ship-gnc run`` by it, so neither needs the other to find a program.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


class NotInstalled(RuntimeError):
    """The package is not in the ament index, or has no such executable."""


def default_ament_prefix_path() -> str:
    """AMENT_PREFIX_PATH, or this interpreter's prefix (the venv ship-gnc is installed in)."""
    return os.environ.get("AMENT_PREFIX_PATH") or sys.prefix


def executable_path(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>`` as ros2cli resolves it via AMENT_PREFIX_PATH."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    os.environ["AMENT_PREFIX_PATH"] = default_ament_prefix_path()

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise NotInstalled(
            f"package '{package}' is not in the ament index "
            f"(AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r})") from None
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise NotInstalled(f"no executable {path} for '{package} {executable}'")
    return path
