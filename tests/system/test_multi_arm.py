"""Two arms in one process: a planner + bridge pair under ``/left`` and another under ``/right``.

The arms start from different ``initial_positions`` and are sent different waypoints whose first
time is > 0, so each planner starts its plan from the state of its own arm (its bridge's
``commanded_trajectory``): a state, plan or command that crossed over would start a plan at the
other arm's pose, and its bridge would reject the jump. Run with one SingleThreadedExecutor, one
MultiThreadedExecutor, and each arm on its own executor in its own thread.
"""

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import seconds, to_waypoints_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import COMMAND_QOS
from fivebfive_planner.ros.spinning import SpinThread, spin_until
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import report_from_diagnostics
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.slow

MIDDLE = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
OFFSET = np.array([0.5, 0.25, -0.35, 0.3, 0.4])  # rad: the two arms' poses are this far apart
HOME = {'left': MIDDLE + OFFSET, 'right': MIDDLE - OFFSET}
# Two waypoints per arm, the first 1 s after the arm's current pose (prepended by its planner).
TARGETS = {
    'left': HOME['left'] + np.array([[0.2, 0.1, -0.1, 0.2, -0.2], [-0.3, 0.2, 0.2, -0.1, 0.3]]),
    'right': HOME['right']
    + np.array([[-0.2, -0.1, 0.1, -0.2, 0.2], [0.3, -0.2, -0.2, 0.1, -0.3]]),
}
TIMES = [1.0, 2.5]
ARMS = ('left', 'right')
DEADLINE = 60.0  # s of wall time for the whole exchange on a loaded machine


class TwoArms:
    """Both pairs and a client that sees every arm's topics and /diagnostics."""

    def __init__(self, context):
        self.planners = {
            arm: PlannerNode(
                context=context,
                namespace=f'/{arm}',
                parameter_overrides=[Parameter('use_sim_time', value=True)],
            )
            for arm in ARMS
        }
        # Paced at 4 simulated s per s: in fast mode both simulations ran flat out from their
        # start to the test's end, most of its CPU, while it waited for the nodes and the plans.
        self.bridges = {
            arm: SimBridgeNode(
                context=context,
                namespace=f'/{arm}',
                parameter_overrides=[
                    Parameter('real_time_factor', value=4.0),
                    Parameter('publish_clock', value=True),
                    Parameter('initial_positions', value=HOME[arm].tolist()),
                ],
            )
            for arm in ARMS
        }
        self.client = rclpy.create_node('two_arm_client', context=context)
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.states = {arm: [] for arm in ARMS}
        self.plans = {arm: [] for arm in ARMS}
        self.diagnostics = []
        self.waypoints = {}
        for arm in ARMS:
            self.client.create_subscription(
                JointState, f'/{arm}/joint_states', self.states[arm].append, deep
            )
            self.client.create_subscription(
                JointTrajectory, f'/{arm}/planned_trajectory', self.plans[arm].append, deep
            )
            self.waypoints[arm] = self.client.create_publisher(
                JointTrajectory, f'/{arm}/waypoints', COMMAND_QOS
            )
        self.client.create_subscription(
            DiagnosticArray, '/diagnostics', self.diagnostics.append, deep
        )

    def nodes(self, arm=None):
        arms = ARMS if arm is None else (arm,)
        return [node for a in arms for node in (self.planners[a], self.bridges[a])]

    def connected(self):
        """Every endpoint the exchange needs has matched (all volatile: nothing may be lost)."""

        def matched(node, topic, subscribers):
            (publisher,) = [p for p in node.publishers if p.topic_name == topic]
            return publisher.get_subscription_count() >= subscribers

        return all(
            self.waypoints[arm].get_subscription_count() >= 1
            and matched(self.planners[arm], f'/{arm}/planned_trajectory', 2)  # bridge, client
            # The planner must have the arm's state to start from it: planner, client.
            and matched(self.bridges[arm], f'/{arm}/joint_states', 2)
            and self.states[arm]
            # ... and say so: matched is not received, least of all in another executor's thread.
            and self.start_state_source(arm) == 'commanded_trajectory'
            for arm in ARMS
        )

    def start_state_source(self, arm):
        """What the arm's planner last said (in its readiness heartbeat) it would start from."""
        readiness = [
            status
            for status in self.statuses()
            if status.name == f'/{arm}/fivebfive_planner: readiness'
        ]
        values = {item.key: item.value for item in readiness[-1].values} if readiness else {}
        return values.get('start_state_source')

    def statuses(self):
        return [status for array in self.diagnostics for status in array.status]

    def done(self):
        names = [status.name for status in self.statuses()]
        return all(f'/{arm}/fivebfive_sim_bridge: execution' in names for arm in ARMS)

    def close(self):
        for node in (*self.nodes(), self.client):
            node.destroy_node()


def run_single(arms, context):
    executor = SingleThreadedExecutor(context=context)
    for node in (*arms.nodes(), arms.client):
        executor.add_node(node)
    try:
        exchange(arms, executor)
    finally:
        executor.shutdown()


def run_multi(arms, context):
    executor = MultiThreadedExecutor(num_threads=4, context=context)
    for node in (*arms.nodes(), arms.client):
        executor.add_node(node)
    try:
        exchange(arms, executor)
    finally:
        # The pinned rclpy's Executor.shutdown does not wait for callbacks in flight, and its
        # MultiThreadedExecutor does not stop its thread pool: wait for the pool first (nothing
        # spins now), or a callback still running meets the executor's guard condition, or its
        # node, destroyed. When this can go: docs/upstream.md.
        executor._executor.shutdown(wait=True)
        executor.shutdown()


def run_threads(arms, context):
    """Each arm's pair on its own executor in its own thread; the client in this thread."""
    executors = {arm: SingleThreadedExecutor(context=context) for arm in ARMS}
    for arm, executor in executors.items():
        for node in arms.nodes(arm):
            executor.add_node(node)
    spinners = [SpinThread(executor) for executor in executors.values()]
    client_executor = SingleThreadedExecutor(context=context)
    client_executor.add_node(arms.client)
    try:
        exchange(arms, client_executor)
    finally:
        client_executor.shutdown()
        stopped = [spinner.stop() for spinner in spinners]
    assert all(stopped)


def exchange(arms, executor):
    spin_until(executor, arms.connected, DEADLINE, what="both arms' endpoints")
    for arm in ARMS:
        arms.waypoints[arm].publish(to_waypoints_msg(YOUBOT.joint_names, TIMES, TARGETS[arm]))
    spin_until(executor, arms.done, DEADLINE, what="both arms' execution reports")
    # The arms settle at their targets (their state streams carry on).
    spin_until(
        executor,
        lambda: all(
            np.allclose(arms.states[arm][-1].position, TARGETS[arm][-1], atol=2e-3) for arm in ARMS
        ),
        DEADLINE,
        what="both arms at their last targets",
    )


@pytest.mark.parametrize('run', [run_single, run_multi, run_threads], ids=lambda f: f.__name__)
def test_two_arms_in_one_process_reach_their_own_targets(ros_context, run):
    arms = TwoArms(ros_context)
    try:
        run(arms, ros_context)
    finally:
        arms.close()
    expected = {
        f'/{arm}/{task}'
        for arm in ARMS
        for task in (
            'fivebfive_planner: trajectory planning',
            'fivebfive_sim_bridge: start',
            'fivebfive_sim_bridge: trajectory',
            'fivebfive_sim_bridge: execution',
        )
    }
    # The planners' heartbeats come besides: they too name their own node.
    periodic = ': readiness'
    nodes = {
        f'/{arm}/{node}' for arm in ARMS for node in ('fivebfive_planner', 'fivebfive_sim_bridge')
    }
    assert all(status.name.rpartition(': ')[0] in nodes for status in arms.statuses())
    names = [status.name for status in arms.statuses() if not status.name.endswith(periodic)]
    # Each status names its node: exactly one of each, and nothing else.
    assert sorted(names) == sorted(expected), names
    for status in arms.statuses():
        assert status.level == DiagnosticStatus.OK, (status.name, status.message)
        if status.name.endswith(': trajectory planning'):
            values = {item.key: item.value for item in status.values}
            # From its own bridge's command (the hold at its own initial pose, checked below).
            assert values['start'] == 'commanded_trajectory (at rest)', values
        if status.name.endswith(': execution'):
            report = report_from_diagnostics(status)
            assert report['completed'] and np.all(report['rms_error'] < 0.005), status.name
    for arm, other in (('left', 'right'), ('right', 'left')):
        (plan,) = arms.plans[arm]
        first, last = np.array(plan.points[0].positions), np.array(plan.points[-1].positions)
        # Started from this arm's pose, far from the other's, and ended at this arm's target.
        np.testing.assert_allclose(first, HOME[arm], atol=1e-3)
        assert np.min(np.abs(first - HOME[other])) > 0.4
        np.testing.assert_allclose(last, TARGETS[arm][-1], atol=1e-9)
        assert seconds(plan.points[-1].time_from_start) == pytest.approx(TIMES[-1])
        final = np.array(arms.states[arm][-1].position)
        np.testing.assert_allclose(final, TARGETS[arm][-1], atol=2e-3)
        # Every state of this arm stayed on its own path: never near the other arm's home.
        positions = np.array([state.position for state in arms.states[arm]])
        assert np.all(np.max(np.abs(positions - HOME[other]), axis=1) > 0.4)
