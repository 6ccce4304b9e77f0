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

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.conversions import to_waypoints_msg
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.planner_client import PlannerClient
from fivebfive_planner.planner_node import PlannerNode
from fivebfive_planner.qos import STATE_CLIENT_QOS, STATUS_QOS
from fivebfive_planner.spinning import spin_until
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import report_from_diagnostics
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

NAMES = list(YOUBOT.joint_names)
CANDLE = YOUBOT.candle_positions
STATE_PERIOD = 0.01  # s of simulated time between joint_states (the bridge's default 100 Hz)
# Joint 1 sweeps 2.6 rad: a velocity-limited motion, at the 1.57 rad/s limit in its middle.
FAR = CANDLE + np.array([2.6, 0.3, 0.4, -0.3, 0.5])
BACK = CANDLE + np.array([0.4, -0.2, 0.2, 0.2, -0.4])
DEADLINE = 30.0


def values_of(status):
    return {pair.key: pair.value for pair in status.values}


class Cell:
    """A bridge (real time), a planner and a client node, spun in one executor."""

    def __init__(self, context, executor_kind):
        self.context = context
        self.bridge = SimBridgeNode(
            context=context, parameter_overrides=[Parameter('publish_clock', value=True)]
        )
        self.planner = self._new_planner()
        self.node = rclpy.create_node('client', context=context)
        self.client = PlannerClient(self.node, self.planner.get_fully_qualified_name())
        self.states, self.reports, self.acceptances = [], [], []
        self.node.create_subscription(
            JointState, 'joint_states', self.states.append, STATE_CLIENT_QOS
        )
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, STATUS_QOS
        )
        self.executor = (
            MultiThreadedExecutor(num_threads=4, context=context)
            if executor_kind == 'multi'
            else SingleThreadedExecutor(context=context)
        )
        for node in (self.bridge, self.planner, self.node):
            self.executor.add_node(node)
        self.spin_until(
            lambda: (
                self.client.alive()
                and self.client.publisher.get_subscription_count()
                and self.planner._timeline is not None
            ),
            what='planner, bridge and timeline',
        )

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
        spin_until(self.executor, predicate, timeout, what=what, step=0.005)

    def request(self, msg):
        number = self.client.send(msg)
        self.spin_until(lambda: self.client.answered(number), what=f'status of request {number}')
        status = self.client.status(number)
        assert status.level == DiagnosticStatus.OK, status.message
        return status

    def replace_planner(self):
        """Destroy the planner and start a new one: it knows nothing but what DDS gives it."""
        self.executor.remove_node(self.planner)
        self.planner.destroy_node()
        self.planner = self._new_planner()
        self.executor.add_node(self.planner)
        self.spin_until(
            lambda: (
                values_of(self.client.readiness)['received'] == '0'
                and self.planner._timeline is not None
            ),
            what="the new planner's heartbeat and the timeline",
        )

    def close(self):
        self.executor.shutdown()
        for node in (self.node, self.planner, self.bridge):
            node.destroy_node()


@pytest.fixture
def cell(ros_context, closing):
    return lambda kind='single': closing(Cell(ros_context, kind))


def velocity_of_joint_1(cell):
    return abs(cell.states[-1].velocity[0]) if cell.states else 0.0


def check_smooth(states, around):
    """No jump in the measured states ``around`` an index: position and velocity steps bounded."""
    positions = np.array([s.position for s in states])
    velocities = np.array([s.velocity for s in states])
    window = slice(max(around - 50, 1), around + 50)
    position_steps = np.abs(np.diff(positions, axis=0))[window]
    velocity_steps = np.abs(np.diff(velocities, axis=0))[window]
    # A state period at the velocity limit, and the acceleration limit's change of velocity, with
    # room for the controller's tracking (wn 50 rad/s: errors of a few mrad, a few % of a).
    assert np.all(position_steps <= YOUBOT.max_velocity * STATE_PERIOD * 1.05), position_steps.max(
        0
    )
    allowed = YOUBOT.max_acceleration * STATE_PERIOD
    worst = (velocity_steps / allowed).max()
    assert worst <= 1.2, (velocity_steps.max(axis=0), allowed)
    return worst


@pytest.mark.parametrize('kind', ['single', 'multi'])
def test_a_request_while_the_arm_moves_at_full_speed_takes_over_with_no_jump(cell, kind):
    cell = cell(kind)
    first = cell.request(to_waypoints_msg(NAMES, [0.0, 0.0], [CANDLE, FAR]))
    assert values_of(first)['start'] == 'first waypoint'
    cell.spin_until(lambda: velocity_of_joint_1(cell) > 1.45, what='full speed')
    switch_request = len(cell.states)
    second = cell.request(to_waypoints_msg(NAMES, [1.5, 3.0], [BACK + 0.3, BACK]))
    values = values_of(second)
    assert values['start'] == 'commanded_trajectory (moving)'
    delay = float(values['start_delay_s'])
    assert 0 < delay < 1.0
    cell.executed(2)
    cell.spin_until(lambda: len(cell.reports) >= 2, what='both execution reports')
    preempted, completed = (report_from_diagnostics(status) for status in cell.reports[:2])
    assert preempted['outcome'] == 'preempted' and completed['completed']
    cell.spin_until(
        lambda: np.allclose(cell.states[-1].position, BACK, atol=5e-3), what='the arm at rest'
    )
    # The switch: the state in which joint 1's commanded direction turns over, near the takeover.
    velocities = np.array([s.velocity[0] for s in cell.states])
    reversing = switch_request + int(np.argmax(velocities[switch_request:] < 1.4))
    check_smooth(cell.states, reversing)
    assert completed['max_error'].max() < 0.01  # tracked: the command itself had no jump


def test_a_restarted_planner_plans_from_the_bridge_s_current_state(cell):
    cell = cell()
    cell.request(to_waypoints_msg(NAMES, [0.0, 0.0], [CANDLE, FAR]))
    cell.spin_until(lambda: velocity_of_joint_1(cell) > 1.0, what='the arm moving')
    cell.replace_planner()
    assert cell.states[-1].velocity[0] > 0.5  # still moving: the new planner must take it over
    switch = len(cell.states)
    status = cell.request(to_waypoints_msg(NAMES, [1.5, 3.0], [BACK + 0.3, BACK]))
    assert values_of(status)['start'] == 'commanded_trajectory (moving)'
    assert values_of(status)['request'] == '1'  # a new node: its first request
    cell.executed(2)
    cell.spin_until(lambda: len(cell.reports) >= 2, what='both execution reports')
    assert report_from_diagnostics(cell.reports[1])['completed']
    check_smooth(cell.states, switch)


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
