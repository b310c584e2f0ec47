"""Shared fixtures: the installed config, and the rule that DDS stays on loopback."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "config"

# Any rclpy context this test process makes stays on loopback (the harness also sets it).
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# The venv is the install prefix (colcon --merge-install into it), as `make test` sets it.
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


@pytest.fixture(scope="session")
def ferry():
    """The ro-pax ferry as loaded from config/vessels."""
    from ship_gnc_model.vessel import load_vessel

    return load_vessel(CONFIG / "vessels" / "ropax_ferry.yaml")


@pytest.fixture(scope="session")
def supply():
    """Fossen's supply vessel as loaded from config/vessels."""
    from ship_gnc_model.vessel import load_vessel

    return load_vessel(CONFIG / "vessels" / "supply_vessel.yaml")


@pytest.fixture
def leased_domain():
    """A ROS domain id of this test's own, leased as the harness leases a graph's (100-199,
    file lock): a process a test starts outside a Graph (a node refusing to start, a replay)
    never shares a domain with a graph another test or a parallel suite runs on this machine
    (a fixed id such as 41 or 42, the Makefile's default, could be anyone's)."""
    from ship_gnc_bringup.harness import DomainLease

    lease = DomainLease()
    try:
        yield lease.domain_id
    finally:
        lease.release()


def wait_until_matched(publisher, subscription, probes, timeout_s: float = 30.0) -> None:
    """Spin ``probes`` until ``publisher`` and ``subscription`` have matched each other
    (discovery takes 0.1 to ~2 s here: a condition, never a fixed sleep)."""
    deadline = time.monotonic() + timeout_s
    while not (publisher.get_subscription_count() and subscription.get_publisher_count()):
        assert time.monotonic() < deadline, "the publisher and the subscription never matched"
        for probe in probes:
            probe.spin_once(0.02)
