"""Planner, bridge and client together: replanning while the arm moves at full speed, restarts.

A request whose first waypoint is at t > 0 while a plan executes must start from the state the
bridge commands when the new plan takes over, and the bridge must take it over with no jump:
measured in ``joint_states`` around the switch (every state one state period of simulated time
apart): no position jump, and a velocity change per state within what ``max_acceleration``
allows. The bridge runs in real time (``real_time_factor`` 1) with ``publish_clock``, and the
planner on ``use_sim_time``: the stamps are simulated time, so "the commanded state at the takeover
time" means the same instant to both. (On the node clock the in-process simulation's pacing lag
between two stamps shifts that instant by tens of ms under load: docs/planner.md.)
"""

import sys
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import to_waypoints_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import STATE_CLIENT_QOS, STATUS_QOS
from fivebfive_planner.ros.spinning import SpinThread, spin_until, wait_until
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import report_from_diagnostics
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

NAMES = list(YOUBOT.joint_names)
CANDLE = YOUBOT.candle_positions
STATE_PERIOD = 0.01  # s of simulated time between joint_states (the bridge's default 100 Hz)
# Joint 1 sweeps 2.6 rad: a velocity-limited motion, at the 1.57 rad/s limit in its middle.
FAR = CANDLE + np.array([2.6, 0.3, 0.4, -0.3, 0.5])
BACK = CANDLE + np.array([0.4, -0.2, 0.2, 0.2, -0.4])
# Joint 1 runs above 1.4 rad/s from 1.2 s to 1.9 s into that motion; the next request goes out when
# its command passes this speed (1.0 s in), so that its plan, which takes over takeover_lead
# (0.4 s) after it arrives, takes over at full speed with half a second to spare for a loaded
# machine (sent at 1.45 rad/s, it had a quarter).
SPEEDING_UP = 1.2  # rad/s
DEADLINE = 30.0
# The pinned rclpy's MultiThreadedExecutor resubmits a task its pool has not started yet in a loop
# that holds the GIL: with Python's 5 ms switch interval each callback then waits that long to
# start, the client falls behind the bridge's states and the planner sees the motion late. At
# 0.5 ms it keeps up. The upstream issue and when this can go: docs/upstream.md.
MULTI_SWITCH_INTERVAL = 0.0005


def values_of(status):
    return {pair.key: pair.value for pair in status.values}


class Cell:
    """A bridge (real time), a planner and a client node, spun as users arrange them.

    ``single``: all three in one SingleThreadedExecutor; ``multi``: all three in one
    MultiThreadedExecutor(num_threads=4) spinning in a thread while the test polls, with the
    switch interval a user of the pinned rclpy's MultiThreadedExecutor needs
    (``MULTI_SWITCH_INTERVAL``); ``separate``: bridge and planner each in its own executor spinning
    in its own thread, the client in the test's.
    """

    def __init__(self, context, executor_kind):
        self.context = context
        self.bridge = SimBridgeNode(
            context=context, parameter_overrides=[Parameter('publish_clock', value=True)]
        )
        self.planner = self._new_planner()
        self.node = rclpy.create_node('client', context=context)
        self.client = PlannerClient(self.node, self.planner.get_fully_qualified_name())
        self.reports, self.acceptances = [], []
        # Every state, kept as bytes: deserializing 100 a second in Python would load the executor
        # the planner shares (and its /clock) more than any client needs to.
        self._raw_states = []
        self.node.create_subscription(
            JointState, 'joint_states', self._raw_states.append, STATE_CLIENT_QOS, raw=True
        )
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, STATUS_QOS
        )
        self.separate = executor_kind == 'separate'
        self._thread = None
        self._switch_interval = sys.getswitchinterval()
        if executor_kind == 'multi':
            sys.setswitchinterval(MULTI_SWITCH_INTERVAL)
            self.executor = MultiThreadedExecutor(num_threads=4, context=context)
        else:
            self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        if executor_kind == 'multi':
            self._thread = SpinThread(self.executor)
        self._spinners = {}
        for node in (self.bridge, self.planner):
            self._attach(node)
        self.spin_until(
            lambda: (
                self.client.alive()
                and self.client.publisher.get_subscription_count()
                and self.planner._follower.timeline is not None
            ),
            what='planner, bridge and timeline',
        )

    def _attach(self, node):
        """Spin ``node`` with the client, or in its own executor and thread."""
        if not self.separate:
            self.executor.add_node(node)
            return
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(node)
        self._spinners[node] = SpinThread(executor)

    def _detach(self, node):
        if not self.separate:
            self.executor.remove_node(node)
            return
        self._spinners.pop(node).stop()

    def _new_planner(self):
        return PlannerNode(
            context=self.context, parameter_overrides=[Parameter('use_sim_time', value=True)]
        )

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.endswith(': execution'):
                self.reports.append(status)
            elif status.name.endswith(': trajectory'):
                self.acceptances.append(status)

    def executed(self, count):
        """Wait for ``count`` acceptances by the bridge (each must be OK)."""
        self.spin_until(lambda: len(self.acceptances) >= count, what=f'{count} bridge statuses')
        for status in self.acceptances[:count]:
            assert status.level == DiagnosticStatus.OK, status.message

    def spin_until(self, predicate, timeout=DEADLINE, what='the condition'):
        if self._thread is None:
            spin_until(self.executor, predicate, timeout, what=what, step=0.005)
        else:
            wait_until(predicate, timeout, lambda: time.sleep(0.005), what=what)

    def request(self, msg):
        number = self.client.send(msg)
        self.spin_until(lambda: self.client.answered(number), what=f'status of request {number}')
        status = self.client.status(number)
        assert status.level == DiagnosticStatus.OK, status.message
        return status

    @property
    def states(self):
        """The joint states received so far, as messages."""
        return [deserialize_message(raw, JointState) for raw in self._raw_states]

    def newest_state(self):
        return deserialize_message(self._raw_states[-1], JointState)

    def replace_planner(self):
        """Destroy the planner and start a new one: it knows nothing but what DDS gives it."""
        self._detach(self.planner)
        self.planner.destroy_node()
        self.planner = self._new_planner()
        self._attach(self.planner)
        self.spin_until(
            lambda: (
                values_of(self.client.readiness)['received'] == '0'
                and self.planner._follower.timeline is not None
            ),
            what="the new planner's heartbeat and the timeline",
        )

    def close(self):
        if self._thread is not None:
            self._thread.stop()
        else:
            self.executor.shutdown()
        sys.setswitchinterval(self._switch_interval)
        for node in list(self._spinners):
            self._detach(node)
        for node in (self.node, self.planner, self.bridge):
            node.destroy_node()


@pytest.fixture
def cell(ros_context, closing):
    return lambda kind='single': closing(Cell(ros_context, kind))


def commanded_velocity_of_joint_1(cell):
    """What the bridge commands joint 1 to do now, by the planner's clock and timeline.

    Not the newest joint_states: a client's executor may be seconds behind the stream.
    """
    timeline = cell.planner._follower.timeline
    now = cell.planner.get_clock().now().seconds_nanoseconds()
    return float(timeline.state_at(now).velocities[0]) if timeline is not None else 0.0


def takeover_index(states, status):
    """The first state at or after the takeover (the plan's stamp: simulated time, as theirs)."""
    sec, _, nanosec = values_of(status)['stamp'].partition('.')
    takeover = int(sec) + int(nanosec) * 1e-9
    stamps = np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states])
    assert stamps[-1] > takeover + 1.0, (stamps[-1], takeover)
    return int(np.argmax(stamps >= takeover))


def check_smooth(states, around):
    """No jump in the measured states ``around`` an index: position and velocity steps bounded."""
    positions = np.array([s.position for s in states])
    velocities = np.array([s.velocity for s in states])
    window = slice(max(around - 50, 1), around + 50)
    position_steps = np.abs(np.diff(positions, axis=0))[window]
    velocity_steps = np.abs(np.diff(velocities, axis=0))[window]
    # A state period at the velocity limit, and the acceleration limit's change of velocity, with
    # room for the controller's tracking (wn 50 rad/s: errors of a few mrad, a few % of a).
    largest = position_steps.max(axis=0)
    assert np.all(largest <= YOUBOT.max_velocity * STATE_PERIOD * 1.05), largest
    allowed = YOUBOT.max_acceleration * STATE_PERIOD
    worst = (velocity_steps / allowed).max()
    assert worst <= 1.2, (velocity_steps.max(axis=0), allowed)
    return worst


@pytest.mark.parametrize('kind', ['single', 'multi', 'separate'])
def test_a_request_while_the_arm_moves_at_full_speed_takes_over_with_no_jump(cell, kind):
    cell = cell(kind)
    first = cell.request(to_waypoints_msg(NAMES, [0.0, 0.0], [CANDLE, FAR]))
    assert values_of(first)['start'] == 'first waypoint'
    cell.spin_until(lambda: commanded_velocity_of_joint_1(cell) > SPEEDING_UP, what='speed')
    second = cell.request(to_waypoints_msg(NAMES, [1.5, 3.0], [BACK + 0.3, BACK]))
    values = values_of(second)
    assert values['start'] == 'commanded_trajectory (moving)', values
    delay = float(values['start_delay_s'])
    assert 0 < delay < 2.0  # takeover_lead, longer when planning took long (under load)
    cell.executed(2)
    cell.spin_until(lambda: len(cell.reports) >= 2, what='both execution reports')
    preempted, completed = (report_from_diagnostics(status) for status in cell.reports[:2])
    assert preempted['outcome'] == 'preempted' and completed['completed']
    cell.spin_until(
        lambda: np.allclose(cell.newest_state().position, BACK, atol=5e-3), what='the arm at rest'
    )
    states = cell.states
    switch = takeover_index(states, second)
    assert states[switch].velocity[0] > 1.4  # taken over at (almost) full speed
    check_smooth(states, switch)
    assert completed['max_error'].max() < 0.01  # tracked: the command itself had no jump


def test_a_restarted_planner_plans_from_the_bridge_s_current_state(cell):
    cell = cell('separate')
    cell.request(to_waypoints_msg(NAMES, [0.0, 0.0], [CANDLE, FAR]))
    cell.spin_until(lambda: commanded_velocity_of_joint_1(cell) > SPEEDING_UP, what='speed')
    cell.replace_planner()
    assert commanded_velocity_of_joint_1(cell) > 1.0  # still moving: the new planner takes over
    status = cell.request(to_waypoints_msg(NAMES, [1.5, 3.0], [BACK + 0.3, BACK]))
    assert values_of(status)['start'] == 'commanded_trajectory (moving)'
    assert values_of(status)['request'] == '1'  # a new node: its first request
    cell.executed(2)
    cell.spin_until(lambda: len(cell.reports) >= 2, what='both execution reports')
    assert report_from_diagnostics(cell.reports[1])['completed']
    cell.spin_until(
        lambda: np.allclose(cell.newest_state().position, BACK, atol=5e-3), what='the arm at rest'
    )
    states = cell.states
    switch = takeover_index(states, status)
    assert states[switch].velocity[0] > 0.5  # taken over while moving
    check_smooth(states, switch)


def test_every_plan_of_bursts_right_behind_each_other_is_accepted_by_the_bridge(cell):
    """Bursts of requests from the current state, each sent as the previous one is planned.

    Right after a plan is published the bridge's timeline does not show it yet: the next plan must
    wait for it, or it would start from a state the arm is no longer commanded to have.
    """
    cell = cell()
    rng = np.random.default_rng(7)
    for burst in range(4):
        for _ in range(8):
            goal = CANDLE + rng.uniform(-0.3, 0.3, len(NAMES))
            cell.client.send(to_waypoints_msg(NAMES, [0.5, 1.5], [goal + 0.05, goal]))
        cell.spin_until(cell.client.answered, what=f'the statuses of burst {burst}')
    levels = [status.level for status in cell.client.statuses.values()]
    planned = levels.count(DiagnosticStatus.OK)
    assert planned >= 4 and planned + levels.count(DiagnosticStatus.WARN) == 32
    cell.executed(planned)  # every plan the planner reported OK, the bridge accepted
    cell.spin_until(lambda: len(cell.reports) >= planned, what='every execution report')
    assert report_from_diagnostics(cell.reports[planned - 1])['completed']
