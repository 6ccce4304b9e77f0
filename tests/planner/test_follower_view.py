"""What the planner knows of its follower: rules in force, the arm's state, waits (no ROS node)."""

import threading
import time
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
from fivebfive_planner.core import Samples
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.node import follower_view
from fivebfive_planner.node.conversions import CommandTimeline
from fivebfive_planner.node.follower_view import DEFAULT_RULES, FollowerView
from fivebfive_planner.node.policy import NANOSECONDS
from fivebfive_planner.node.request_queue import RequestQueue
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

SETTINGS = settings_from_parameters({spec.name: spec.default for spec in PLANNER_PARAMETERS})
NAMES = list(SETTINGS.joint_names)
HERE = np.linspace(0.1, 0.5, len(NAMES))
NOW = 100 * NANOSECONDS


class Follower:
    """A FollowerView with a settable clock, presence flags and the warnings it gave."""

    def __init__(self):
        self.now, self.commanding, self.contracting, self.warnings = NOW, True, True, []
        self.wall, self.measured = NOW, None
        self.queue = RequestQueue()
        self.view = FollowerView(
            self.queue,
            lambda: self.now,
            self.warnings.append,
            commanding=lambda: self.commanding,
            contracting=lambda: self.contracting,
            measured=lambda: self.measured,
            wall_clock=lambda: self.wall,
        )

    def receive_joint_state(self, msg):
        self.measured = (serialize_message(msg), self.wall)


def holding(positions, stamp_ns):
    zeros = np.zeros((2, len(positions)))
    hold = make_hermite([0.0, 1.0], np.vstack([positions, positions]), zeros, zeros)
    return CommandTimeline(divmod(stamp_ns, NANOSECONDS), hold)


def a_plan(final, start_time=None):
    return SimpleNamespace(
        samples=Samples(np.array([0.0]), np.array([final]), None, None), start_time=start_time
    )


def test_the_planners_defaults_apply_until_a_follower_publishes_its_rules():
    follower = Follower()
    assert follower.view.rules(SETTINGS) == (SETTINGS.acceptance_rules, DEFAULT_RULES)
    published = replace(SETTINGS.acceptance_rules, start_tolerance=0.005)
    follower.view.on_contract(published, '/bridge: follower contract')
    assert follower.view.rules(SETTINGS) == (published, '/bridge: follower contract')
    follower.contracting = False  # the follower is gone
    assert follower.view.rules(SETTINGS) == (SETTINGS.acceptance_rules, DEFAULT_RULES)


def test_the_arm_state_is_the_followers_timeline_else_a_recent_joint_state():
    follower = Follower()
    assert follower.view.arm_state(SETTINGS).source == 'none'
    follower.receive_joint_state(JointState(name=NAMES, position=HERE))
    follower.wall = NOW + NANOSECONDS // 10
    measured = follower.view.arm_state(SETTINGS).measured
    np.testing.assert_array_equal(measured.positions, HERE)
    follower.wall = NOW + round((SETTINGS.joint_state_timeout + 0.1) * NANOSECONDS)
    assert follower.view.arm_state(SETTINGS).source == 'none'
    follower.receive_joint_state(JointState(name=NAMES, position=HERE))
    follower.view.on_timeline(holding(HERE, NOW))
    assert follower.view.arm_state(SETTINGS).source == 'commanded_trajectory'
    follower.commanding = False
    assert follower.view.arm_state(SETTINGS).source == 'joint_states'


def test_a_joint_state_without_the_planners_joints_is_warned_about_and_not_used():
    follower = Follower()
    follower.receive_joint_state(JointState(name=['wheel'], position=[1.0]))
    assert follower.view.arm_state(SETTINGS).measured is None
    assert follower.warnings and 'ignoring joint_states' in follower.warnings[0]


def test_the_next_plan_waits_until_the_timeline_shows_the_last_one(monkeypatch):
    monkeypatch.setattr(follower_view, 'CONFIRMATION_TIMEOUT', 30.0)  # woken by the timeline
    follower = Follower()
    follower.view.expect(a_plan(HERE), (0, 0))
    shown = threading.Timer(0.05, follower.view.on_timeline, [holding(HERE, NOW + 1)])
    started = time.monotonic()
    shown.start()
    try:
        follower.view.await_last_plan()
    finally:
        shown.join()
    assert time.monotonic() - started >= 0.04 and not follower.warnings


def test_a_timeline_that_never_shows_the_last_plan_is_warned_about_after_the_timeout(
    monkeypatch,
):
    monkeypatch.setattr(follower_view, 'CONFIRMATION_TIMEOUT', 0.05)
    follower = Follower()
    follower.view.expect(a_plan(HERE), (0, 0))
    follower.view.on_timeline(holding(HERE + 0.1, NOW + 1))  # ends elsewhere: not that plan
    follower.view.await_last_plan()
    assert len(follower.warnings) == 1 and 'did not show the last plan' in follower.warnings[0]


def test_without_a_follower_nothing_is_waited_for():
    follower = Follower()
    follower.commanding = False
    follower.view.expect(a_plan(HERE, start_time=NOW + 10 * NANOSECONDS), (0, 0))
    started = time.monotonic()
    follower.view.await_last_plan()
    assert time.monotonic() - started < 0.5 and not follower.warnings
