"""The bridge under random ``planned_trajectory`` messages: one status each, and a safe arm.

Hypothesis draws 2000 messages -- joint names (right, shuffled, missing, unknown, repeated), point
counts up to past ``max_points``, values anywhere (NaN, inf, 1e308), field lengths, times including
un-normalised nanoseconds and negative seconds, header stamps -- and a share of near-valid ones
(small motions from where the arm is commanded to hold, with one thing spoiled or not), so that
some are accepted and run. Every message must get exactly one ``trajectory`` status, none an
internal error; the arm must stay inside its ranges and never move faster than its velocity limit
between two states; and a good trajectory must still run at the end.
"""

import math

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import command_timeline_from_msg
from fivebfive_planner.ros.qos import COMMAND_QOS, COMMANDED_TRAJECTORY_QOS, STATE_CLIENT_QOS
from fivebfive_planner.ros.spinning import spin_until
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import report_from_diagnostics
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from motions import rest_to_rest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = list(YOUBOT.joint_names)
MAX_POINTS = 40
MESSAGES = 2000
INT32 = (-(2**31), 2**31 - 1)
UINT32 = (0, 2**32 - 1)
EVERY_STATUS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

wild_floats = st.one_of(
    st.floats(-4.0, 4.0),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0]),
    st.floats(allow_nan=True, allow_infinity=True),
)
names = st.one_of(
    st.permutations(NAMES),
    st.lists(st.sampled_from(NAMES + ['gripper', '', 'arm_joint_6']), max_size=7),
)
durations = st.one_of(
    st.builds(Duration, sec=st.integers(0, 30), nanosec=st.integers(0, 999_999_999)),
    st.builds(Duration, sec=st.integers(*INT32), nanosec=st.integers(*UINT32)),
)
stamps = st.one_of(
    st.just(Time()),
    st.builds(Time, sec=st.integers(*INT32), nanosec=st.integers(*UINT32)),
)


def bulk_durations(rng, count):
    """``count`` Durations from the ranges of ``durations``, half from each: the bulk of times."""
    small = rng.random(count) < 0.5
    sec = np.where(small, rng.integers(0, 31, count), rng.integers(*INT32, count, endpoint=True))
    nanosec = np.where(
        small,
        rng.integers(0, 1_000_000_000, count),
        rng.integers(*UINT32, count, endpoint=True),
    )
    return [Duration(sec=s, nanosec=n) for s, n in zip(sec.tolist(), nanosec.tolist())]


@st.composite
def random_messages(draw):
    """Structure drawn by hypothesis; bulk values from a drawn seed, with drawn wild ones in.

    Per-element draws would make each 40-point message cost a second of generation; drawn
    per point, the times alone were most of the draws (and of the test's time).
    """
    joint_names = draw(names)
    dof = max(len(joint_names), 1)
    count = draw(st.one_of(st.integers(0, 6), st.integers(0, MAX_POINTS + 3)))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    lengths = {
        field: draw(st.sampled_from([dof, dof, dof, 0, dof - 1, dof + 1]))
        for field in ('positions', 'velocities', 'accelerations', 'effort')
    }
    scale = draw(st.sampled_from([0.01, 1.0, 10.0, 1e6]))
    msg = JointTrajectory(joint_names=joint_names)
    for time_from_start in bulk_durations(rng, count):
        point = JointTrajectoryPoint(time_from_start=time_from_start)
        for field, length in lengths.items():
            setattr(point, field, (scale * rng.normal(size=length)).tolist())
        msg.points.append(point)
    for _ in range(draw(st.integers(0, 2)) if count else 0):  # hypothesis's edge cases
        msg.points[draw(st.integers(0, count - 1))].time_from_start = draw(durations)
    for _ in range(draw(st.integers(0, 3)) if count else 0):
        point = msg.points[draw(st.integers(0, count - 1))]
        field = draw(st.sampled_from(list(lengths)))
        if len(getattr(point, field)):
            getattr(point, field)[draw(st.integers(0, len(getattr(point, field)) - 1))] = draw(
                wild_floats
            )
    if count and draw(st.booleans()):  # one point of another length
        point = msg.points[draw(st.integers(0, count - 1))]
        point.velocities = rng.normal(size=draw(st.integers(0, dof + 1))).tolist()
    msg.header.stamp = draw(stamps)
    return msg


@st.composite
def near_valid_messages(draw, hold):
    """A small rest-to-rest move from ``hold`` (rad), in any joint order, maybe spoiled once."""
    goal = hold + draw(st.lists(st.floats(-0.2, 0.2), min_size=5, max_size=5))
    goal = np.clip(goal, YOUBOT.position_lower, YOUBOT.position_upper)
    duration = draw(st.sampled_from([0.05, 0.3, 1.0, 2.0]))
    times, positions, velocities, accelerations = rest_to_rest(hold, goal, duration, 0.05)
    order = draw(st.permutations(range(5)))
    msg = JointTrajectory(joint_names=[NAMES[j] for j in order])
    for k, t in enumerate(times):
        nanoseconds = int(round(t * 1e9))
        msg.points.append(
            JointTrajectoryPoint(
                positions=positions[k, order].tolist(),
                velocities=velocities[k, order].tolist(),
                accelerations=accelerations[k, order].tolist(),
                time_from_start=Duration(
                    sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000
                ),
            )
        )
    spoil = draw(st.sampled_from(['none', 'none', 'value', 'time', 'stamp', 'length']))
    k = draw(st.integers(0, len(msg.points) - 1))
    if spoil == 'value':
        field = draw(st.sampled_from(['positions', 'velocities', 'accelerations']))
        getattr(msg.points[k], field)[draw(st.integers(0, 4))] = draw(wild_floats)
    elif spoil == 'time':
        msg.points[k].time_from_start = draw(durations)
    elif spoil == 'stamp':
        msg.header.stamp = draw(stamps)
    elif spoil == 'length':
        msg.points[k].velocities = msg.points[k].velocities[:4]
    return msg


class EveryState:
    """Every ``joint_states`` message, taken in bulk by :meth:`take`: no executor spins it.

    An executor would wake and call back once per state (hundreds per second), costing more than
    the rest of the client; the keep-all history holds what comes between two takes.
    """

    def __init__(self, context):
        self.node = rclpy.create_node(
            'fuzz_state_reader',
            context=context,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._subscription = self.node.create_subscription(
            JointState, 'joint_states', lambda _: None, STATE_CLIENT_QOS, raw=True
        )
        self._serialized = []

    def take(self):
        """Take what arrived since the last call; return how many states arrived in all."""
        handle = self._subscription.handle
        with handle:
            while (taken := handle.take_message(JointState, True)) is not None:
                self._serialized.append(taken[0])
        return len(self._serialized)

    def messages(self):
        """Every state taken so far, oldest first (list of JointState)."""
        return [deserialize_message(raw, JointState) for raw in self._serialized]


def test_random_trajectories_get_one_status_each_and_the_arm_stays_safe(ros_context, closing):
    # Paced (4 simulated s per s): the accepted motions finish while the messages keep coming.
    bridge = SimBridgeNode(
        context=ros_context,
        parameter_overrides=[
            Parameter('real_time_factor', value=4.0),
            Parameter('publish_clock', value=True),
            Parameter('max_points', value=MAX_POINTS),
            Parameter('max_duration', value=60.0),
        ],
    )
    client = rclpy.create_node('fuzz_client', context=ros_context)
    reader = EveryState(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (bridge, client):
        executor.add_node(node)

    class Nodes:
        def close(self):
            executor.shutdown()
            bridge.destroy_node()
            client.destroy_node()
            reader.node.destroy_node()

    closing(Nodes())
    statuses, timelines = [], []
    by_task = {'trajectory': [], 'execution': []}  # sorted as they come, for the waits
    prefix = bridge.get_fully_qualified_name()

    def on_diagnostics(msg):
        for status in msg.status:
            node, _, task = status.name.rpartition(': ')
            if node == prefix:
                statuses.append(status)
                by_task.get(task, []).append(status)

    client.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, EVERY_STATUS)
    client.create_subscription(
        JointTrajectory, 'commanded_trajectory', timelines.append, COMMANDED_TRAJECTORY_QOS
    )
    publisher = client.create_publisher(JointTrajectory, 'planned_trajectory', COMMAND_QOS)
    spin_until(
        executor, lambda: publisher.get_subscription_count() and reader.take() and timelines, 20
    )

    replies, reports = by_task['trajectory'], by_task['execution']

    def hold_position():
        """Where the newest command timeline ends: the arm holds there after it."""
        return np.array(timelines[-1].points[-1].positions)[
            [list(timelines[-1].joint_names).index(name) for name in NAMES]
        ]

    sent = []

    @settings(
        max_examples=MESSAGES,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(data=st.data())
    def one_message(data):
        kind = data.draw(st.sampled_from(['random', 'random', 'near-valid']))
        msg = data.draw(
            random_messages() if kind == 'random' else near_valid_messages(hold_position())
        )
        seen = len(replies)
        publisher.publish(msg)
        sent.append(msg)
        spin_until(executor, lambda: len(replies) > seen, 20)
        reader.take()

    one_message()
    assert len(sent) == MESSAGES
    assert len(replies) == len(sent)  # and no late duplicates: checked again at the end
    internal = [s.message for s in statuses if 'internal error' in s.message]
    assert not internal, internal[:3]
    accepted = sum(s.level == DiagnosticStatus.OK for s in replies)
    assert 20 < accepted < len(sent) - 100, accepted  # the fuzz reached both sides
    # A good trajectory still runs, from wherever the arm holds now.
    spin_until(executor, lambda: reader.take() and len(timelines[-1].points) == 1, 60)
    hold = hold_position()
    goal = np.clip(hold + 0.1, YOUBOT.position_lower, YOUBOT.position_upper)
    reported = len(reports)
    msg = JointTrajectory(joint_names=NAMES)
    for t, q, v, a in zip(*rest_to_rest(hold, goal, 1.0, 0.05)):
        nanoseconds = int(round(t * 1e9))
        msg.points.append(
            JointTrajectoryPoint(
                positions=q.tolist(),
                velocities=v.tolist(),
                accelerations=a.tolist(),
                time_from_start=Duration(
                    sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000
                ),
            )
        )
    publisher.publish(msg)
    spin_until(executor, lambda: len(replies) > len(sent), 20)
    assert replies[-1].level == DiagnosticStatus.OK, replies[-1]
    spin_until(executor, lambda: reader.take() and len(reports) > reported, 60)
    final = reports[-1]
    assert report_from_diagnostics(final)['completed']
    # Then holding at its goal, says the command timeline published after the report.
    spin_until(
        executor,
        lambda: (
            reader.take()
            and len(timelines[-1].points) == 1
            and np.allclose(command_timeline_from_msg(timelines[-1], NAMES).trajectory(0.0), goal)
        ),
        20,
    )
    # No late duplicates of the fuzz's replies: in all the time the good trajectory took, its
    # reply was the only one that came.
    assert len(replies) == len(sent) + 1
    # The arm: inside its ranges, never faster than its velocity limit between two states.
    states = reader.messages()
    positions = np.array([state.position for state in states])
    stamps_s = np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states])
    assert len(states) > 1000 and np.all(np.diff(stamps_s) > 0)
    assert np.all(positions >= YOUBOT.position_lower - 1e-3)
    assert np.all(positions <= YOUBOT.position_upper + 1e-3)
    speeds = np.abs(np.diff(positions, axis=0)) / np.diff(stamps_s)[:, None]
    assert np.all(speeds <= YOUBOT.max_velocity * 1.02 + 0.01), speeds.max(axis=0)
