"""Test-wide set-up: DDS never leaves loopback, and every ROS test gets its own context and domain.

The environment is fixed here, before anything imports rclpy, so the suite is safe however it is
started (``make test`` also runs it inside a loopback-only network namespace).
"""

import itertools
import os

from fivebfive_planner.ros.dds_profile import select_dds_profile

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['ROS_STATIC_PEERS'] = ''
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
# The Fast DDS profile the nodes' entry points run with (fivebfive_planner.ros.dds_profile).
select_dds_profile()
# A private domain for this pytest process (0-101 are valid and free of ephemeral ports).
_BASE_DOMAIN = 20 + os.getpid() % 60
os.environ['ROS_DOMAIN_ID'] = str(_BASE_DOMAIN)

import pytest  # noqa: E402

_domains = itertools.cycle(range(_BASE_DOMAIN, _BASE_DOMAIN + 20))


def next_domain_id():
    """A domain id for one test, so tests never see each other's leftover participants."""
    return next(_domains)


@pytest.fixture
def ros_context():
    """An initialised ``rclpy.Context`` on a private domain, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=next_domain_id())
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def closing():
    """``closing(obj)`` returns ``obj`` and closes it at the end of the test (newest first)."""
    from ros_helpers import Closing

    objects = Closing()
    try:
        yield objects
    finally:
        objects.close_all()


@pytest.fixture
def rng():
    """A seeded generator: every random test is reproducible."""
    import numpy as np

    return np.random.default_rng(20261213)
