"""The pytest plugin: every ROS test on loopback, in DDS domains no other worker of the run uses.

Registered as ``fivebfive`` through the package's ``pytest11`` entry point, so installing the
package is all a test suite needs. Before any conftest or test module can start rclpy, the
process's environment is isolated (``isolation.isolate_environment``) in the session's domain, the
first of a block of domain ids that is this process's alone (one block per pytest-xdist worker,
``isolation.domain_block``). The fixtures:

``ros_context``
    An initialised ``rclpy.Context`` on the next domain of the block, shut down after the test.
``process_probe``
    A probe node on ``ros_context`` and the console scripts it starts (``processes.ProcessProbe``),
    every process ended after the test.
``simulated_arm``
    The planner and the simulated arm on ``ros_context``, ready (``fixtures.simulated_arm``).

A fixture of another kind goes in a module of its own (as ``fixtures.py``), imported here: the
fixtures in this module's namespace are the plugin's. Nothing imported here imports ROS.
"""

import itertools
import os

import pytest

from fivebfive_sim_bridge.testing.fixtures import simulated_arm  # noqa: F401 (the plugin's)
from fivebfive_sim_bridge.testing.isolation import domain_block, isolate_environment

# The name pytest registers the plugin under (the entry point's, in setup.py).
PLUGIN_NAME = 'fivebfive'


class DomainIds:
    """This process's domain ids: one for the session, the others handed out test by test."""

    def __init__(self, block):
        self.session = block[0]
        self.for_tests = block[1:]
        self._cycle = itertools.cycle(self.for_tests)

    def next(self):
        """int: the domain id for the next test (they repeat after ``len(for_tests)`` tests)."""
        return next(self._cycle)


DOMAIN_IDS_KEY = pytest.StashKey[DomainIds]()


def process_domain_ids(environ):
    """The :class:`DomainIds` of this process, by pytest-xdist's variables in a worker."""
    worker = environ.get('PYTEST_XDIST_WORKER')
    if worker is None:
        return DomainIds(domain_block(os.getpid()))
    return DomainIds(
        domain_block(
            int(environ['PYTEST_XDIST_TESTRUNUID'], 16),
            int(worker.removeprefix('gw')),
            int(environ['PYTEST_XDIST_WORKER_COUNT']),
        )
    )


@pytest.hookimpl(tryfirst=True)
def pytest_load_initial_conftests(early_config, parser, args):
    """Isolate the environment before the first conftest is imported."""
    domain_ids = process_domain_ids(os.environ)
    isolate_environment(os.environ, domain_ids.session)
    early_config.stash[DOMAIN_IDS_KEY] = domain_ids


def pytest_report_header(config):
    """Say where this process's DDS traffic stays."""
    domain_ids = config.stash[DOMAIN_IDS_KEY]
    discovery = os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
    return (
        f"ROS isolation: discovery range {discovery}, session domain {domain_ids.session}, "
        f"test domains {domain_ids.for_tests} (each xdist worker has a block of its own)"
    )


@pytest.fixture
def ros_context(request):
    """An initialised ``rclpy.Context`` on a domain of its own, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=request.config.stash[DOMAIN_IDS_KEY].next())
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def process_probe(ros_context):
    """A probe node spun in the test's thread, and the console scripts it starts on its domain."""
    from fivebfive_sim_bridge.testing.processes import ProcessProbe

    probe = ProcessProbe(ros_context)
    try:
        yield probe
    finally:
        probe.close()
