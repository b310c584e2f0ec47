"""What the interop tests share, imported by name (``from interop_kit import ...``): the
repository, this venv and :func:`run_tool`.  The fixtures are in ``interop/conftest.py``; a
module named ``conftest`` is not imported by name, since the repository's own ``conftest.py``
(the suite's fixtures) has the same module name and pytest keeps only one of them in
``sys.modules``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)


def run_tool(env: dict[str, str], *argv: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """One ``ros2 ...`` command, output captured (stderr folded into stdout)."""
    return subprocess.run(list(argv), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=timeout, check=False)
