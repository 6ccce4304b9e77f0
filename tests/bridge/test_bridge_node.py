"""The simulation bridge node over DDS.

In-process tests (own Context each, spin_once until a deadline), the planner + bridge + client
chain in one process, and both console scripts as separate processes.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import ros_helpers
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.client.waypoints_yaml import default_waypoints_path, load_waypoints
from fivebfive_planner.core import plan_5b5
from fivebfive_planner.core.kinematics import YOUBOT, youbot_forward_kinematics
from fivebfive_planner.node.conversions import command_timeline_from_msg, seconds
from fivebfive_planner.ros.qos import COMMAND_QOS, COMMANDED_TRAJECTORY_QOS, STATE_CLIENT_QOS
from fivebfive_planner.ros.spinning import SpinThread, spin_for
from fivebfive_sim_bridge.arrangements import ARRANGEMENTS, Spinning
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import report_from_diagnostics, time_msg
from geometry_msgs.msg import PointStamped
from motions import rest_to_rest
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = list(YOUBOT.joint_names)
TAUGHT = load_waypoints(default_waypoints_path())
HOME = TAUGHT.positions[0]
ABOVE_PICK, PICK = TAUGHT.positions[1], TAUGHT.positions[2]
LIMITS = YOUBOT.limits
RMS_GOAL, FINAL_GOAL = 0.005, 0.002
DEADLINE = 20.0  # s of wall time to wait for any expected message


def spin_until(executor, predicate, timeout=DEADLINE):
    ros_helpers.spin_until(executor, predicate, timeout, step=0.01)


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
    """A bridge node and a client node on one executor, the client subscribed to everything."""

    def __init__(self, context, overrides=None, extra_nodes=()):
        overrides = {'real_time_factor': 0.0, **(overrides or {})}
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


@pytest.fixture
def harness_factory(ros_context, closing):
    return lambda **kwargs: closing(Harness(ros_context, **kwargs))


def test_publishes_the_idle_state(harness_factory):
    harness = harness_factory()
    spin_until(harness.executor, lambda: len(harness.states) > 20)
    state, tool = harness.states[-1], harness.tools[-1]
    assert list(state.name) == NAMES
    np.testing.assert_allclose(state.position, YOUBOT.candle_positions, atol=1e-4)
    assert len(state.velocity) == len(state.effort) == 5
    assert tool.header.frame_id == 'arm_base'
    np.testing.assert_allclose(
        [tool.point.x, tool.point.y, tool.point.z],
        youbot_forward_kinematics(YOUBOT.candle_positions).positions,
        atol=1e-4,
    )
    assert not harness.clocks


def test_executes_a_trajectory_with_its_joints_in_any_order(harness_factory):
    harness = harness_factory(overrides={'initial_positions': HOME.tolist()})
    shuffled = ['arm_joint_3', 'arm_joint_5', 'arm_joint_1', 'arm_joint_4', 'arm_joint_2']
    accepted = harness.send(default_plan_msg(names=shuffled))
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    (status,) = harness.wait_for_reports(1)
    assert status.level == DiagnosticStatus.OK, status.message
    report = report_from_diagnostics(status)
    assert report['completed']
    assert report['duration'] == pytest.approx(TAUGHT.times[-1], abs=0.01)
    assert np.all(report['rms_error'] <= RMS_GOAL) and np.all(report['final_error'] <= FINAL_GOAL)
    # Within the effort limits: the clamp never acted (the applied peak_effort <= max_effort could
    # not fail, it is clamped).
    assert np.all(report['saturated_steps'] == 0)
    assert np.all(report['peak_effort'][1:4] > 0.5)
    final = harness.wait_for_state_after(status_stamp(harness, status))
    np.testing.assert_allclose(final.position, TAUGHT.positions[-1], atol=FINAL_GOAL)
    assert np.any(np.abs(final.effort) > 0.1)


def test_preemption_by_a_continuous_trajectory(harness_factory):
    harness = harness_factory(overrides={'initial_positions': HOME.tolist()})
    assert (
        harness.send(trajectory_msg(*move_then_hold(HOME, ABOVE_PICK))).level
        == DiagnosticStatus.OK
    )
    harness.wait_until_at(ABOVE_PICK)
    # The first trajectory now holds still at ABOVE_PICK: a trajectory from there is continuous.
    accepted = harness.send(trajectory_msg(*rest_to_rest(ABOVE_PICK, PICK, 2.0)))
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    preempted, finished = harness.wait_for_reports(2)
    assert (
        preempted.level == DiagnosticStatus.WARN
        and not report_from_diagnostics(preempted)['completed']
    )
    assert finished.level == DiagnosticStatus.OK and report_from_diagnostics(finished)['completed']
    assert np.all(report_from_diagnostics(finished)['rms_error'] <= RMS_GOAL)
    harness.wait_until_at(PICK)


def test_rejects_a_jumping_trajectory_and_carries_on(harness_factory):
    harness = harness_factory(overrides={'initial_positions': HOME.tolist()})
    harness.send(trajectory_msg(*move_then_hold(HOME, ABOVE_PICK)))
    harness.wait_until_at(ABOVE_PICK)
    jump = harness.send(trajectory_msg(*rest_to_rest(ABOVE_PICK + [0, 0.2, 0, 0, 0], PICK, 2.0)))
    assert jump.level == DiagnosticStatus.ERROR
    assert (
        "first point's position of arm_joint_2 is +0.2000 rad away from the commanded state"
        in jump.message
    )
    # Nothing was preempted: the first trajectory still holds the arm.
    spin_until(harness.executor, lambda: len(harness.states) > 50)
    assert not harness.statuses('execution')
    np.testing.assert_allclose(harness.positions(), ABOVE_PICK, atol=1e-3)


def test_rejects_a_jump_to_a_later_first_point(harness_factory):
    harness = harness_factory()
    target = YOUBOT.candle_positions + [0, 0.08, 0, 0, 0]
    status = harness.send(trajectory_msg([0.1, 0.2], np.stack([target, target])))
    assert status.level == DiagnosticStatus.ERROR
    assert "first point's position of arm_joint_2 is +0.0800 rad away" in status.message
    spin_until(harness.executor, lambda: len(harness.states) > 30)
    assert not harness.statuses('execution')
    np.testing.assert_allclose(harness.positions(), YOUBOT.candle_positions, atol=1e-4)


def test_rejects_a_trajectory_beyond_the_limits(harness_factory):
    harness = harness_factory()
    beyond = YOUBOT.candle_positions + [0, 0, 0, 0, 0]
    beyond[3] = YOUBOT.position_upper[3] + 0.05
    status = harness.send(trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, beyond, 4.0)))
    assert status.level == DiagnosticStatus.ERROR
    assert (
        'position of arm_joint_4 reaches' in status.message
        and 'outside its limits' in status.message
    )
    too_fast = harness.send(
        trajectory_msg(
            *rest_to_rest(
                YOUBOT.candle_positions, YOUBOT.candle_positions + [1.0, 0, 0, 0, 0], 0.5
            )
        )
    )
    assert (
        too_fast.level == DiagnosticStatus.ERROR
        and 'velocity of arm_joint_1 reaches' in too_fast.message
    )


def bad_messages():
    good = trajectory_msg(
        *rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 2.0)
    )
    cases = []

    def case(reason, edit):
        msg = JointTrajectory(
            joint_names=list(good.joint_names),
            points=[
                JointTrajectoryPoint(
                    positions=list(p.positions),
                    velocities=list(p.velocities),
                    accelerations=list(p.accelerations),
                    time_from_start=p.time_from_start,
                )
                for p in good.points
            ],
        )
        edit(msg)
        cases.append(pytest.param(msg, reason, id=reason.split()[0]))

    case(
        "are not the configured joints",
        lambda m: setattr(m, 'joint_names', NAMES[:4] + ['gripper']),
    )
    case(
        "joint_names[4] = 'arm_joint_1' duplicates joint_names[0]",
        lambda m: setattr(m, 'joint_names', NAMES[:4] + ['arm_joint_1']),
    )
    case('points is empty', lambda m: setattr(m, 'points', []))
    case(
        'points[3].positions has 4 values, expected 5',
        lambda m: setattr(m.points[3], 'positions', [0.0] * 4),
    )
    case(
        'points[7].velocities[2] = nan',
        lambda m: m.points[7].velocities.__setitem__(2, float('nan')),
    )
    case(
        'points[5].time_from_start = 0.04 s is not after points[4].time_from_start = 0.04 s',
        lambda m: setattr(m.points[5], 'time_from_start', m.points[4].time_from_start),
    )
    # The reviewer's crash: a limit check on the control grid allocated 15 TiB for this one.
    case(
        'points[200].time_from_start = 2000000000.0 s is beyond max_duration = 3600.0 s',
        lambda m: setattr(m.points[-1], 'time_from_start', Duration(sec=2_000_000_000)),
    )
    case(
        'points has 100001 points, more than max_points = 100000',
        lambda m: setattr(m, 'points', m.points * 497 + m.points[:104]),
    )
    return cases


@pytest.mark.parametrize('msg, reason', bad_messages())
def test_bad_messages_never_stop_the_node(harness_factory, msg, reason):
    harness = harness_factory()
    status = harness.send(msg)
    assert status.level == DiagnosticStatus.ERROR and reason in status.message, status.message
    ok = harness.send(
        trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0))
    )
    assert ok.level == DiagnosticStatus.OK, ok.message
    harness.wait_for_reports(1)


def test_the_reviewers_crash_message_leaves_the_node_serving(harness_factory):
    """A last time_from_start of 2e9 s.

    Rejected with the rule, then the next good trajectory runs.
    """
    harness = harness_factory()
    crash = JointTrajectory(
        joint_names=NAMES,
        points=[
            JointTrajectoryPoint(
                positions=YOUBOT.candle_positions.tolist(), time_from_start=Duration(sec=sec)
            )
            for sec in (0, 2_000_000_000)
        ],
    )
    status = harness.send(crash)
    assert status.level == DiagnosticStatus.ERROR
    assert (
        'points[1].time_from_start = 2000000000.0 s is beyond max_duration = 3600.0 s'
        in status.message
    )
    # Raised limits: the same message passes the conversion, and the limit check costs 2 points,
    # not 2e12 control steps.
    harness.node.set_parameters([Parameter('max_duration', value=1e6)])
    crash.points[1].time_from_start = Duration(sec=900_000)
    assert harness.send(crash).level == DiagnosticStatus.OK
    good = harness.send(
        trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0))
    )
    assert good.level == DiagnosticStatus.OK, good.message
    preempted, finished = harness.wait_for_reports(2)
    assert (
        not report_from_diagnostics(preempted)['completed']
        and report_from_diagnostics(finished)['completed']
    )


def test_max_points_is_a_parameter(harness_factory):
    harness = harness_factory(overrides={'max_points': 50})
    status = harness.send(
        trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0))
    )
    assert status.level == DiagnosticStatus.ERROR
    assert 'points has 101 points, more than max_points = 50' in status.message


def stamped(msg, seconds_):
    msg.header.stamp = time_msg(seconds_)
    return msg


def test_a_future_stamp_starts_the_trajectory_at_its_stamp(harness_factory):
    # Paced (4 simulated s per s), so the 2 s lead is not over before the message arrives.
    harness = harness_factory(overrides={'publish_clock': True, 'real_time_factor': 4.0})
    spin_until(harness.executor, lambda: seconds(harness.states[-1].header.stamp) >= 0.5)
    start = seconds(harness.states[-1].header.stamp) + 2.0
    goal = YOUBOT.candle_positions + [0.3, 0, 0, 0, 0]
    accepted = harness.send(
        stamped(trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, goal, 1.0)), start)
    )
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    (status,) = harness.wait_for_reports(1)
    report = report_from_diagnostics(status)
    assert report['completed'] and report['duration'] == pytest.approx(1.0, abs=0.011)
    # The report is stamped when the trajectory ended: one second after its stamp, in simulated
    # time.
    assert seconds(status_stamp(harness, status)) == pytest.approx(start + 1.0, abs=0.011)
    stamps = np.array([seconds(state.header.stamp) for state in harness.states])
    positions = np.array([state.position for state in harness.states])
    offsets = np.abs(positions - YOUBOT.candle_positions).max(axis=1)
    # Held until the stamp (states were published while waiting), then on the way 0.2 s later.
    assert np.count_nonzero(stamps < start - 1.0) > 50
    assert np.all(offsets[stamps <= start] < 1e-4)
    assert np.all(offsets[stamps >= start + 0.2] > 2e-3)
    harness.wait_until_at(goal)


def status_stamp(harness, status):
    return next(array.header.stamp for array in harness.diagnostics if status in array.status)


def test_stale_and_far_stamps_are_rejected_and_the_node_keeps_serving(harness_factory):
    harness = harness_factory(overrides={'publish_clock': True})
    spin_until(harness.executor, lambda: seconds(harness.states[-1].header.stamp) >= 3.0)
    # Real time from here on: the simulated now moves little while a message travels.
    harness.node.set_parameters([Parameter('real_time_factor', value=1.0)])
    harness.wait_for_state_after(time_msg(harness.node.sim.time + 0.02))
    now = seconds(harness.states[-1].header.stamp)
    move = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0)
    over = harness.send(stamped(trajectory_msg(*move), 1.0))
    assert over.level == DiagnosticStatus.ERROR
    assert "header.stamp = 1.000000000 s plus the trajectory's 1 s is before now (" in over.message
    assert 'the whole trajectory is over' in over.message
    late = harness.send(stamped(trajectory_msg(*move), now - 0.5))
    assert late.level == DiagnosticStatus.ERROR
    assert f"header.stamp = {now - 0.5:.9f} s is " in late.message
    assert 'more than one state period (0.01 s): starting in the middle' in late.message
    far = harness.send(stamped(trajectory_msg(*move), now + 4000.0))
    assert far.level == DiagnosticStatus.ERROR and 'beyond max_duration = 3600 s' in far.message
    assert not harness.statuses('execution')
    # A zero stamp starts on receipt, as before.
    ok = harness.send(trajectory_msg(*move))
    assert ok.level == DiagnosticStatus.OK, ok.message
    (report,) = harness.wait_for_reports(1)
    assert report_from_diagnostics(report)['completed']


def test_in_real_time_mode_stamps_are_on_the_node_clock(harness_factory):
    harness = harness_factory(overrides={'real_time_factor': 2.0})
    move = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0)
    now = harness.client.get_clock().now().nanoseconds * 1e-9
    over = harness.send(stamped(trajectory_msg(*move), now - 10.0))
    assert over.level == DiagnosticStatus.ERROR and 'the whole trajectory is over' in over.message
    start = harness.client.get_clock().now().nanoseconds * 1e-9 + 0.5
    accepted = harness.send(stamped(trajectory_msg(*move), start))
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    (report,) = harness.wait_for_reports(1)
    assert report_from_diagnostics(report)['completed']
    waiting = [state for state in harness.states if seconds(state.header.stamp) <= start]
    offsets = np.abs(np.array([state.position for state in waiting]) - YOUBOT.candle_positions)
    assert np.all(offsets < 1e-4)


def test_a_stamp_in_fast_mode_without_sim_time_is_rejected(harness_factory):
    harness = harness_factory()
    move = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0)
    now = harness.client.get_clock().now().nanoseconds * 1e-9
    status = harness.send(stamped(trajectory_msg(*move), now + 1.0))
    assert status.level == DiagnosticStatus.ERROR
    assert 'in fast mode (real_time_factor 0) without publish_clock' in status.message
    assert harness.send(trajectory_msg(*move)).level == DiagnosticStatus.OK
    harness.wait_for_reports(1)


def test_an_unexpected_error_is_reported_and_the_node_keeps_serving(harness_factory, monkeypatch):
    harness = harness_factory()
    sim = harness.node.sim
    real_call = sim.call

    def failing_once(name, *args, **kwargs):
        if name != 'follow':
            return real_call(name, *args, **kwargs)
        monkeypatch.setattr(sim, 'call', real_call)
        raise MemoryError("simulated allocation failure")

    monkeypatch.setattr(sim, 'call', failing_once)
    good = trajectory_msg(
        *rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0)
    )
    status = harness.send(good)
    assert status.level == DiagnosticStatus.ERROR
    assert status.message == 'rejected: internal error: MemoryError: simulated allocation failure'
    assert harness.send(good).level == DiagnosticStatus.OK
    (report,) = harness.wait_for_reports(1)
    assert report_from_diagnostics(report)['completed']


def test_commanded_trajectory_is_the_command_in_the_stamp_time_base(harness_factory):
    # Paced: the accepted timeline reaches the client before the next one replaces it (keep last
    # 1 at the bridge: only the newest matters).
    harness = harness_factory(overrides={'publish_clock': True, 'real_time_factor': 2.0})
    # Subscribed after the start: transient local delivers the start-up hold all the same.
    timelines = []
    every_timeline = QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    harness.client.create_subscription(
        JointTrajectory, 'commanded_trajectory', timelines.append, every_timeline
    )
    spin_until(harness.executor, lambda: timelines)
    (hold,) = timelines
    assert len(hold.points) == 1 and list(hold.joint_names) == NAMES
    np.testing.assert_allclose(hold.points[0].positions, YOUBOT.candle_positions)
    assert seconds(hold.header.stamp) == 0.0  # simulated time of the start
    goal = YOUBOT.candle_positions + [0.3, -0.2, 0.2, 0.1, 0.4]
    harness.send(trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, goal, 1.5)))
    spin_until(harness.executor, lambda: len(timelines) >= 2)
    moving = command_timeline_from_msg(timelines[1], NAMES)
    (report,) = harness.wait_for_reports(1)
    spin_until(harness.executor, lambda: len(timelines) >= 3)
    # Every measured state is where the timeline says the command was, within tracking error.
    during = [
        state
        for state in harness.states
        if 0 <= moving.seconds_after_stamp(state.header.stamp) <= 1.6
    ]
    assert len(during) > 150
    commanded = np.array([moving.state_at(state.header.stamp).positions for state in during])
    measured = np.array([state.position for state in during])
    assert np.abs(commanded - measured).max() < 1e-4
    assert np.ptp(commanded, axis=0).max() > 0.3
    # Finished: holding at the goal, from the report's stamp.
    rest = command_timeline_from_msg(timelines[2], NAMES)
    assert len(timelines[2].points) == 1
    np.testing.assert_allclose(rest.trajectory(0.0), goal, atol=1e-9)
    assert timelines[2].header.stamp == status_stamp(harness, report)


def test_idle_arm_holds_against_gravity_with_sim_time(harness_factory):
    leaning = [0.0, 0.2, -0.08, 1.3, 0.0]  # near the worst gravity load of joint 2
    harness = harness_factory(overrides={'initial_positions': leaning, 'publish_clock': True})
    spin_until(
        harness.executor, lambda: harness.clocks and seconds(harness.clocks[-1].clock) >= 10.0
    )
    spin_until(harness.executor, lambda: seconds(harness.states[-1].header.stamp) >= 10.0)
    drift = np.abs(harness.positions() - leaning)
    assert np.all(drift < 1e-3), drift
    assert abs(harness.states[-1].effort[1]) > 5.0
    # Stamps are simulated time, one state every 10 ms of it.
    stamps = np.array([seconds(s.header.stamp) for s in harness.states])
    np.testing.assert_allclose(np.diff(stamps[1:]), 0.01, atol=1e-9)


def test_tool_position_is_the_kinematics_of_the_joint_states(harness_factory):
    harness = harness_factory(
        overrides={'initial_positions': HOME.tolist(), 'publish_clock': True}
    )
    harness.send(default_plan_msg())
    (report,) = harness.wait_for_reports(1)
    ended = seconds(status_stamp(harness, report))
    spin_until(harness.executor, lambda: seconds(harness.tools[-1].header.stamp) >= ended)
    tools = {seconds(t.header.stamp): [t.point.x, t.point.y, t.point.z] for t in harness.tools}
    pairs = [
        (s.position, tools[seconds(s.header.stamp)])
        for s in harness.states
        if seconds(s.header.stamp) in tools
    ]
    assert len(pairs) > 100
    positions, tool_points = (np.array(column) for column in zip(*pairs))
    assert np.ptp(tool_points, axis=0).max() > 0.05  # the arm really moved
    np.testing.assert_allclose(
        tool_points, youbot_forward_kinematics(positions).positions, atol=1e-4
    )


def test_parameters_are_validated(harness_factory):
    node = harness_factory().node
    results = node.set_parameters([Parameter('real_time_factor', value=-1.0)])
    assert not results[0].successful
    (result,) = node.set_parameters([Parameter('start_tolerance', value=0.0)])
    assert not result.successful
    (result,) = node.set_parameters([Parameter('time_step', value=0.002)])
    assert not result.successful and 'read-only' in result.reason
    (result,) = node.set_parameters([Parameter('start_tolerance', value=0.1)])
    assert (
        result.successful
        and node.settings.start_tolerance == 0.1
        and node.sim.start_tolerance == 0.1
    )
    (result,) = node.set_parameters([Parameter('real_time_factor', value=1.0)])
    assert result.successful and node.settings.real_time_factor == 1.0
    for name, value in (('max_points', 0), ('max_duration', 0.0), ('max_duration', float('nan'))):
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful, (name, value)
    results = node.set_parameters(
        [Parameter('max_points', value=500), Parameter('max_duration', value=60.0)]
    )
    assert all(result.successful for result in results)
    assert (node.settings.max_points, node.settings.max_duration) == (500, 60.0)


def test_real_time_mode_keeps_publishing(harness_factory):
    harness = harness_factory(overrides={'real_time_factor': 1.0})
    seen = len(harness.states)
    spin_until(harness.executor, lambda: len(harness.states) > seen + 10)
    assert harness.node.sim.time > 0.1
    assert harness.node.achieved_real_time_factor > 0


@pytest.mark.parametrize(
    'overrides, match',
    [
        ({'state_rate': 1000.0, 'time_step': 0.01}, 'state_rate'),
        (
            {'initial_positions': [0.0, -1.0, 0.0, 0.0, 0.0]},
            r'initial_positions\[1\] = -1.0 rad is outside',
        ),
        ({'initial_positions': [0.0, 1.0]}, 'needs 5 values, got 2'),
        ({'urdf_path': '/nonexistent.urdf'}, 'is not a file'),
    ],
)
def test_invalid_overrides_are_refused(ros_context, overrides, match):
    with pytest.raises(InvalidParameterValueException, match=match):
        SimBridgeNode(
            context=ros_context,
            parameter_overrides=[
                Parameter(name, value=value) for name, value in overrides.items()
            ],
        )


def test_out_of_range_override_is_refused(ros_context):
    with pytest.raises(ParameterException):
        SimBridgeNode(context=ros_context, parameter_overrides=[Parameter('time_step', value=1.0)])


def waypoints_msg():
    return trajectory_msg(TAUGHT.times, TAUGHT.positions)


def request_until_the_bridge_hears(executor, waypoints, bridge_statuses, attempts=5):
    """Publish the waypoints until the bridge reports on the planned trajectory.

    The client sees the planner's and the bridge's endpoints, but not whether the planner's
    ``planned_trajectory`` publisher has matched the bridge yet (volatile: a trajectory published
    before that is lost), so an unheard request is repeated.
    """
    for _ in range(attempts):
        waypoints.publish(waypoints_msg())
        try:
            spin_until(executor, bridge_statuses, timeout=5.0)
            return
        except ros_helpers.WaitTimeout:
            continue
    raise AssertionError(f"the bridge heard no planned trajectory after {attempts} requests")


def test_planner_bridge_and_client_in_one_process(ros_context, harness_factory):
    from fivebfive_planner.node.planner_node import PlannerNode

    planner = PlannerNode(context=ros_context)
    harness = harness_factory(
        overrides={'initial_positions': HOME.tolist()}, extra_nodes=(planner,)
    )
    waypoints = harness.client.create_publisher(JointTrajectory, 'waypoints', COMMAND_QOS)
    spin_until(harness.executor, lambda: waypoints.get_subscription_count())
    request_until_the_bridge_hears(
        harness.executor, waypoints, lambda: harness.statuses('trajectory')
    )
    (status,) = harness.wait_for_reports(1)
    report = report_from_diagnostics(status)
    assert report['completed'] and np.all(report['rms_error'] <= RMS_GOAL)
    assert np.all(report['final_error'] <= FINAL_GOAL)
    assert report['duration'] == pytest.approx(TAUGHT.times[-1], abs=0.02)
    final = harness.wait_for_state_after(status_stamp(harness, status))
    np.testing.assert_allclose(final.position, TAUGHT.positions[-1], atol=FINAL_GOAL)
    assert np.all(np.abs(report['peak_effort'][1:4]) > 0.5)


@pytest.mark.slow
def test_planner_and_bridge_as_separate_processes(ros_context):
    """Both console scripts as subprocesses on this test's domain; this process is the client."""
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_context.get_domain_id())}
    home = '[' + ', '.join(repr(float(v)) for v in HOME) + ']'
    processes = [
        subprocess.Popen(
            [str(bin_dir / 'planner_node')],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        ),
        subprocess.Popen(
            [
                str(bin_dir / 'bridge_node'),
                '--ros-args',
                '-p',
                'real_time_factor:=0.0',
                '-p',
                f'initial_positions:={home}',
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        ),
    ]
    client = rclpy.create_node('two_process_client', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(client)
    states, diagnostics = [], []
    client.create_subscription(JointState, 'joint_states', states.append, COMMAND_QOS)
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    waypoints = client.create_publisher(JointTrajectory, 'waypoints', COMMAND_QOS)

    def statuses(task):
        return [
            s for a in diagnostics for s in a.status if s.name == f'/fivebfive_sim_bridge: {task}'
        ]

    def reports():
        return statuses('execution')

    try:

        def connected():
            assert all(p.poll() is None for p in processes), "a node exited"
            return (
                waypoints.get_subscription_count()
                and states
                and client.count_subscribers('planned_trajectory')
            )

        spin_until(executor, connected, timeout=30.0)
        request_until_the_bridge_hears(executor, waypoints, lambda: statuses('trajectory'))
        spin_until(executor, reports, timeout=60.0)
        spin_until(
            executor,
            lambda: np.allclose(states[-1].position, TAUGHT.positions[-1], atol=FINAL_GOAL),
        )
    except (AssertionError, ros_helpers.WaitTimeout) as error:
        outputs = []
        for process in processes:
            process.kill()
            outputs.append(process.communicate()[0])
        raise AssertionError(f"{error}; the nodes printed:\n" + '\n'.join(outputs)) from None
    finally:
        executor.shutdown()
        client.destroy_node()
    for process in processes:
        process.send_signal(signal.SIGINT)
    outputs = [process.communicate(timeout=15)[0] for process in processes]
    assert [p.returncode for p in processes] == [0, 0], outputs
    assert 'ready:' in outputs[1] and 'trajectory completed' in outputs[1]
    report = report_from_diagnostics(reports()[0])
    assert report['completed'] and np.all(report['rms_error'] <= RMS_GOAL)


# --- any executor arrangement ---


@pytest.mark.parametrize('arrangement', list(ARRANGEMENTS))
def test_a_full_plan_runs_in_every_executor_arrangement(ros_context, closing, arrangement):
    """Planner, bridge (fast mode) and client in one executor of either kind, or one each.

    No timing is asserted (``make bench`` measures the speed): the plan completes, tracks, ends
    at the last waypoint, and the client gets every state of the motion.
    """
    from fivebfive_planner.node.planner_node import PlannerNode

    # Real time while idle, fast for the plan: the client's backlog is the plan's states.
    bridge = closing(
        NodeCloser(
            SimBridgeNode(
                context=ros_context,
                parameter_overrides=[
                    Parameter('publish_clock', value=True),
                    Parameter('initial_positions', value=HOME.tolist()),
                ],
            )
        )
    ).node
    planner = closing(NodeCloser(PlannerNode(context=ros_context))).node
    client = closing(NodeCloser(rclpy.create_node('arrangement_client', context=ros_context))).node
    stamps, diagnostics, timelines = [], [], []
    client.create_subscription(
        JointState,
        'joint_states',
        lambda m: stamps.append(seconds(m.header.stamp)),
        STATE_CLIENT_QOS,
    )
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    client.create_subscription(
        JointTrajectory, 'commanded_trajectory', timelines.append, COMMANDED_TRAJECTORY_QOS
    )
    waypoints = client.create_publisher(JointTrajectory, 'waypoints', COMMAND_QOS)
    spinning = closing(Spinning(ros_context, arrangement, [bridge, planner, client]))

    def statuses(task):
        return [
            s
            for a in list(diagnostics)
            for s in a.status
            if s.name == f'{bridge.get_fully_qualified_name()}: {task}'
        ]

    spinning.wait_until(lambda: waypoints.get_subscription_count() and stamps, DEADLINE)
    bridge.set_parameters([Parameter('real_time_factor', value=0.0)])
    for _ in range(5):  # until the planner's publisher has matched the bridge (volatile)
        waypoints.publish(waypoints_msg())
        try:
            spinning.wait_until(lambda: statuses('trajectory'), 5.0)
            break
        except ros_helpers.WaitTimeout:
            continue
    (accepted,) = statuses('trajectory')
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    spinning.wait_until(lambda: statuses('execution'), 120.0, what="the execution report")
    bridge.set_parameters([Parameter('real_time_factor', value=1.0)])
    (status,) = statuses('execution')
    report = report_from_diagnostics(status)
    assert report['completed'] and np.all(report['rms_error'] <= RMS_GOAL)
    assert np.all(report['final_error'] <= FINAL_GOAL)
    assert report['duration'] == pytest.approx(TAUGHT.times[-1], abs=0.02)
    # Holding at the last waypoint afterwards, says the command timeline.
    spinning.wait_until(
        lambda: timelines and len(timelines[-1].points) == 1, DEADLINE, what="the final hold"
    )
    np.testing.assert_allclose(timelines[-1].points[0].positions, TAUGHT.positions[-1], atol=1e-9)
    # Every state of the motion reaches the keep-all client, whatever the executors.
    start = seconds(next(a.header.stamp for a in diagnostics if accepted in a.status))
    end = seconds(next(a.header.stamp for a in diagnostics if status in a.status))
    # No speed asserted: rclpy's MultiThreadedExecutor takes a backlog of states slowly (72 s
    # for these 2 000 on a quiet 2-CPU machine with 2 threads, over 120 s under load; 1.5 s in a
    # SingleThreadedExecutor, docs/bridge.md), so the wait is long.
    spinning.wait_until(lambda: stamps[-1] >= end, 600.0, what="the motion's last state")
    received = np.array(stamps[:])
    during = received[(received >= start) & (received <= end + 1e-9)]
    np.testing.assert_allclose(np.diff(during), 0.01, atol=1e-9)
    assert len(during) == round((end - start) / 0.01) + 1


class NodeCloser:
    """A node destroyed with ``close()`` (for the ``closing`` fixture)."""

    def __init__(self, node):
        self.node = node

    def close(self):
        self.node.destroy_node()


# --- faults ---


def bridge_process(domain_id, *parameters):
    return subprocess.Popen(
        [str(Path(sys.executable).parent / 'bridge_node'), '--ros-args']
        + [arg for parameter in parameters for arg in ('-p', parameter)],
        env={**os.environ, 'ROS_DOMAIN_ID': str(domain_id)},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


@pytest.mark.slow
@pytest.mark.parametrize('stop', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
def test_a_stopped_bridge_reports_the_motion_it_aborts_and_a_restarted_one_where_it_starts(
    ros_context, stop
):
    """The console script stopped mid-motion: an aborted report arrives, then it exits 0."""
    home = '[' + ', '.join(repr(float(v)) for v in HOME) + ']'
    process = bridge_process(ros_context.get_domain_id(), f'initial_positions:={home}')
    client = rclpy.create_node('fault_client', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(client)
    diagnostics = []
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    publisher = client.create_publisher(JointTrajectory, 'planned_trajectory', COMMAND_QOS)

    def statuses(task):
        return [
            s for a in diagnostics for s in a.status if s.name == f'/fivebfive_sim_bridge: {task}'
        ]

    def alive():
        assert process.poll() is None, f"the bridge exited: {process.communicate()[0]}"

    def spin_until_checked(predicate, timeout=30.0):
        ros_helpers.spin_until(executor, predicate, timeout, check=alive)

    outputs = []
    try:
        spin_until_checked(lambda: publisher.get_subscription_count() and statuses('start'))
        # Real time: 4 s of motion, stopped after about 1 s.
        publisher.publish(trajectory_msg(*move_then_hold(HOME, ABOVE_PICK, move=4.0, hold=1.0)))
        spin_until_checked(lambda: statuses('trajectory'))
        assert statuses('trajectory')[0].level == DiagnosticStatus.OK
        spin_for(executor, 1.0)
        process.send_signal(stop)
        ros_helpers.spin_until(executor, lambda: statuses('execution'), 15.0)
        outputs.append(process.communicate(timeout=15)[0])
    finally:
        if process.poll() is None:
            process.kill()
            outputs.append(process.communicate()[0])
    assert process.returncode == 0, outputs
    (aborted,) = statuses('execution')
    assert aborted.level == DiagnosticStatus.ERROR
    assert 'aborted after' in aborted.message and 'the bridge is stopping' in aborted.message
    report = report_from_diagnostics(aborted)
    assert report['outcome'] == 'aborted' and not report['completed']
    assert 0.5 < report['duration'] < 4.0
    assert np.all(report['rms_error'] > 0) and np.all(report['rms_error'] < RMS_GOAL)
    assert 'trajectory aborted after' in outputs[0]
    # Restarted: it says where it starts, on the log and on /diagnostics.
    restarted = bridge_process(ros_context.get_domain_id(), 'initial_positions:=' + home)
    try:
        ros_helpers.spin_until(executor, lambda: len(statuses('start')) == 2, 30.0)
    finally:
        restarted.send_signal(signal.SIGTERM)
        output = restarted.communicate(timeout=15)[0]
        executor.shutdown()
        client.destroy_node()
    start = statuses('start')[1]
    assert start.level == DiagnosticStatus.OK and 'started at rest at' in start.message
    positions = {item.key: float(item.value) for item in start.values}
    np.testing.assert_allclose([positions[f'position.{name}'] for name in NAMES], HOME, atol=1e-12)
    assert 'started at rest at' in output and restarted.returncode == 0


def test_a_dead_simulator_is_reported_and_every_trajectory_then_rejected(harness_factory):
    harness = harness_factory()
    harness.node.sim._process.kill()  # the worker process dies (out of memory, killed, ...)
    spin_until(harness.executor, lambda: harness.statuses('simulation'))
    (stopped,) = harness.statuses('simulation')
    assert stopped.level == DiagnosticStatus.ERROR
    assert 'simulation stopped: the simulator worker is gone' in stopped.message
    status = harness.send(
        trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0))
    )
    assert status.level == DiagnosticStatus.ERROR
    assert 'internal error: the simulator worker is closed' in status.message


@pytest.mark.slow
@pytest.mark.parametrize('per_state', [0.001, 0.005])
def test_a_slow_reader_in_another_process_holds_the_fast_bridge_back_and_loses_no_state(
    ros_context, per_state
):
    """Fast mode, a keep-all reader taking 1 or 5 ms per state: the bridge waits, none is lost.

    The bridge (the console script) runs thousands of states per second and its writers keep the
    last 10 000; unless it waits for this reader's acknowledgements (which come only when a writer
    heartbeat asks), it runs ever further ahead and the reader loses the states the writer dropped.
    A best-effort probe in its own executor sees how far the bridge is. At 5 ms (fewer than 200
    states/s with the executor's own cost) a full reader history takes longer than 0.5 s to
    acknowledge 200 states: the bridge must wait for it, not count it as stuck.
    """
    process = bridge_process(
        ros_context.get_domain_id(), 'real_time_factor:=0.0', 'publish_clock:=true'
    )
    reader = rclpy.create_node('slow_reader', context=ros_context)
    probe = rclpy.create_node('bridge_probe', context=ros_context)
    read, newest = [], []

    def slow(msg):
        read.append(seconds(msg.header.stamp))
        time.sleep(per_state)

    reader.create_subscription(JointState, 'joint_states', slow, STATE_CLIENT_QOS)
    probe.create_subscription(
        JointState, 'joint_states', lambda msg: newest.append(seconds(msg.header.stamp)), 1
    )
    slow_executor, probe_executor = (SingleThreadedExecutor(context=ros_context) for _ in range(2))
    slow_executor.add_node(reader)
    probe_executor.add_node(probe)
    probing = SpinThread(probe_executor)
    leads = []
    try:
        deadline = time.monotonic() + 12.0
        while time.monotonic() < deadline:
            assert process.poll() is None, f"the bridge exited: {process.communicate()[0]}"
            slow_executor.spin_once(timeout_sec=0.1)
            if read and newest:
                leads.append(newest[-1] - read[-1])
    finally:
        probing.stop()
        slow_executor.shutdown()
        process.send_signal(signal.SIGTERM)
        output = process.communicate(timeout=15)[0]
        reader.destroy_node()
        probe.destroy_node()
    steps = np.diff(read)
    assert len(read) > 500, output
    # Every state, in order: one state period (10 ms of simulated time) apart.
    np.testing.assert_allclose(steps, 0.01, atol=1e-6, err_msg=f"states lost: {output}")
    # The reader fell behind (the case under test), and was held back for: the bridge never ran
    # further ahead than the reader's history (5000 states, 50 s) and the states awaiting
    # acknowledgement, while unheld it would be minutes ahead.
    assert max(leads) > 10.0, f"the reader kept up: at most {max(leads):.1f} s behind"
    assert max(leads) < 70.0, f"the bridge ran {max(leads):.0f} s of simulated time ahead"


STUCK_READER = """
import rclpy
from fivebfive_planner.ros.qos import STATE_CLIENT_QOS
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('stuck_reader')
node.create_subscription(JointState, 'joint_states', lambda msg: None, STATE_CLIENT_QOS)
print('subscribed', flush=True)
rclpy.spin(node)
"""


@pytest.mark.slow
def test_a_stopped_reader_in_another_process_does_not_stop_the_fast_bridge(ros_context):
    """A reader that never acknowledges (SIGSTOP): after a few waits the bridge steps on, warned.

    Its joint_states reader stuck, the bridge's tool_position readers (none here) acknowledge at
    once: the stuck stream alone decides.
    """
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_context.get_domain_id())}
    process = bridge_process(
        ros_context.get_domain_id(), 'real_time_factor:=0.0', 'publish_clock:=true'
    )
    stuck = subprocess.Popen(
        [sys.executable, '-c', STUCK_READER], env=env, stdout=subprocess.PIPE, text=True
    )
    probe = rclpy.create_node('bridge_probe', context=ros_context)
    newest = []
    probe.create_subscription(
        JointState, 'joint_states', lambda msg: newest.append(seconds(msg.header.stamp)), 1
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(probe)
    try:
        assert stuck.stdout.readline() == 'subscribed\n'
        ros_helpers.spin_until(executor, lambda: len(newest) > 10, 30.0)
        spin_for(executor, 2.0)  # the reader's DDS has matched and is acknowledging
        stuck.send_signal(signal.SIGSTOP)
        stopped_at = newest[-1]
        spin_for(executor, 8.0)
        progress = newest[-1] - stopped_at
    finally:
        executor.shutdown()
        probe.destroy_node()
        stuck.kill()
        stuck.wait(10)
        process.send_signal(signal.SIGTERM)
        output = process.communicate(timeout=15)[0]
    # Held for one wait of ACKNOWLEDGEMENT_TIMEOUT (2 s), then at most 50 ms per 200 states (2 s).
    assert progress > 60.0, f"{progress:.1f} simulated s in 8 wall s:\n{output}"
    assert 'reader has not acknowledged the states' in output, output
