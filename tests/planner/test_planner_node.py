"""The planner node over DDS.

In-process tests (own Context each, spin_once until a deadline) and one two-process test against
the installed ``planner_node`` console script.
"""

import re
import signal
from pathlib import Path

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.core import planners
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import seconds
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import COMMAND_QOS
from fivebfive_planner.ros.spinning import spin_until as package_spin_until
from fivebfive_planner.ros.spinning import wait_until
from rclpy.duration import Duration as RosDuration
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

REPOSITORY = Path(__file__).resolve().parents[2]

NAMES = list(YOUBOT.joint_names)
MIDDLE = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
# Five taught waypoints 1.5 s apart around the middle of the ranges: well within every youBot
# limit.
WAYPOINTS = MIDDLE + 0.15 * np.array(
    [
        [0, 0, 0, 0, 0],
        [1, -1, 1, 0.5, -1],
        [0.5, 1, -1, 1, 0],
        [-1, 0.5, 0.5, -1, 1],
        [0, 0, 0, 0, 0],
    ],
    dtype=float,
)
TIMES = [0.0, 1.5, 3.0, 4.5, 6.0]
POINTS = 601  # at the default sample_period of 0.01 s
DEADLINE = 10.0  # s to wait for any expected message


def duration(t):
    return Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))


def waypoints_msg(positions=WAYPOINTS, times=TIMES, names=NAMES, stamp=None, **fields):
    msg = JointTrajectory(joint_names=list(names))
    if stamp is not None:
        msg.header.stamp = stamp
    for k, (q, t) in enumerate(zip(np.asarray(positions, dtype=float).tolist(), times)):
        point = JointTrajectoryPoint(positions=q, time_from_start=duration(t))
        for field, values in fields.items():
            setattr(point, field, values[k])
        msg.points.append(point)
    return msg


def trajectory_arrays(msg):
    times = np.array([seconds(p.time_from_start) for p in msg.points])
    return times, *(
        np.array([getattr(p, field) for p in msg.points])
        for field in ('positions', 'velocities', 'accelerations')
    )


def spin_until(executor, predicate, timeout=DEADLINE):
    package_spin_until(executor, predicate, timeout, step=0.02)


class Harness:
    """A planner node and a probe node that talks to it (a PlannerClient), on one executor."""

    def __init__(self, context, overrides=None, namespace=None, cli_args=None, topics=None):
        overrides = [Parameter(name, value=value) for name, value in (overrides or {}).items()]
        self.node = PlannerNode(
            context=context, parameter_overrides=overrides, namespace=namespace, cli_args=cli_args
        )
        topics = {
            'waypoints': 'waypoints',
            'planned_trajectory': 'planned_trajectory',
            'joint_states': 'joint_states',
            **(topics or {}),
        }
        self.probe = rclpy.create_node('probe', context=context)
        self.client = PlannerClient(
            self.probe,
            self.node.get_fully_qualified_name(),
            topics['waypoints'],
            topics['planned_trajectory'],
        )
        self.trajectories = self.client.plans
        self.joint_states = self.probe.create_publisher(JointState, topics['joint_states'], 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        self.planned = 0
        spin_until(
            self.executor,
            lambda: (
                self.client.publisher.get_subscription_count()
                and self.joint_states.get_subscription_count()
                and self.probe.count_publishers(topics['planned_trajectory'])
                and self.probe.count_publishers('/diagnostics')
            ),
        )

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()

    def request(self, msg):
        """Publish waypoints; return (status, trajectory or None) of the node's reply."""
        number = self.client.send(msg)
        spin_until(self.executor, lambda: self.client.answered(number))
        status = self.client.status(number)
        if status.level != DiagnosticStatus.OK:
            return status, None
        self.planned += 1
        spin_until(self.executor, lambda: len(self.trajectories) >= self.planned)
        # Every earlier reply was on the same reliable topic: a rejected request that had published
        # a trajectory would show up here as one too many.
        assert len(self.trajectories) == self.planned
        assert not self.client.extra_statuses
        return status, self.trajectories[-1]

    def plan(self, msg):
        status, trajectory = self.request(msg)
        assert status.level == DiagnosticStatus.OK, status.message
        return status, trajectory

    def set_joint_state(self, names, positions, velocities=()):
        """Publish a joint state until the planner would read it (it may not have matched yet)."""
        msg = JointState(name=list(names), position=list(positions), velocity=list(velocities))

        def publish_and_spin():
            self.joint_states.publish(msg)
            self.executor.spin_once(timeout_sec=0.02)

        def taken():
            newest = self.node._joint_states.take()
            return newest is not None and deserialize_message(newest[0], JointState) == msg

        wait_until(taken, DEADLINE, publish_and_spin, what='the planner reading the joint state')

    def now(self):
        return self.node.get_clock().now()


@pytest.fixture
def harness_factory(ros_context, closing):
    return lambda **kwargs: closing(Harness(ros_context, **kwargs))


def values_of(status):
    return {pair.key: pair.value for pair in status.values}


@pytest.mark.parametrize('limit_policy', ['scale', 'reject'])
def test_waypoints_the_spline_would_overshoot_are_planned_inside_the_ranges(
    harness_factory, limit_policy
):
    """The core keeps the ranges through 5-B-5's shape: nothing that fits inside is refused."""
    harness = harness_factory(overrides={'limit_policy': limit_policy})
    positions = overshooting_waypoints()
    slow = np.multiply(TIMES, 4)  # within the limits as given: no scaling
    status, trajectory = harness.plan(waypoints_msg(positions=positions, times=slow))
    times, planned, _, _ = trajectory_arrays(trajectory)
    assert status.level == DiagnosticStatus.OK, status.message
    np.testing.assert_allclose(planned[np.searchsorted(times, slow - 1e-9)], positions, atol=1e-9)
    assert np.all(planned <= YOUBOT.position_upper + 1e-8)
    assert np.all(planned >= YOUBOT.position_lower - 1e-8)


def test_good_plan_passes_the_waypoints_at_their_times_and_ends_at_rest(harness_factory):
    harness = harness_factory()
    stamp = (harness.now() + RosDuration(seconds=2)).to_msg()
    status, trajectory = harness.plan(waypoints_msg(stamp=stamp))
    times, positions, velocities, accelerations = trajectory_arrays(trajectory)

    assert trajectory.joint_names == NAMES
    assert (trajectory.header.stamp.sec, trajectory.header.stamp.nanosec) == (
        stamp.sec,
        stamp.nanosec,
    )
    np.testing.assert_allclose(np.diff(times), 0.01, atol=1e-9)
    assert times[0] == 0.0 and trajectory.points[-1].time_from_start == duration(6.0)
    at_waypoints = np.searchsorted(times, TIMES)
    np.testing.assert_allclose(times[at_waypoints], TIMES, atol=1e-9)
    np.testing.assert_allclose(positions[at_waypoints], WAYPOINTS, atol=1e-9)
    for end in (0, -1):
        np.testing.assert_allclose(velocities[end], 0.0, atol=1e-9)
        np.testing.assert_allclose(accelerations[end], 0.0, atol=1e-9)

    values = values_of(status)
    assert values['method'] == '5b5'
    assert values['request'] == values['publication_sequence_number'] == '1'
    assert int(values['points']) == len(times) == POINTS
    assert float(values['duration_s']) == pytest.approx(6.0)
    assert values['start'] == 'first waypoint'
    for kind in ('velocity', 'acceleration', 'jerk'):
        assert 0 < float(values[f'peak_{kind}_fraction']) <= 1
    assert float(values['planning_time_ms']) > 0


def overshooting_waypoints():
    """Two equal waypoints just under joint 2's upper limit.

    The spline bulges over it between them.
    """
    positions = WAYPOINTS.copy()
    positions[1:4, 1] = [YOUBOT.position_upper[1] - 0.01] * 3
    positions[2, 1] = YOUBOT.position_upper[1] - 0.3
    return positions


def too_fast():
    return np.multiply(TIMES, 0.2)


def six_waypoints():
    return waypoints_msg(positions=np.vstack([WAYPOINTS, WAYPOINTS[1]]), times=TIMES + [7.5])


def long_times():
    return [0.0, 5.0, 10.0, 15.0, 20.0]


BAD_REQUESTS = [
    # (id, parameter overrides, message factory taking the harness, expected reason)
    ('empty joint_names', {}, lambda h: waypoints_msg(names=[]), r"joint_names is empty"),
    (
        'duplicate name',
        {},
        lambda h: waypoints_msg(names=NAMES[:4] + NAMES[:1]),
        r"joint_names\[4\] = 'arm_joint_1' duplicates joint_names\[0\]",
    ),
    (
        'foreign name',
        {},
        lambda h: waypoints_msg(names=NAMES[:4] + ['gripper']),
        r"missing \['arm_joint_5'\], unexpected \['gripper'\]",
    ),
    (
        'no points',
        {},
        lambda h: waypoints_msg(positions=np.zeros((0, 5)), times=[]),
        r"points is empty",
    ),
    (
        'short positions',
        {},
        lambda h: waypoints_msg(positions=WAYPOINTS[:, :4]),
        r"points\[0\]\.positions has 4 values, expected 5",
    ),
    (
        'wrong velocities size',
        {},
        lambda h: waypoints_msg(velocities=[[0.0] * 3] * 5),
        r"points\[0\]\.velocities has 3 values, expected 0 or 5",
    ),
    (
        'wrong accelerations size',
        {},
        lambda h: waypoints_msg(accelerations=[[]] * 4 + [[0.0] * 6]),
        r"points\[4\]\.accelerations has 6 values, expected 0 or 5",
    ),
    (
        'wrong effort size',
        {},
        lambda h: waypoints_msg(effort=[[]] * 2 + [[1.0]] + [[]] * 2),
        r"points\[2\]\.effort has 1 values, expected 0 or 5",
    ),
    (
        'nan position',
        {},
        lambda h: waypoints_msg(
            positions=np.where(np.arange(25).reshape(5, 5) == 16, np.nan, WAYPOINTS)
        ),
        r"points\[3\]\.positions\[1\] = nan",
    ),
    (
        'inf velocity',
        {},
        lambda h: waypoints_msg(velocities=[[0.0] * 5] * 4 + [[0, 0, float('inf'), 0, 0]]),
        r"points\[4\]\.velocities\[2\] = inf",
    ),
    (
        'equal times',
        {},
        lambda h: waypoints_msg(times=[0.0, 1.0, 1.0, 2.0, 3.0]),
        r"points\[2\]\.time_from_start = 1 s is not after points\[1\]\.time_from_start = 1 s",
    ),
    (
        'some zero times',
        {},
        lambda h: waypoints_msg(times=[0.0, 0.0, 0.0, 2.0, 3.0]),
        r"points\[1\]\.time_from_start = 0 s but points\[3\]\.time_from_start = 2 s",
    ),
    (
        'negative time',
        {},
        lambda h: waypoints_msg(times=[0.0, -1.0, 1.0, 2.0, 3.0]),
        r"points\[1\]\.time_from_start = -1 s is negative",
    ),
    (
        'position out of range',
        {},
        lambda h: waypoints_msg(
            positions=np.where(
                np.arange(25).reshape(5, 5) == 11, YOUBOT.position_lower[1] - 0.1, WAYPOINTS
            )
        ),
        r"points\[2\]\.positions\[1\] = -0\.1 rad is outside the range "
        r"\[0, 2\.70526\d*\] rad of joint 'arm_joint_2'",
    ),
    (
        'too many waypoints',
        {'max_waypoints': 5},
        lambda h: six_waypoints(),
        r"points has 6 waypoints, more than max_waypoints = 5",
    ),
    (
        'limit broken with reject',
        {'limit_policy': 'reject'},
        lambda h: waypoints_msg(times=too_fast()),
        r"breaks max_(velocity|acceleration|jerk) of 'arm_joint_\d': "
        r"peak .* and limit_policy is 'reject'",
    ),
    (
        'stamp in the past',
        {},
        lambda h: waypoints_msg(stamp=(h.now() - RosDuration(seconds=60)).to_msg()),
        r"header\.stamp = .* plus the last waypoint's time_from_start 6 s ends 5\d\.\d* s in "
        r"the past",
    ),
    (
        'too many samples',
        {'max_samples': 1000},
        lambda h: waypoints_msg(times=long_times()),
        r"the plan lasts 20 s and needs 2001 points .* more than max_samples = 1000",
    ),
    (
        'single waypoint without state',
        {},
        lambda h: waypoints_msg(positions=WAYPOINTS[:1], times=[1.0]),
        r"points has 1 waypoint and there is no current position to start from",
    ),
]


@pytest.mark.parametrize(
    'overrides, make_msg, match',
    [case[1:] for case in BAD_REQUESTS],
    ids=[case[0] for case in BAD_REQUESTS],
)
def test_bad_request_is_rejected_and_the_next_good_one_planned(
    harness_factory, overrides, make_msg, match
):
    harness = harness_factory(overrides=overrides)
    status, trajectory = harness.request(make_msg(harness))
    assert status.level == DiagnosticStatus.ERROR
    assert trajectory is None
    assert re.search(match, status.message), status.message
    harness.plan(waypoints_msg())


def test_too_fast_times_are_slowed_uniformly_with_limit_policy_scale(harness_factory):
    harness = harness_factory()
    status, trajectory = harness.plan(waypoints_msg(times=too_fast()))
    times, _, velocities, accelerations = trajectory_arrays(trajectory)
    values = values_of(status)
    scale = float(values['time_scale'])
    assert scale > 1
    # The status gives time_scale to 6 significant digits.
    assert times[-1] == pytest.approx(too_fast()[-1] * scale, rel=1e-5)
    # Slowed by the smallest factor: the tightest limit is reached, none is exceeded.
    fractions = [
        float(values[f'peak_{kind}_fraction']) for kind in ('velocity', 'acceleration', 'jerk')
    ]
    assert max(fractions) == pytest.approx(1.0, rel=1e-4)
    assert np.all(np.abs(velocities) <= YOUBOT.max_velocity * (1 + 1e-6))
    assert np.all(np.abs(accelerations) <= YOUBOT.max_acceleration * (1 + 1e-6))


def test_reordered_joint_names_are_planned_in_the_configured_order(harness_factory):
    harness = harness_factory()
    _, expected = harness.plan(waypoints_msg())
    order = [3, 0, 4, 2, 1]
    _, reordered = harness.plan(
        waypoints_msg(positions=WAYPOINTS[:, order], names=[NAMES[i] for i in order])
    )
    assert reordered.joint_names == NAMES
    for got, want in zip(trajectory_arrays(reordered), trajectory_arrays(expected)):
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_namespace_and_remapping_apply_to_every_relative_topic(harness_factory):
    harness = harness_factory(
        namespace='cell',
        cli_args=['--ros-args', '-r', 'waypoints:=taught'],
        topics={
            'waypoints': '/cell/taught',
            'planned_trajectory': '/cell/planned_trajectory',
            'joint_states': '/cell/joint_states',
        },
    )
    _, trajectory = harness.plan(waypoints_msg())
    assert len(trajectory.points) == POINTS


def test_all_zero_times_are_assigned_from_the_limits(harness_factory):
    harness = harness_factory()
    status, trajectory = harness.plan(waypoints_msg(times=[0.0] * 5))
    values = values_of(status)
    assert float(values['duration_s']) > 0
    # Times from the limits are scaled so the tightest limit is reached exactly.
    assert max(
        float(values[f'peak_{k}_fraction']) for k in ('velocity', 'acceleration', 'jerk')
    ) == pytest.approx(1.0, rel=1e-4)
    np.testing.assert_allclose(
        trajectory_arrays(trajectory)[1][[0, -1]], WAYPOINTS[[0, -1]], atol=1e-9
    )


def test_runtime_parameter_change_applies_to_the_next_plan(harness_factory):
    harness = harness_factory()
    results = harness.node.set_parameters(
        [Parameter('sample_period', value=0.02), Parameter('method', value='minjerk')]
    )
    assert all(result.successful for result in results)
    status, trajectory = harness.plan(waypoints_msg())
    assert values_of(status)['method'] == 'minjerk'
    assert len(trajectory.points) == 301

    harness.node.set_parameters(
        [
            Parameter('method', value='5b5'),
            Parameter('nurbs_degree', value=5),
            Parameter('optimize', value='jerk'),
        ]
    )
    status, _ = harness.plan(waypoints_msg())
    assert values_of(status)['method'] == '5b5'


@pytest.mark.parametrize(
    'name, value, reason',
    [
        (
            'method',
            'cubic',
            r"method must be one of \['5b5', '353', 'bspline', 'minjerk'\], got 'cubic'",
        ),
        ('sample_period', -0.01, r"not within bounds|range"),
        ('nurbs_degree', 4, r"step|range|bounds"),
        ('optimize', 'snap', r"optimize must be one of \['none', 'jerk'\], got 'snap'"),
        ('max_velocity', [1.0, 1.0], r"max_velocity needs one value per joint \(5\), got 2"),
        ('max_jerk', [10.0, 10.0, -1.0, 10.0, 10.0], r"max_jerk must be > 0 for every joint"),
        ('max_acceleration', [1.0, float('inf'), 1.0, 1.0, 1.0], r"or \.inf for all \(no limit\)"),
        (
            'position_lower',
            [0.0, 3.0, 0.0, 0.0, 0.0],
            r"position_lower must be below position_upper .*'arm_joint_2'",
        ),
        ('limit_policy', 'clip', r"limit_policy must be one of \['scale', 'reject'\], got 'clip'"),
        ('publish_mode', 'json', r"publish_mode must be one of \['cdr', 'message'\]"),
        ('joint_names', ['a', 'b', 'c', 'd', 'e'], r"read-only|read_only|read only"),
    ],
)
def test_bad_parameter_value_is_refused_and_the_old_one_kept(harness_factory, name, value, reason):
    harness = harness_factory()
    before = harness.node.get_parameter(name).value
    (result,) = harness.node.set_parameters([Parameter(name, value=value)])
    assert not result.successful
    assert re.search(reason, result.reason, re.IGNORECASE), result.reason
    after = harness.node.get_parameter(name).value
    assert np.array_equal(np.asarray(after), np.asarray(before))
    _, trajectory = harness.plan(waypoints_msg())
    assert len(trajectory.points) == POINTS


def test_invalid_override_is_refused_at_construction(ros_context):
    with pytest.raises(ParameterException, match="max_velocity needs one value per joint"):
        PlannerNode(
            context=ros_context, parameter_overrides=[Parameter('max_velocity', value=[1.0])]
        )


def test_plan_starts_from_the_current_joint_state(harness_factory):
    harness = harness_factory()
    current = MIDDLE + 0.1
    # Extra joints (wheels, gripper) in joint_states are ignored; order does not matter.
    harness.set_joint_state(['wheel_1'] + NAMES[::-1], [7.0] + current[::-1].tolist())
    status, trajectory = harness.plan(waypoints_msg(times=np.add(TIMES, 1.5)))
    times, positions, velocities, _ = trajectory_arrays(trajectory)
    assert values_of(status)['start'] == 'joint_states'
    np.testing.assert_allclose(positions[0], current, atol=1e-12)
    np.testing.assert_allclose(velocities[0], 0.0, atol=1e-9)
    at_waypoints = np.searchsorted(times, np.add(TIMES, 1.5) - 1e-9)
    np.testing.assert_allclose(positions[at_waypoints], WAYPOINTS, atol=1e-9)


def test_a_current_position_outside_the_range_is_rejected(harness_factory):
    harness = harness_factory()
    current = MIDDLE.copy()
    current[2] = YOUBOT.position_upper[2] + 0.05
    harness.set_joint_state(NAMES, current)
    status, trajectory = harness.request(waypoints_msg(times=np.add(TIMES, 1.0)))
    assert status.level == DiagnosticStatus.ERROR and trajectory is None
    assert re.search(
        r"the current position from joint_states, 2\.68\d* rad for 'arm_joint_3', is outside",
        status.message,
    ), status.message
    # Back inside, the same request is planned from there.
    harness.set_joint_state(NAMES, MIDDLE)
    harness.plan(waypoints_msg(times=np.add(TIMES, 1.0)))


def test_a_plan_that_would_jump_from_the_measured_position_is_rejected(harness_factory):
    harness = harness_factory()
    harness.set_joint_state(NAMES, WAYPOINTS[0] + 0.05)
    # The first waypoint at t = 0 is the start: 0.05 rad away from where the arm is.
    status, trajectory = harness.request(waypoints_msg())
    assert status.level == DiagnosticStatus.ERROR and trajectory is None
    assert re.search(
        r"the trajectory follower would reject the plan: first point's position of arm_joint_\d "
        r"is -0\.0500 rad away from the commanded state \(tolerance 0\.02 rad\)",
        status.message,
    ), status.message
    harness.set_joint_state(NAMES, WAYPOINTS[0] + 0.005)
    harness.plan(waypoints_msg())


def test_a_moving_arm_seen_only_in_joint_states_is_not_taken_over(harness_factory):
    harness = harness_factory()
    velocity = np.array([0.0, 0.3, 0.0, 0.0, 0.0])
    harness.set_joint_state(NAMES, MIDDLE, velocity)
    # From joint_states a plan starts at rest: a follower moving at 0.3 rad/s refuses that.
    status, trajectory = harness.request(waypoints_msg(times=np.add(TIMES, 1.0)))
    assert status.level == DiagnosticStatus.ERROR and trajectory is None
    assert re.search(
        r"would reject the plan: first point's velocity of arm_joint_2 is -0\.3000 rad/s away",
        status.message,
    ), status.message


def test_without_joint_state_the_first_waypoint_is_held_until_its_time(harness_factory):
    harness = harness_factory(overrides={'joint_state_timeout': 0.0})
    harness.set_joint_state(NAMES, MIDDLE + 0.1)  # present but not to be used
    status, trajectory = harness.plan(waypoints_msg(times=np.add(TIMES, 0.5)))
    times, positions, velocities, _ = trajectory_arrays(trajectory)
    assert 'no joint_states within 0.0 s' in values_of(status)['start']
    held = times <= 0.5 + 1e-9
    np.testing.assert_allclose(
        positions[held], np.broadcast_to(WAYPOINTS[0], positions[held].shape), atol=1e-12
    )
    np.testing.assert_allclose(velocities[held], 0.0, atol=1e-12)
    assert times[-1] == pytest.approx(6.5)


def test_a_stale_joint_state_is_not_used(harness_factory):
    harness = harness_factory(overrides={'joint_state_timeout': 0.2})
    harness.set_joint_state(NAMES, MIDDLE + 0.1)
    received = harness.now()
    spin_until(harness.executor, lambda: (harness.now() - received).nanoseconds > 0.3e9)
    status, trajectory = harness.plan(waypoints_msg(times=np.add(TIMES, 0.5)))
    assert 'no joint_states within 0.2 s' in values_of(status)['start']
    np.testing.assert_allclose(trajectory.points[0].positions, WAYPOINTS[0], atol=1e-12)


def test_unused_waypoint_velocities_are_reported_and_logged_once(harness_factory, capfd):
    harness = harness_factory()
    zeros = [[0.0] * 5] * 5
    for _ in range(2):
        status, _ = harness.plan(waypoints_msg(velocities=zeros, accelerations=zeros))
        assert values_of(status)['unused_waypoint_fields'] == 'velocities accelerations'
    log = capfd.readouterr().err
    assert log.count('waypoint velocities, accelerations given: method 5b5') == 1, log


def test_an_internal_error_is_reported_and_the_node_keeps_serving(harness_factory, monkeypatch):
    def broken_planner(times, positions, *, limits=None):
        raise ZeroDivisionError("a bug in a planner")

    monkeypatch.setitem(planners.METHODS, 'bspline', broken_planner)
    harness = harness_factory(overrides={'method': 'bspline'})
    status, trajectory = harness.request(waypoints_msg())
    assert status.level == DiagnosticStatus.ERROR and trajectory is None
    assert status.message == "internal error while planning: ZeroDivisionError: a bug in a planner"
    harness.node.set_parameters([Parameter('method', value='5b5')])
    harness.plan(waypoints_msg())


def test_message_publish_mode_sends_the_same_trajectory_as_cdr(harness_factory):
    harness = harness_factory()
    _, from_cdr = harness.plan(waypoints_msg())
    harness.node.set_parameters([Parameter('publish_mode', value='message')])
    _, from_message = harness.plan(waypoints_msg())
    assert from_message == from_cdr


@pytest.mark.slow
def test_planner_node_console_script_plans_over_dds(process_probe):
    """Two processes: the installed ``planner_node`` with --ros-args, and this test's probe."""
    process = process_probe.start(
        'planner_node',
        '-p',
        'method:=353',
        '-p',
        'sample_period:=0.05',
        '-p',
        'max_acceleration:=[10.0, 10.0, 10.0, 10.0, 10.0]',
        '-p',
        'max_jerk:=[1e3, 1e3, 1e3, 1e3, 1e3]',
        '-r',
        '__ns:=/cell',
        '-r',
        'waypoints:=taught',
    )
    probe = process_probe.node
    trajectories, diagnostics = [], []
    probe.create_subscription(
        JointTrajectory, '/cell/planned_trajectory', trajectories.append, COMMAND_QOS
    )
    probe.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    publisher = probe.create_publisher(JointTrajectory, '/cell/taught', COMMAND_QOS)

    def connected():
        return publisher.get_subscription_count() and probe.count_publishers(
            '/cell/planned_trajectory'
        )

    process_probe.spin_until(connected, 20.0, what="planner_node's endpoints")
    publisher.publish(waypoints_msg())
    process_probe.spin_until(
        lambda: (
            trajectories
            and any(
                s.name.endswith(': trajectory planning') for a in diagnostics for s in a.status
            )
        ),
        DEADLINE,
        what="the plan and its status",
    )
    output = process.stop(signal.SIGINT)
    assert process.returncode == 0, output
    assert 'ready: method 353' in output and '/cell/taught -> /cell/planned_trajectory' in output
    # The readiness heartbeat shares /diagnostics: the plan's answer is the one named for it.
    (status,) = [
        s for a in diagnostics for s in a.status if s.name.endswith(': trajectory planning')
    ]
    assert status.level == DiagnosticStatus.OK, status.message
    assert values_of(status)['method'] == '353'
    assert values_of(status)['time_scale'] == '1'
    times, positions, _, _ = trajectory_arrays(trajectories[0])
    assert len(times) == 121
    np.testing.assert_allclose(positions[np.searchsorted(times, TIMES)], WAYPOINTS, atol=1e-9)


@pytest.mark.slow
def test_publish_waypoints_example_gets_a_plan(harness_factory, process_probe):
    harness = harness_factory()
    example = process_probe.start_python(str(REPOSITORY / 'examples' / '01_publish_waypoints.py'))
    spin_until(harness.executor, lambda: example.returncode is not None, timeout=30.0)
    output = example.finish()
    assert example.returncode == 0, output
    assert re.search(r"planned: 5b5: 4 waypoints, 6\.000 s, 601 points", output), output
    assert "received 601 points, the last at 6.000 s" in output
