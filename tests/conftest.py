"""Test-wide set-up: the ``fivebfive`` plugin's isolation in force, hypothesis's profile, helpers.

The plugin (``fivebfive_sim_bridge.testing.plugin``, installed with the package) fixed the
environment before this file was imported: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, no static
peers, the project's Fast DDS profile and a private ROS_DOMAIN_ID per session and per pytest-xdist
worker; its ``ros_context`` fixture gives each test a context on a domain of its own. ``make test``
also runs the suite inside a loopback-only network namespace (scripts/with-loopback).
"""

import os

import pytest
from fivebfive_sim_bridge.testing.plugin import PLUGIN_NAME
from hypothesis import HealthCheck, settings

if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
    raise pytest.UsageError(
        "ROS_AUTOMATIC_DISCOVERY_RANGE is "
        f"{os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')!r}, not 'LOCALHOST': the fivebfive "
        "pytest plugin is not active (install ros2_ws/src/fivebfive_sim_bridge: make setup)"
    )

# CI replays the same examples every run (a failure there is reproducible); elsewhere hypothesis
# explores, and its database under .hypothesis/ replays what failed before. Neither times an
# example: a loaded machine is slow, not wrong.
UNTIMED = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], print_blob=True)
settings.register_profile('ci', derandomize=True, database=None, **UNTIMED)
settings.register_profile('explore', **UNTIMED)
settings.load_profile('ci' if os.environ.get('CI') else 'explore')


def pytest_configure(config):
    """Refuse to run without the plugin: without it nothing keeps DDS in a private domain."""
    if not config.pluginmanager.has_plugin(PLUGIN_NAME):
        raise pytest.UsageError(f"the {PLUGIN_NAME} pytest plugin is not registered")


def pytest_collection_modifyitems(items):
    """One xdist group per module whose tests share a module-scoped fixture.

    ``make test`` hands tests to its workers one by one (``--dist loadgroup``); a module whose
    fixture makes something once for all its tests (the quick benchmark) keeps them on one
    worker, so that it is made once. A session-scoped fixture of the suite's own conftest files
    (the demo's quick run, read by two modules) groups every test that uses it, whatever its
    module.
    """
    for item in items:
        definitions = getattr(item, '_fixtureinfo', None)
        if definitions is None:
            continue
        chains = definitions.name2fixturedefs
        shared = sorted(
            f"{definition.baseid}::{name}"
            for name, chain in chains.items()
            for definition in chain
            if definition.scope == 'session' and definition.baseid
        )
        if shared:
            item.add_marker(pytest.mark.xdist_group(shared[0]))
        elif any(
            definition.scope == 'module' for chain in chains.values() for definition in chain
        ):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


@pytest.fixture
def closing():
    """``closing(obj)`` returns ``obj`` and closes it at the end of the test (newest first)."""
    objects = []
    try:
        yield lambda obj: objects.append(obj) or obj
    finally:
        while objects:
            objects.pop().close()


@pytest.fixture
def rng():
    """A seeded generator: every random test is reproducible."""
    import numpy as np

    return np.random.default_rng(20261213)
