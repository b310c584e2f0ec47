"""Fixtures for every package's tests (src/<pkg>/test/, tools/test/): the vessels as loaded
from config/, a leased ROS domain, and the rule that DDS stays on loopback.

Helpers a test imports by name are in tools/gnc_testkit.py (on pytest's pythonpath)."""

from __future__ import annotations

import os
import sys

import pytest
from hypothesis import HealthCheck, settings

from gnc_testkit import CONFIG

# Property tests judge results, never speed (speed goals are benchmarks): hypothesis' default
# 200 ms deadline per example failed test_qos_round_trips_through_the_channel_string at 293 ms
# on a loaded machine.  No deadline, and no too-slow health check, for every property test.
settings.register_profile("ship_gnc", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ship_gnc")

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
