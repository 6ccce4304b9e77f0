"""Fuzzing the planner node: thousands of random ``waypoints`` messages, each answered once.

Hypothesis draws batches of ``JointTrajectory`` messages — joint names (permuted, missing,
duplicated, foreign, empty), point counts and field sizes, NaN, inf and huge values, times with
un-normalised nanosec, negative and huge seconds, and stamps — and publishes each batch back to
back to an in-process planner (CDR path). Every message must get exactly one status, no
traceback, and every published plan must be valid: times from 0 strictly increasing, finite,
inside the joint ranges, at rest at the end. A good message is planned afterwards.
"""

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.core import Samples, plan_5b5
from fivebfive_planner.core.follower_contract import accepted_command
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node import follower_view
from fivebfive_planner.node.conversions import (
    command_timeline_from_msg,
    point_times,
    stacked_point_field,
    to_joint_trajectory_msg,
    to_waypoints_msg,
)
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.spinning import spin_until
from fivebfive_sim_bridge.bridge_topics import (
    COMMANDED_TRAJECTORY as COMMANDED_TRAJECTORY_PUBLISHER,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = list(YOUBOT.joint_names)
LOWER, UPPER = YOUBOT.position_lower, YOUBOT.position_upper
MIDDLE = (LOWER + UPPER) / 2
MESSAGES = 2000
INT32 = (-(2**31), 2**31 - 1)
UINT32_MAX = 2**32 - 1
# Plans stay short, so the fuzzing spends its time on messages, not on sampling, sending and
# reading long plans: a sample every 50 ms, and plans over 30 s refused (at most 600 samples).
SAMPLE_PERIOD = 0.05  # s
MAX_SAMPLES = 600
# The planner's first readiness, which the test waits for, comes one heartbeat after its start.
HEARTBEAT_PERIOD = 0.2  # s
# A plan that takes the moving arm over starts this long after its request, and the next plan
# waits until it has begun: half the default 0.4 s (a plan made too slowly for it is made again
# with a longer lead).
TAKEOVER_LEAD = 0.2  # s

names = st.one_of(
    st.permutations(NAMES),
    st.lists(st.sampled_from(NAMES + ['gripper', '', 'arm_joint_6']), max_size=7),
)
special = st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 5e-324, -7.0, 9.0])
# Made once, not per value drawn (a strategy of strategies costs more to build than to draw).
field_values = st.one_of(st.floats(-2, 2), special)
stamp_values = st.one_of(
    st.just((0, 0)),
    st.just((0, 0)),
    st.tuples(st.integers(*INT32), st.integers(0, UINT32_MAX)),
    st.tuples(st.integers(0, 10), st.integers(0, 999_999_999)),
    st.tuples(st.integers(0, 10), st.integers(1_000_000_000, UINT32_MAX)),
)


@st.composite
def positions(draw, size):
    """One point's positions: inside the ranges mostly, sometimes a special value or size."""
    if draw(st.integers(0, 9)) == 0:
        size = draw(st.integers(0, 8))
    fractions = draw(st.lists(st.floats(0.0, 1.0), min_size=size, max_size=size))
    values = [LOWER[j % 5] + f * (UPPER[j % 5] - LOWER[j % 5]) for j, f in enumerate(fractions)]
    if size and draw(st.integers(0, 7)) == 0:
        values[draw(st.integers(0, size - 1))] = draw(special)
    return [float(v) for v in values]


@st.composite
def durations(draw, count):
    """``time_from_start`` of every point: sorted, all zero, or anything int32/uint32 allows."""
    mode = draw(st.sampled_from(['increasing', 'increasing', 'zero', 'wild', 'unnormalised']))
    if mode == 'zero':
        return [(0, 0)] * count
    if mode == 'increasing':
        steps = draw(st.lists(st.floats(0.05, 3.0), min_size=count, max_size=count))
        first = draw(st.sampled_from([0.0, 0.0, 0.5, 2.0]))
        times = first + np.cumsum([0.0] + steps[1:]) if count else []
        return [(int(t), int(round((t - int(t)) * 1e9)) % 1_000_000_000) for t in times]
    if mode == 'unnormalised':
        return [(draw(st.integers(0, 5)), draw(st.integers(0, UINT32_MAX))) for _ in range(count)]
    return [(draw(st.integers(*INT32)), draw(st.integers(0, UINT32_MAX))) for _ in range(count)]


@st.composite
def stamps(draw):
    return draw(stamp_values)


@st.composite
def valid_message(draw):
    count = draw(st.integers(2, 8))
    fractions = draw(st.lists(st.floats(0.2, 0.8), min_size=5 * count, max_size=5 * count))
    steps = draw(st.lists(st.floats(0.3, 2.0), min_size=count - 1, max_size=count - 1))
    first = draw(st.sampled_from([0.0, 0.0, 1.0]))
    times = first + np.cumsum([0.0] + steps)
    positions = LOWER + np.reshape(fractions, (count, 5)) * (UPPER - LOWER)
    return to_waypoints_msg(NAMES, times, positions)


@st.composite
def mutated(draw):
    """A valid message with one or two fields broken (so the deep checks are reached too)."""
    msg = draw(valid_message())
    for _ in range(draw(st.integers(1, 2))):
        point = msg.points[draw(st.integers(0, len(msg.points) - 1))]
        mutation = draw(
            st.sampled_from(['stamp', 'nanosec', 'sec', 'value', 'order', 'zero', 'drop'])
        )
        if mutation == 'stamp':
            sec, nanosec = draw(stamps())
            msg.header.stamp = Time(sec=sec, nanosec=nanosec)
        elif mutation == 'nanosec':
            point.time_from_start.nanosec = draw(st.integers(1_000_000_000, UINT32_MAX))
        elif mutation == 'sec':
            point.time_from_start.sec = draw(st.integers(*INT32))
        elif mutation == 'value':
            values = list(point.positions)
            values[draw(st.integers(0, 4))] = draw(special)
            point.positions = values
        elif mutation == 'order':
            order = draw(st.permutations(range(5)))
            msg.joint_names = [NAMES[j] for j in order]
        elif mutation == 'zero':
            point.time_from_start = Duration()
        else:
            msg.points = msg.points[:-1]
    return msg


@st.composite
def messages(draw):
    """A random waypoints message: valid, a valid one broken, or anything at all."""
    kind = draw(st.integers(0, 2))
    if kind == 0:
        return draw(valid_message())
    if kind == 1:
        return draw(mutated())
    joint_names = list(draw(names))
    count = draw(st.integers(0, 9))
    size = len(joint_names) if draw(st.booleans()) else 5
    msg = JointTrajectory(joint_names=joint_names)
    sec, nanosec = draw(stamps())
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    for s, ns in draw(durations(count)):
        point = JointTrajectoryPoint(
            positions=draw(positions(size)), time_from_start=Duration(sec=s, nanosec=ns)
        )
        for field in ('velocities', 'accelerations', 'effort'):
            if draw(st.integers(0, 5)) == 0:
                point_size = draw(st.sampled_from([0, size, 3, 6]))
                setattr(
                    point,
                    field,
                    [float(draw(field_values)) for _ in range(point_size)],
                )
        msg.points.append(point)
    return msg


def check_plan(msg):
    """A published plan is valid: times from 0 increasing, finite, in range, at rest at the end."""
    times = point_times(msg.points)
    arrays = [
        stacked_point_field(msg.points, field, len(NAMES), allow_empty=False)
        for field in ('positions', 'velocities', 'accelerations')
    ]
    assert msg.joint_names == NAMES
    assert len(times) >= 2 and times[0] == 0.0 and np.all(np.diff(times) > 0)
    for array in arrays:
        assert array.shape == (len(times), 5) and np.all(np.isfinite(array))
    assert np.all(arrays[0] >= LOWER - 1e-9) and np.all(arrays[0] <= UPPER + 1e-9)
    np.testing.assert_allclose(arrays[1][-1], 0.0, atol=1e-6)
    np.testing.assert_allclose(arrays[2][-1], 0.0, atol=1e-6)
    assert np.all(np.abs(arrays[1]) <= YOUBOT.max_velocity * (1 + 1e-6))
    return Samples(times, *arrays)


def moving_follower(node, now):
    """A stand-in follower on ``node``: its commanded_trajectory, a 60 s motion from ``now``."""
    motion = plan_5b5([0.0, 60.0], np.array([MIDDLE - 0.4, MIDDLE + 0.4]))
    stamp = divmod(now.nanoseconds, 1_000_000_000)
    msg = to_joint_trajectory_msg(stamp, '', NAMES, motion.sample(0.5))
    COMMANDED_TRAJECTORY_PUBLISHER.create(node).publish(msg)
    return command_timeline_from_msg(msg, NAMES)


@pytest.mark.parametrize(
    'arm, count, examples', [('unknown', MESSAGES, MESSAGES // 3), ('moving', 300, 150)]
)
def test_random_waypoint_messages_each_get_one_status_and_only_valid_plans(
    ros_context, capfd, monkeypatch, arm, count, examples
):
    # The stand-in follower never shows a plan in its timeline: the planner then plans from the
    # timeline it has after waiting CONFIRMATION_TIMEOUT, whose length only costs time here.
    monkeypatch.setattr(follower_view, 'CONFIRMATION_TIMEOUT', 0.01)
    planner = PlannerNode(
        context=ros_context,
        parameter_overrides=[
            Parameter('sample_period', value=SAMPLE_PERIOD),
            Parameter('max_samples', value=MAX_SAMPLES),
            Parameter('heartbeat_period', value=HEARTBEAT_PERIOD),
            Parameter('takeover_lead', value=TAKEOVER_LEAD),
        ],
    )
    node = rclpy.create_node('fuzzer', context=ros_context)
    client = PlannerClient(node)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(planner)
    executor.add_node(node)
    timeline = moving_follower(node, planner.get_clock().now()) if arm == 'moving' else None
    rules = planner.settings.acceptance_rules
    checked = {'plans': 0, 'valid': 0}
    try:
        spin_until(
            executor,
            lambda: (
                client.alive()
                and client.publisher.get_subscription_count()
                and (timeline is None or planner._follower.timeline is not None)
            ),
            20.0,
            what='the planner',
        )

        @settings(
            max_examples=examples,
            deadline=None,
            derandomize=True,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
        )
        @given(st.lists(messages(), min_size=1, max_size=12))
        def batch_is_answered(batch):
            first = client.sent + 1
            for msg in batch:
                client.send(msg)
            spin_until(executor, client.answered, 60.0, what='every status', step=0.005)
            statuses = [client.status(n) for n in range(first, client.sent + 1)]
            assert all(
                s.level in (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
                for s in statuses
            )
            assert not any(s.message.startswith('internal error') for s in statuses), [
                s.message for s in statuses
            ]
            planned = sum(s.level == DiagnosticStatus.OK for s in statuses)
            # Superseded (WARN) requests were valid too: how many a burst supersedes depends on
            # how fast the planning thread comes back, so the planned count alone is timing.
            checked['valid'] += planned + sum(s.level == DiagnosticStatus.WARN for s in statuses)
            spin_until(
                executor,
                lambda: len(client.plans) >= checked['plans'] + planned,
                30.0,
                what='the plans',
            )
            for plan in client.plans[checked['plans'] :]:
                samples = check_plan(plan)
                if timeline is not None and (plan.header.stamp.sec or plan.header.stamp.nanosec):
                    # The follower takes it over from what it commands at the stamp.
                    accepted_command(samples, timeline.state_at(plan.header.stamp), rules)
            checked['plans'] = len(client.plans)

        batch_is_answered()
        assert client.sent >= count
        assert not client.extra_statuses
        assert checked['plans'] == len(client.plans)
        assert checked['valid'] > count // 20  # valid ones were planned or superseded
        times = [0.0, 2.0] if timeline is None else [1.0, 3.0]
        good = client.send(to_waypoints_msg(NAMES, times, [MIDDLE + 0.1, MIDDLE - 0.1]))
        spin_until(executor, lambda: client.answered(good), 20.0)
        assert client.status(good).level == DiagnosticStatus.OK, client.status(good).message
        assert client.readiness.level == DiagnosticStatus.OK
    finally:
        executor.shutdown()
        planner.destroy_node()
        node.destroy_node()
    assert 'Traceback' not in capfd.readouterr().err
