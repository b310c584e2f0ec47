"""Leased ROS domains stay within ROS 2's advised 0-101, never the defaults others use, and
are claimed with domain_coordinator's scheme too, so ROS 2's own test tools see them taken."""

from __future__ import annotations

import socket

import pytest
from domain_coordinator import domain_id as coordinated_domain
from domain_coordinator.impl import PORT_BASE

from ship_gnc_bringup.harness import DOMAIN_RANGE, DomainLease


def test_the_range_is_1_to_101_without_the_makefiles_and_cis_defaults():
    assert set(DOMAIN_RANGE) == set(range(1, 102)) - {42, 77}


def test_a_lease_holds_domain_coordinators_port_until_released():
    lease = DomainLease()
    try:
        assert lease.domain_id in DOMAIN_RANGE
        probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        with pytest.raises(OSError):
            probe.bind(("", PORT_BASE + lease.domain_id))
        probe.close()
    finally:
        lease.release()
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    probe.bind(("", PORT_BASE + lease.domain_id))  # free again
    probe.close()


def test_a_domain_a_ros_test_holds_through_domain_coordinator_is_not_leased():
    held = []
    leases = []
    try:
        # every candidate but one is held by domain_coordinator users (ROS tests elsewhere);
        # the one left free is one that nobody on this machine holds right now
        first = DomainLease()
        free = first.domain_id
        first.release()
        for candidate in DOMAIN_RANGE:
            if candidate == free:
                continue
            context = coordinated_domain(lambda c=candidate: c)
            try:
                context.__enter__()
            except RuntimeError:
                continue  # already held on this machine (a parallel run): just as good
            held.append(context)
        leases.append(DomainLease())
        assert leases[0].domain_id == free
    finally:
        for lease in leases:
            lease.release()
        for context in held:
            context.__exit__(None, None, None)
