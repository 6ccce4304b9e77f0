"""Example 4: a launch-free integration test of your own, with the kit's ``simulated_arm`` fixture.

``pip install`` of the two packages registers the pytest plugin: loopback discovery, a private
domain, and the fixture, which yields the planner and the simulated youBot, ready::

    python -m pytest examples/04_test_my_node.py
"""

import numpy as np
import pytest
from fivebfive_planner.core import YOUBOT
from fivebfive_sim_bridge.testing import RequestRejected

HOME = YOUBOT.candle_positions
WAVE = HOME + np.array([[0.0] * 5, [0.3, 0.2, -0.2, 0.1, 0.4], [0.0] * 5])


@pytest.mark.parametrize('simulated_arm', ['single', 'multi', 'separate'], indirect=True)
def test_my_waypoints_are_tracked(simulated_arm):
    report = simulated_arm.execute([0.0, 1.0, 2.0], WAVE)
    assert report.outcome == 'completed'
    assert report.rms_error.max() < 1e-4  # rad


def test_a_jump_is_refused_with_the_planners_reason(simulated_arm):
    with pytest.raises(RequestRejected, match='mechanical shock'):
        simulated_arm.execute([0.0, 1.0], WAVE[:2] + 0.5)
