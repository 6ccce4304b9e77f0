"""Message <-> numpy conversions of the planner node.

One test per validation rule, and the outputs.
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from fivebfive_planner.core import AcceptanceRules, Samples
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.node.conversions import (
    FollowerTimeBase,
    acceptance_rules_from_status,
    command_timeline_from_msg,
    diagnostic_array,
    follower_contract_status,
    joint_state_from_msg,
    seconds,
    time_base_from_status,
    to_joint_trajectory_cdr,
    to_joint_trajectory_msg,
    waypoints_from_msg,
)
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = ('a', 'b', 'c')
LOWER = np.array([-1.0, -2.0, -3.0])
UPPER = np.array([1.0, 2.0, 3.0])
TIMES = [(0, 0), (0, 500_000_000), (1, 250_000_000), (2, 0)]
POSITIONS = [[0.0, 0.0, 0.0], [0.5, -1.0, 2.0], [-0.5, 1.5, -2.5], [0.9, 1.9, 2.9]]


def make_msg(names=NAMES, positions=POSITIONS, times=TIMES, **fields):
    msg = JointTrajectory(joint_names=list(names))
    msg.header.stamp = Time(sec=12, nanosec=34)
    msg.header.frame_id = 'arm_base'
    for k, (q, (sec, nanosec)) in enumerate(zip(positions, times)):
        point = JointTrajectoryPoint(
            positions=q, time_from_start=Duration(sec=sec, nanosec=nanosec)
        )
        for field, values in fields.items():
            setattr(point, field, values[k])
        msg.points.append(point)
    return msg


def convert(msg, max_waypoints=100):
    return waypoints_from_msg(msg, NAMES, LOWER, UPPER, max_waypoints)


def test_good_message_converts_to_arrays():
    request = convert(make_msg())
    np.testing.assert_array_equal(request.times, [0.0, 0.5, 1.25, 2.0])
    np.testing.assert_array_equal(request.positions, POSITIONS)
    assert request.stamp == (12, 34)
    assert request.frame_id == 'arm_base'
    assert request.ignored_fields == ()


def test_reordered_joint_names_are_remapped_to_the_configured_order():
    order = [2, 0, 1]
    msg = make_msg(
        names=[NAMES[i] for i in order], positions=np.array(POSITIONS)[:, order].tolist()
    )
    np.testing.assert_array_equal(convert(msg).positions, POSITIONS)


def test_all_zero_times_mean_times_from_the_limits():
    assert convert(make_msg(times=[(0, 0)] * 4)).times is None


def test_correct_velocities_and_accelerations_are_reported_as_ignored():
    dof_values = [[0.1, 0.2, 0.3]] * 4
    request = convert(make_msg(velocities=dof_values, accelerations=dof_values))
    assert request.ignored_fields == ('velocities', 'accelerations')


def test_velocities_may_be_given_in_some_points_only():
    request = convert(make_msg(velocities=[[], [0.1, 0.2, 0.3], [], []]))
    assert request.ignored_fields == ('velocities',)


NAN, INF = float('nan'), float('inf')
GOOD = [[0.1, 0.2, 0.3]] * 4


@pytest.mark.parametrize(
    'msg, match',
    [
        (make_msg(names=[]), r"joint_names is empty; expected the joints \['a', 'b', 'c'\]"),
        (make_msg(names=['a', 'b', 'a']), r"joint_names\[2\] = 'a' duplicates joint_names\[0\]"),
        (make_msg(names=['a', 'b', 'x']), r"missing \['c'\], unexpected \['x'\]"),
        (
            make_msg(names=['a', 'b']),
            r"joint_names \['a', 'b'\] are not the configured joints .*missing \['c'\]",
        ),
        (make_msg(positions=[], times=[]), r"points is empty"),
        (
            make_msg(positions=POSITIONS[:2] + [[0.0, 0.0]] + POSITIONS[3:]),
            r"points\[2\]\.positions has 2 values, expected 3 \(one per joint\)",
        ),
        (
            make_msg(velocities=GOOD[:3] + [[0.0]]),
            r"points\[3\]\.velocities has 1 values, expected 0 or 3",
        ),
        (
            make_msg(accelerations=[[1.0, 2.0, 3.0, 4.0]] + GOOD[1:]),
            r"points\[0\]\.accelerations has 4 values, expected 0 or 3",
        ),
        (
            make_msg(effort=[[], [1.0], [], []]),
            r"points\[1\]\.effort has 1 values, expected 0 or 3",
        ),
        (
            make_msg(positions=POSITIONS[:3] + [[0.0, NAN, 0.0]]),
            r"points\[3\]\.positions\[1\] = nan",
        ),
        (
            make_msg(positions=[[INF, 0.0, 0.0]] + POSITIONS[1:]),
            r"points\[0\]\.positions\[0\] = inf",
        ),
        (
            make_msg(velocities=[[], [], [0.0, 0.0, -INF], []]),
            r"points\[2\]\.velocities\[2\] = -inf",
        ),
        (make_msg(accelerations=[[0.0, NAN, 0.0]] * 4), r"points\[0\]\.accelerations\[1\] = nan"),
        (make_msg(effort=[[], [], [], [NAN, 0.0, 0.0]]), r"points\[3\]\.effort\[0\] = nan"),
        (
            make_msg(times=[(0, 0), (-1, 0), (1, 0), (2, 0)]),
            r"points\[1\]\.time_from_start = -1 s is negative",
        ),
        # builtin_interfaces defines nanosec < 1e9: (1 s, 2.5e9 ns) is not 3.5 s but an error.
        (
            make_msg(times=[(0, 0), (1, 2_500_000_000), (4, 0), (5, 0)]),
            r"points\[1\]\.time_from_start\.nanosec = 2500000000 is not below 1e9 .*sec = 1",
        ),
        (
            make_msg(times=[(0, 0), (-1, 1_500_000_000), (4, 0), (5, 0)]),
            r"points\[1\]\.time_from_start\.nanosec = 1500000000 is not below 1e9 .*sec = -1",
        ),
        (
            make_msg(times=[(0, 0), (1, 0), (1, 0), (2, 0)]),
            r"points\[2\]\.time_from_start = 1 s is not after points\[1\]\.time_from_start = 1 s",
        ),
        (
            make_msg(times=[(0, 0), (2, 0), (1, 0), (3, 0)]),
            r"points\[2\]\.time_from_start = 1 s is not after points\[1\]\.time_from_start = 2 s",
        ),
        (
            make_msg(times=[(0, 0), (0, 0), (1, 0), (2, 0)]),
            r"points\[1\]\.time_from_start = 0 s but points\[2\]\.time_from_start = 1 s: "
            r".*zero in every point",
        ),
        (
            make_msg(times=[(1, 0), (2, 0), (0, 0), (0, 0)]),
            r"points\[2\]\.time_from_start = 0 s but points\[0\]\.time_from_start = 1 s",
        ),
        (
            make_msg(positions=POSITIONS[:1] + [[0.5, -2.5, 2.0]] + POSITIONS[2:]),
            r"points\[1\]\.positions\[1\] = -2\.5 rad is outside the range "
            r"\[-2, 2\] rad of joint 'b'",
        ),
        (
            make_msg(names=['c', 'a', 'b'], positions=[[3.5, 0.0, 0.0]] + POSITIONS[1:]),
            r"points\[0\]\.positions\[0\] = 3\.5 rad is outside the range "
            r"\[-3, 3\] rad of joint 'c'",
        ),
    ],
)
def test_each_rule_rejects_with_field_index_and_value(msg, match):
    with pytest.raises(ValueError, match=match):
        convert(msg)


def test_more_points_than_max_waypoints_are_rejected():
    with pytest.raises(ValueError, match=r"points has 4 waypoints, more than max_waypoints = 3"):
        convert(make_msg(), max_waypoints=3)


def test_joint_state_in_configured_order_ignoring_other_joints():
    msg = JointState(name=['wheel', 'c', 'a', 'b'], position=[9.0, 3.0, 1.0, 2.0])
    state = joint_state_from_msg(msg, NAMES)
    np.testing.assert_array_equal(state.positions, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(state.velocities, 0.0)
    np.testing.assert_array_equal(state.accelerations, 0.0)
    msg.velocity = [0.0, -0.3, 0.1, 0.2]
    np.testing.assert_array_equal(joint_state_from_msg(msg, NAMES).velocities, [0.1, 0.2, -0.3])


@pytest.mark.parametrize(
    'msg, match',
    [
        (
            JointState(name=['a', 'b', 'c'], position=[1.0, 2.0]),
            r"joint_states has 3 names but 2 values in position",
        ),
        (
            JointState(name=['a', 'c'], position=[1.0, 2.0]),
            r"joint_states has no position for \['b'\]",
        ),
        (
            JointState(name=['c', 'b', 'a'], position=[1.0, NAN, 2.0]),
            r"joint_states position\[1\] = nan \('b'\)",
        ),
        (
            JointState(name=['a', 'b', 'c'], position=[1.0, 2.0, 3.0], velocity=[0.0]),
            r"joint_states has 3 names but 1 values in velocity",
        ),
        (
            JointState(name=['c', 'b', 'a'], position=[1.0, 2.0, 3.0], velocity=[0.0, 0.0, INF]),
            r"joint_states velocity\[2\] = inf \('a'\)",
        ),
    ],
)
def test_bad_joint_states_are_rejected(msg, match):
    with pytest.raises(ValueError, match=match):
        joint_state_from_msg(msg, NAMES)


def random_samples(rng, count, dof=3):
    times = np.append(0.01 * np.arange(count - 1), 0.01 * (count - 2) + 0.004)
    return Samples(times, *(rng.normal(size=(count, dof)) for _ in range(3)))


@pytest.mark.parametrize('count', [1, 2, 301])
def test_message_and_cdr_outputs_carry_the_same_trajectory(rng, count):
    samples = random_samples(rng, count)
    msg = to_joint_trajectory_msg((5, 6), 'world', NAMES, samples)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (5, 6, 'world')
    assert msg.joint_names == list(NAMES)
    assert len(msg.points) == count
    for k in (0, count - 1):
        point = msg.points[k]
        np.testing.assert_array_equal(point.positions, samples.positions[k])
        np.testing.assert_array_equal(point.velocities, samples.velocities[k])
        np.testing.assert_array_equal(point.accelerations, samples.accelerations[k])
        assert len(point.effort) == 0
        assert seconds(point.time_from_start) == pytest.approx(samples.times[k], abs=5e-10)
    encoded = to_joint_trajectory_cdr((5, 6), 'world', NAMES, samples)
    assert deserialize_message(encoded, JointTrajectory) == msg


def test_diagnostic_array_holds_one_status_with_string_values():
    array = diagnostic_array(
        Time(sec=3), 'planner: planning', DiagnosticStatus.ERROR, 'bad', {'points': 7}
    )
    assert array.header.stamp.sec == 3
    (status,) = array.status
    assert (status.level, status.name, status.message) == (
        DiagnosticStatus.ERROR,
        'planner: planning',
        'bad',
    )
    assert [(v.key, v.value) for v in status.values] == [('points', '7')]


def test_an_unnormalised_header_stamp_is_rejected_naming_it():
    msg = make_msg()
    msg.header.stamp = Time(sec=5, nanosec=3_500_000_000)
    with pytest.raises(ValueError, match=r"header\.stamp\.nanosec = 3500000000 is not below 1e9"):
        convert(msg)


# --- the bridge's command timeline (commanded_trajectory) ---


def timeline_msg(rng, count=6, names=NAMES, stamp=(100, 999_999_999)):
    # Whole nanoseconds, as the bridge's times are (its steps and the messages' times).
    times = np.round(np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.4, count - 1))]), 9)
    samples = Samples(times, *(rng.normal(size=(count, 3)) for _ in range(3)))
    columns = [NAMES.index(name) for name in names]
    msg = to_joint_trajectory_msg(
        stamp,
        '',
        names,
        samples._replace(
            **{
                f: getattr(samples, f)[:, columns]
                for f in ('positions', 'velocities', 'accelerations')
            }
        ),
    )
    return msg, samples


def test_a_command_timeline_is_the_hermite_interpolant_of_its_points(rng):
    msg, samples = timeline_msg(rng, names=('c', 'a', 'b'))
    timeline = command_timeline_from_msg(msg, NAMES)
    assert timeline.stamp == (100, 999_999_999)
    expected = make_hermite(*samples)
    t = np.linspace(0.0, samples.times[-1], 400)
    for nu in range(3):
        np.testing.assert_allclose(timeline.trajectory(t, nu), expected(t, nu), atol=1e-9)
    # After the last point: its position, at rest.
    end = timeline.trajectory.state(samples.times[-1] + 5.0)
    np.testing.assert_allclose(end.positions, samples.positions[-1], rtol=1e-9)
    assert not end.velocities.any() and not end.accelerations.any()


def test_a_command_timeline_state_at_a_stamp_counts_whole_nanoseconds(rng):
    msg, samples = timeline_msg(rng)
    timeline = command_timeline_from_msg(msg, NAMES)
    # 1 ns after the stamp crosses a second: exact integer arithmetic, not float seconds.
    assert timeline.seconds_after_stamp(Time(sec=101, nanosec=0)) == pytest.approx(1e-9)
    state = timeline.state_at((101, 250_000_000))
    np.testing.assert_allclose(state.positions, make_hermite(*samples)(0.250000001), rtol=1e-9)
    with pytest.raises(ValueError, match=r"is 1e-09 s before the command timeline's stamp"):
        timeline.state_at((100, 999_999_998))


def test_a_one_point_command_timeline_holds_still(rng):
    msg, _ = timeline_msg(rng, count=1)
    msg.points[0].velocities = [0.0] * 3
    msg.points[0].accelerations = [0.0] * 3
    timeline = command_timeline_from_msg(msg, NAMES)
    for t in (0.0, 0.5, 1e4):
        state = timeline.trajectory.state(t)
        np.testing.assert_array_equal(state.positions, msg.points[0].positions)
        assert not state.velocities.any()


def edit_timeline(edit):
    def make(rng):
        msg, _ = timeline_msg(rng)
        edit(msg)
        return msg

    return make


@pytest.mark.parametrize(
    'edit, match',
    [
        (lambda m: setattr(m, 'joint_names', ['a', 'b', 'x']), r"missing \['c'\], unexpected"),
        (lambda m: setattr(m, 'points', []), 'points is empty: a command timeline has at least'),
        (
            lambda m: setattr(m.points[2], 'accelerations', []),
            r'points\[2\].accelerations has 0 values, expected 3',
        ),
        (
            lambda m: m.points[4].velocities.__setitem__(1, np.nan),
            r'points\[4\].velocities\[1\] = nan',
        ),
        (
            lambda m: setattr(m.points[3], 'time_from_start', m.points[2].time_from_start),
            r'points\[3\].time_from_start = .* is not after points\[2\]',
        ),
        (
            lambda m: setattr(m.points[1].time_from_start, 'nanosec', 1_500_000_000),
            r'points\[1\].time_from_start.nanosec = 1500000000 is not below 1e9',
        ),
        (
            lambda m: setattr(m.header.stamp, 'nanosec', 2_000_000_000),
            r'header.stamp.nanosec = 2000000000 is not below 1e9',
        ),
        (
            lambda m: setattr(m, 'points', m.points[:1]),
            r'points\[0\] is the only point \(holding still\) but its velocities\[0\]',
        ),
    ],
)
def test_a_bad_command_timeline_is_refused_naming_field_and_value(rng, edit, match):
    with pytest.raises(ValueError, match=match):
        command_timeline_from_msg(edit_timeline(edit)(rng), NAMES)


# --- the follower contract ---


def contract_rules(max_acceleration=(4.0, 5.0, 6.0)):
    return AcceptanceRules(
        LOWER,
        UPPER,
        np.array([1.5, 2.5, 3.5]),
        start_tolerance=0.0123,
        start_velocity_tolerance=0.04,
        max_points=777,
        max_duration=12.5,
        joint_names=NAMES,
        max_acceleration=None if max_acceleration is None else np.array(max_acceleration),
    )


@pytest.mark.parametrize('max_acceleration', [(4.0, 5.0, 6.0), None], ids=['limited', 'none'])
def test_the_follower_contract_reads_back_exactly_in_the_planners_joint_order(max_acceleration):
    rules = contract_rules(max_acceleration)
    status = follower_contract_status('/bridge: follower contract', rules)
    assert status.level == DiagnosticStatus.OK and status.name == '/bridge: follower contract'
    order = [2, 0, 1]
    read = acceptance_rules_from_status(status, [NAMES[j] for j in order])
    assert read.joint_names == tuple(NAMES[j] for j in order)
    for field in ('position_lower', 'position_upper', 'max_velocity'):
        np.testing.assert_array_equal(getattr(read, field), getattr(rules, field)[order])
    if max_acceleration is None:
        assert read.max_acceleration is None
        assert not any(pair.key.startswith('max_acceleration') for pair in status.values)
    else:
        np.testing.assert_array_equal(read.max_acceleration, rules.max_acceleration[order])
    for field in ('start_tolerance', 'start_velocity_tolerance', 'max_points', 'max_duration'):
        assert getattr(read, field) == getattr(rules, field)
    assert isinstance(read.max_points, int)


def edited_contract(edit):
    """A contract status with ``edit(values)`` applied; keys it returns are appended."""
    status = follower_contract_status('/bridge: follower contract', contract_rules())
    values = {pair.key: pair.value for pair in status.values}
    extra = edit(values)
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()] + (extra or [])
    return status


def _drop(key):
    def edit(values):
        del values[key]

    return edit


def _twice(key):
    return lambda values: [KeyValue(key=key, value=values[key])]


def _set(key, value):
    return lambda values: values.update({key: value})


@pytest.mark.parametrize(
    'edit, match',
    [
        (_twice('max_points'), r"key 'max_points' is given twice"),
        (_drop('start_tolerance'), r"has no 'start_tolerance'"),
        (_drop('max_velocity.b'), r"has no 'max_velocity.b'"),
        (_set('max_duration', 'long'), r"max_duration = 'long' is not a number"),
        (_set('max_velocity.wheel', '1.0'), r"names joints \['wheel'\]"),
        (_set('max_points', '7.5'), r"max_points = 7.5 is not a whole number"),
        (_set('max_velocity.a', '-1.0'), r"max_velocity must be > 0"),
        (_set('start_tolerance', 'nan'), r"start_tolerance must be finite and > 0"),
    ],
    ids=['twice', 'scalar', 'joint', 'number', 'other-arm', 'whole', 'velocity', 'tolerance'],
)
def test_a_bad_follower_contract_is_refused_naming_key_and_value(edit, match):
    with pytest.raises(ValueError, match=match):
        acceptance_rules_from_status(edited_contract(edit), NAMES)


@pytest.mark.parametrize(
    'time_base', [FollowerTimeBase('simulated', 0.0), FollowerTimeBase('system', 1.0), None]
)
def test_the_follower_contract_carries_its_time_base(time_base):
    status = follower_contract_status('/bridge: follower contract', contract_rules(), time_base)
    assert time_base_from_status(status) == time_base


@pytest.mark.parametrize(
    'edit, match',
    [
        (_set('time_base', 'wall'), r"time_base = 'wall' is not 'simulated' or 'system'"),
        (_set('real_time_factor', '-2.0'), r"real_time_factor = -2.0 is not >= 0"),
        (_set('real_time_factor', 'fast'), r"real_time_factor = 'fast' is not a number"),
    ],
    ids=['base', 'negative', 'number'],
)
def test_a_bad_time_base_is_refused_naming_key_and_value(edit, match):
    def with_time_base(values):
        values.update({'time_base': 'simulated', 'real_time_factor': '0.0'})
        return edit(values)

    with pytest.raises(ValueError, match=match):
        time_base_from_status(edited_contract(with_time_base))
