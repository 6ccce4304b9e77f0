"""``fivebfive_sim_bridge.conversions``.

JointTrajectory -> arrays (validated), arrays -> messages.
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.core import Samples
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import command_timeline_from_msg, to_joint_trajectory_msg
from fivebfive_sim_bridge.conversions import (
    accepted_diagnostics,
    command_timeline_cdr,
    rejected_diagnostics,
    report_diagnostics,
    report_from_diagnostics,
    time_msg,
    trajectory_from_msg,
)
from fivebfive_sim_bridge.execution_report import ExecutionReport
from fivebfive_sim_bridge.sim import ArmSim
from motions import rest_to_rest
from rclpy.serialization import deserialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = list(YOUBOT.joint_names)
MAX_POINTS, MAX_DURATION = 100, 60.0


def convert(msg, max_points=MAX_POINTS, max_duration=MAX_DURATION):
    return trajectory_from_msg(msg, NAMES, max_points, max_duration)


def msg_of(times, positions, velocities=None, accelerations=None, names=NAMES):
    msg = JointTrajectory(joint_names=list(names))
    for k, t in enumerate(times):
        point = JointTrajectoryPoint(
            positions=list(positions[k]),
            time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9))),
        )
        if velocities is not None:
            point.velocities = list(velocities[k])
        if accelerations is not None:
            point.accelerations = list(accelerations[k])
        msg.points.append(point)
    return msg


def test_reorders_the_columns_into_the_simulator_order(rng):
    positions, velocities, accelerations = (rng.normal(size=(4, 5)) for _ in range(3))
    order = [4, 2, 0, 1, 3]
    msg = msg_of(
        [0.0, 0.25, 1.5, 2.0],
        positions[:, order],
        velocities[:, order],
        accelerations[:, order],
        names=[NAMES[j] for j in order],
    )
    samples = convert(msg)
    np.testing.assert_allclose(samples.times, [0.0, 0.25, 1.5, 2.0])
    np.testing.assert_array_equal(samples.positions, positions)
    np.testing.assert_array_equal(samples.velocities, velocities)
    np.testing.assert_array_equal(samples.accelerations, accelerations)


def test_missing_derivatives_are_none():
    samples = convert(msg_of([1.0], np.zeros((1, 5))))
    assert samples.velocities is None and samples.accelerations is None


def test_nanosecond_times():
    msg = msg_of([0.0], np.zeros((1, 5)))
    msg.points[0].time_from_start = Duration(sec=2, nanosec=1)
    assert convert(msg).times[0] == 2.000000001


@pytest.mark.parametrize(
    'edit, match',
    [
        (
            lambda m: setattr(m, 'joint_names', NAMES[1:] + ['gripper']),
            r"are not the configured joints \[.*\]: "
            r"missing \['arm_joint_1'\], unexpected \['gripper'\]",
        ),
        (lambda m: setattr(m, 'joint_names', NAMES[:4]), r"missing \['arm_joint_5'\]"),
        (
            lambda m: setattr(m, 'joint_names', NAMES[:4] + ['arm_joint_4']),
            r"joint_names\[4\] = 'arm_joint_4' duplicates joint_names\[3\]",
        ),
        (lambda m: setattr(m, 'points', []), r'points is empty'),
        (
            lambda m: setattr(m.points[0], 'time_from_start', Duration(sec=-1)),
            r'points\[0\].time_from_start = -1 s is negative',
        ),
        (
            lambda m: setattr(
                m.points[1], 'time_from_start', Duration(sec=1, nanosec=2_500_000_000)
            ),
            r'points\[1\].time_from_start.nanosec = 2500000000 is not below 1e9',
        ),
        (
            lambda m: setattr(m.header, 'stamp', Time(sec=1, nanosec=1_000_000_000)),
            r'header.stamp.nanosec = 1000000000 is not below 1e9',
        ),
        (
            lambda m: setattr(m.points[2], 'time_from_start', Duration(sec=0)),
            r'points\[2\].time_from_start = 0 s is not after '
            r'points\[1\].time_from_start = 1 s',
        ),
        (
            lambda m: setattr(m.points[1], 'positions', [0.0] * 6),
            r'points\[1\].positions has 6 values, expected 5',
        ),
        (
            lambda m: setattr(m.points[1], 'velocities', [0.0] * 5),
            r'points\[0\].velocities is empty but other points give 5 values: '
            r'give velocities in every point or in none',
        ),
        (
            lambda m: m.points[2].positions.__setitem__(4, float('inf')),
            r'points\[2\].positions\[4\] = inf',
        ),
        (
            lambda m: setattr(m.points[2], 'time_from_start', Duration(sec=61)),
            r'points\[2\].time_from_start = 61.0 s is beyond max_duration = 60.0 s',
        ),
        (
            lambda m: setattr(m.points[2], 'time_from_start', Duration(sec=2_000_000_000)),
            r'points\[2\].time_from_start = 2000000000.0 s is beyond max_duration',
        ),
        (
            lambda m: setattr(m, 'points', m.points * 34),
            r'points has 102 points, more than max_points = 100',
        ),
    ],
)
def test_rejects_bad_messages(edit, match):
    msg = msg_of([0.0, 1.0, 2.0], np.zeros((3, 5)))
    edit(msg)
    with pytest.raises(ValueError, match=match):
        convert(msg)


def test_time_msg_rounds_to_nanoseconds():
    assert time_msg(1.5) == Time(sec=1, nanosec=500_000_000)
    assert time_msg(2.9999999999) == Time(sec=3, nanosec=0)


@pytest.mark.parametrize(
    'outcome, level',
    [
        ('completed', DiagnosticStatus.OK),
        ('preempted', DiagnosticStatus.WARN),
        ('aborted', DiagnosticStatus.ERROR),
    ],
)
def test_report_round_trip(rng, outcome, level):
    figures = {
        name: rng.uniform(size=5)
        for name in (
            'rms_error',
            'max_error',
            'final_error',
            'peak_effort',
            'effort_squared_integral',
        )
    }
    report = ExecutionReport(
        tuple(NAMES),
        saturated_steps=np.arange(5),
        duration=4.25,
        end_time=9.0,
        outcome=outcome,
        **figures,
    )
    (status,) = report_diagnostics(time_msg(1.0), 'bridge: execution', report, 'why').status
    assert status.level == level and status.name == 'bridge: execution'
    assert status.message.endswith('why') == (outcome != 'completed')
    parsed = report_from_diagnostics(status)
    assert parsed['outcome'] == outcome and parsed['duration'] == 4.25
    assert parsed['completed'] is (outcome == 'completed')
    for name, values in figures.items():
        np.testing.assert_array_equal(parsed[name], values)
    np.testing.assert_array_equal(parsed['saturated_steps'], np.arange(5))


def test_acceptance_and_rejection_statuses():
    (accepted,) = accepted_diagnostics(time_msg(0.0), 'b: trajectory', 201, 2.0).status
    assert accepted.level == DiagnosticStatus.OK and '201 points' in accepted.message
    (rejected,) = rejected_diagnostics(time_msg(0.0), 'b: trajectory', 'points is empty').status
    assert (
        rejected.level == DiagnosticStatus.ERROR
        and rejected.message == 'rejected: points is empty'
    )
    assert [(kv.key, kv.value) for kv in rejected.values] == [('reason', 'points is empty')]


def test_the_planners_trajectory_message_round_trips(rng):
    times = np.array([0.0, 0.01, 1.5, 2.000000001])
    positions, velocities, accelerations = (rng.normal(size=(4, 5)) for _ in range(3))
    msg = to_joint_trajectory_msg(
        (0, 0), '', NAMES, Samples(times, positions, velocities, accelerations)
    )
    assert msg.points[3].time_from_start == Duration(sec=2, nanosec=1)
    samples = convert(msg)
    np.testing.assert_allclose(samples.times, times, atol=1e-12)
    for got, expected in zip(samples[1:], (positions, velocities, accelerations)):
        np.testing.assert_array_equal(got, expected)


def test_limits_are_inclusive():
    msg = msg_of([0.0, 1.0, 60.0], np.zeros((3, 5)))
    assert convert(msg, max_points=3, max_duration=60.0).times[-1] == 60.0


def test_the_command_timeline_message_reads_back_as_the_simulators_command():
    """Sim timeline -> CDR -> message -> the planner's reader: the same command, stamp exact."""
    with ArmSim() as sim:
        times, *states = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.2, 2.0)
        sim.follow(times, *states)
        sim.run(0.7)
        sim.follow(
            *rest_to_rest(YOUBOT.candle_positions + 0.2, YOUBOT.candle_positions, 1.5),
            start_time=2.5,
        )
        samples = sim.command_timeline()
        stamp = time_msg(1_700_000_000.123456789)
        msg = deserialize_message(
            command_timeline_cdr((stamp.sec, stamp.nanosec), NAMES, samples), JointTrajectory
        )
        timeline = command_timeline_from_msg(msg, NAMES)
        assert timeline.stamp == (stamp.sec, stamp.nanosec) and msg.header.frame_id == ''
        assert list(msg.joint_names) == NAMES and len(msg.points) == len(samples.times)
        t = np.arange(0.0, 3.5, sim.time_step)
        commanded = []
        for _ in t:
            commanded.append(sim.commanded_state())
            sim.step()
        for nu, tolerance in enumerate((1e-9, 1e-7, 1e-5)):
            np.testing.assert_allclose(
                timeline.trajectory(t, nu), [state[nu] for state in commanded], atol=tolerance
            )
