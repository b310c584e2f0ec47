"""What the tests of every package share (not product code): the repository's paths, the
``ship-gnc`` command as a user runs it, scenario copies, and waits on DDS matching.

Importable from any package's tests (``src/<pkg>/test/``) through pytest's ``pythonpath``
(pyproject.toml puts ``tools/`` on it); the fixtures are in the repository's root conftest.py.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "config"
SHIP_GNC = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"


def ship_gnc(*args: str, timeout: float = 600.0) -> subprocess.CompletedProcess:
    """``ship-gnc ARGS`` as installed in this venv, on loopback, output captured."""
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    return subprocess.run([str(SHIP_GNC), *args], capture_output=True, text=True, timeout=timeout, env=env)


def scenario_copy(tmp_path: Path, name: str, extra: str = "", replace: tuple[str, str] | None = None) -> Path:
    """config/scenarios/<name>.yaml copied into ``tmp_path`` (map path made absolute), with
    ``replace`` applied and ``extra`` appended."""
    text = (CONFIG / "scenarios" / f"{name}.yaml").read_text()
    text = text.replace("../maps/", str(CONFIG / "maps") + "/")
    if replace:
        text = text.replace(*replace)
    path = tmp_path / f"{name}_variant.yaml"
    path.write_text(text + extra)
    return path


def wait_until_matched(publisher, subscription, probes, timeout_s: float = 30.0) -> None:
    """Spin ``probes`` until ``publisher`` and ``subscription`` have matched each other
    (discovery takes 0.1 to ~2 s here: a condition, never a fixed sleep)."""
    deadline = time.monotonic() + timeout_s
    while not (publisher.get_subscription_count() and subscription.get_publisher_count()):
        assert time.monotonic() < deadline, "the publisher and the subscription never matched"
        for probe in probes:
            probe.spin_once(0.02)
