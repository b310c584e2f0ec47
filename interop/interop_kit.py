"""What the interop tests share, imported by name (``from interop_kit import ...``): the
repository, this venv and :func:`run_tool`.  The fixtures are in ``interop/conftest.py``; a
module named ``conftest`` is not imported by name, since the repository's own ``conftest.py``
(the suite's fixtures) has the same module name and pytest keeps only one of them in
``sys.modules``."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
# what ``ros2 bag play`` says of /tf and /tf_static where tf2_msgs is not installed (the wheels
# have none): it ignores both topics ("Ignoring a topic ..."), and at the first message on one
# of them warns once per player (rosbag2_transport player.cpp, RCUTILS_LOG_WARN_ONCE) that it
# has no publisher for it; it plays every other topic and exits 0
TF_NOT_INSTALLED = re.compile(r"\[WARN\].*(Ignoring a topic '/tf(_static)?', reason: .*tf2_msgs"
                              r"|Publisher for topic '/tf(_static)?' not found)")


def run_tool(env: dict[str, str], *argv: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """One ``ros2 ...`` command, output captured (stderr folded into stdout)."""
    return subprocess.run(list(argv), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=timeout, check=False)


def ship_gnc_report(bag: Path, env: dict[str, str], out: Path, *options: str) -> dict:
    """``ship-gnc report BAG --json OUT`` (exit 0 asserted): the report as a dict."""
    done = subprocess.run([str(VENV / "bin" / "ship-gnc"), "report", str(bag), "--json", str(out), *options],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(out.read_text())
