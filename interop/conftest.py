"""The interop suite's fixtures: it runs the real ROS 2 tools (whatever ``ros2`` is on PATH)
against this project's install in ``.venv``, and fails, loudly, when there is no ``ros2``.
What tests import by name is in ``interop_kit.py``."""

from __future__ import annotations

import os
import shutil

import pytest

from interop_kit import VENV


@pytest.fixture(scope="session")
def ros2() -> str:
    """Path of ``ros2``; every test fails (not skips) without it."""
    path = shutil.which("ros2")
    if path is None:
        pytest.fail("no `ros2` on PATH: source a ROS 2 Jazzy install with ros2cli, launch and rosbag2 (mcap) "
                    "(e.g. `source /opt/ros/jazzy/setup.bash`) and rerun `make interop`", pytrace=False)
    return path


@pytest.fixture(scope="session")
def domain():
    """A ROS domain of our own for the whole session (leased as the harness leases them)."""
    from ship_gnc_bringup.harness import DomainLease

    lease = DomainLease()
    yield lease.domain_id
    lease.release()


@pytest.fixture(scope="session")
def ros_env(ros2, domain) -> dict[str, str]:
    """The tools' environment: this venv in front of the ament prefixes, loopback only."""
    prefixes = [str(VENV), *[p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]]
    env = {**os.environ, "AMENT_PREFIX_PATH": os.pathsep.join(prefixes), "ROS_DOMAIN_ID": str(domain),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env

