"""What the bridge's node tests share: the taught waypoints, trajectory messages, and a harness.

A :class:`Harness` is a bridge node (fast mode unless told otherwise) and a client node subscribed
to everything it publishes, on one executor (the ``harness_factory`` fixture of the tier's
conftest.py).
"""

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from fivebfive_planner.client.waypoints_yaml import default_waypoints_path, load_waypoints
from fivebfive_planner.core import plan_5b5
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import seconds
from fivebfive_planner.ros.qos import COMMAND_QOS, STATE_CLIENT_QOS
from fivebfive_planner.ros.spinning import spin_until as package_spin_until
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import time_msg
from geometry_msgs.msg import PointStamped
from motions import rest_to_rest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = list(YOUBOT.joint_names)
TAUGHT = load_waypoints(default_waypoints_path())
HOME = TAUGHT.positions[0]
ABOVE_PICK, PICK = TAUGHT.positions[1], TAUGHT.positions[2]
LIMITS = YOUBOT.limits
RMS_GOAL, FINAL_GOAL = 0.005, 0.002
# s of wall time to wait for any expected message; generous, as the largest bad message is
# serialised, sent and converted in Python on what may be a loaded machine.
DEADLINE = 60.0


def spin_until(executor, predicate, timeout=DEADLINE):
    package_spin_until(executor, predicate, timeout, step=0.01)


def duration(t):
    nanoseconds = int(round(t * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def trajectory_msg(times, positions, velocities=None, accelerations=None, names=NAMES):
    """A JointTrajectory whose columns follow ``names`` (arrays are given in NAMES order)."""
    columns = [NAMES.index(name) for name in names]
    msg = JointTrajectory(joint_names=list(names))
    for k, t in enumerate(times):
        point = JointTrajectoryPoint(
            positions=np.asarray(positions)[k, columns].tolist(), time_from_start=duration(t)
        )
        if velocities is not None:
            point.velocities = np.asarray(velocities)[k, columns].tolist()
        if accelerations is not None:
            point.accelerations = np.asarray(accelerations)[k, columns].tolist()
        msg.points.append(point)
    return msg


def move_then_hold(start, goal, move=2.5, hold=120.0):
    """Rest-to-rest move, then a long hold at ``goal``.

    A running trajectory that is easy to catch.
    """
    times, positions, velocities, accelerations = rest_to_rest(start, goal, move)
    at_rest = np.zeros((1, len(goal)))
    return (
        np.append(times, move + hold),
        np.vstack([positions, positions[-1:]]),
        np.vstack([velocities, at_rest]),
        np.vstack([accelerations, at_rest]),
    )


def default_plan_msg(names=NAMES):
    samples = plan_5b5(TAUGHT.times, TAUGHT.positions, limits=LIMITS).sample(0.01)
    return trajectory_msg(
        samples.times - samples.times[0],
        samples.positions,
        samples.velocities,
        samples.accelerations,
        names,
    )


class Harness:
    """A bridge node and a client node on one executor, the client subscribed to everything.

    Fast mode on the node clock unless ``overrides`` say otherwise: the stamp rules of both time
    bases are tested here, the default ``publish_clock`` by its own test.
    """

    def __init__(self, context, overrides=None, extra_nodes=()):
        overrides = {'real_time_factor': 0.0, 'publish_clock': False, **(overrides or {})}
        self.node = SimBridgeNode(
            context=context,
            parameter_overrides=[
                Parameter(name, value=value) for name, value in overrides.items()
            ],
        )
        self.client = rclpy.create_node('bridge_client', context=context)
        self.states, self.tools, self.diagnostics, self.clocks = [], [], [], []
        # Every state (keep all: in fast mode the bridge then waits for this client).
        self.client.create_subscription(
            JointState, 'joint_states', self.states.append, STATE_CLIENT_QOS
        )
        self.client.create_subscription(
            PointStamped, 'tool_position', self.tools.append, STATE_CLIENT_QOS
        )
        streams = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.client.create_subscription(
            DiagnosticArray, '/diagnostics', self.diagnostics.append, streams
        )
        self.client.create_subscription(Clock, '/clock', self.clocks.append, streams)
        self.publisher = self.client.create_publisher(
            JointTrajectory, 'planned_trajectory', COMMAND_QOS
        )
        self.executor = SingleThreadedExecutor(context=context)
        for node in (self.node, self.client, *extra_nodes):
            self.executor.add_node(node)
        self.extra_nodes = extra_nodes
        spin_until(
            self.executor,
            lambda: (
                self.publisher.get_subscription_count()
                and self.states
                and self.tools
                and self.client.count_publishers('/diagnostics')
            ),
        )

    def close(self):
        self.executor.shutdown()
        for node in (self.node, self.client, *self.extra_nodes):
            node.destroy_node()

    def statuses(self, task):
        return [
            status
            for array in self.diagnostics
            for status in array.status
            if status.name.endswith(f': {task}')
        ]

    def send(self, msg):
        """Publish a trajectory; return the bridge's ``trajectory`` status.

        Accepted or rejected.
        """
        seen = len(self.statuses('trajectory'))
        self.publisher.publish(msg)
        spin_until(self.executor, lambda: len(self.statuses('trajectory')) > seen)
        return self.statuses('trajectory')[seen]

    def wait_for_reports(self, count):
        spin_until(self.executor, lambda: len(self.statuses('execution')) >= count)
        return self.statuses('execution')[:count]

    def positions(self):
        return np.array(self.states[-1].position)

    def wait_for_state_after(self, stamp):
        """The first received state stamped at or after ``stamp`` (the bridge runs on its own)."""
        after = seconds(stamp)
        spin_until(self.executor, lambda: seconds(self.states[-1].header.stamp) >= after)
        return next(state for state in self.states if seconds(state.header.stamp) >= after)

    def wait_until_at(self, goal, tolerance=1e-3):
        spin_until(
            self.executor,
            lambda: (
                np.all(np.abs(self.positions() - goal) < tolerance)
                and np.all(np.abs(self.states[-1].velocity) < 1e-3)
            ),
        )


def stamped(msg, seconds_):
    msg.header.stamp = time_msg(seconds_)
    return msg


def status_stamp(harness, status):
    return next(array.header.stamp for array in harness.diagnostics if status in array.status)


def waypoints_msg():
    return trajectory_msg(TAUGHT.times, TAUGHT.positions)
