"""The simulation bridge node in one process: trajectories, bad messages, topics and parameters.

Each test has its own Context: the bridge and a client on one executor (``harness_factory``),
spun until what the test waits for arrives; the bad messages meet one bridge in turn.
"""

import numpy as np
import pytest
import rclpy
from bridge_harness import (
    ABOVE_PICK,
    FINAL_GOAL,
    HOME,
    NAMES,
    PICK,
    RMS_GOAL,
    TAUGHT,
    Harness,
    default_plan_msg,
    move_then_hold,
    spin_until,
    status_stamp,
    trajectory_msg,
)
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.core.kinematics import YOUBOT, youbot_forward_kinematics
from fivebfive_planner.node.conversions import command_timeline_from_msg, seconds
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import report_from_diagnostics, time_msg
from fivebfive_sim_bridge.testing.plugin import DOMAIN_IDS_KEY
from motions import rest_to_rest
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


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


class ServingBridge:
    """One bridge for every bad message, and where its arm holds now (rad)."""

    def __init__(self, harness):
        self.harness = harness
        self.holds = YOUBOT.candle_positions

    def other_pose(self):
        """The pose a good trajectory goes to from :attr:`holds`: there and back again."""
        candle = YOUBOT.candle_positions
        return candle + 0.1 if np.allclose(self.holds, candle) else candle


@pytest.fixture(scope='class')
def serving_bridge(request):
    """A bridge (paced at 4x) that every bad message of the class meets in turn.

    Its own context, on the next of the test domains; it ends with the class, before any other
    test takes a domain.
    """
    context = Context()
    rclpy.init(context=context, domain_id=request.config.stash[DOMAIN_IDS_KEY].next())
    try:
        harness = Harness(context, {'real_time_factor': 4.0})
        try:
            yield ServingBridge(harness)
        finally:
            harness.close()
    finally:
        rclpy.try_shutdown(context=context)


# One bridge meets all of them (a start-up per message was most of their time): each must leave
# it serving the next.
@pytest.mark.xdist_group('bad_messages')
class TestBadMessages:
    @pytest.mark.parametrize('msg, reason', bad_messages())
    def test_bad_messages_never_stop_the_node(self, serving_bridge, msg, reason):
        harness = serving_bridge.harness
        status = harness.send(msg)
        assert status.level == DiagnosticStatus.ERROR and reason in status.message, status.message
        # A good trajectory runs, from where the arm holds to the other pose.
        goal = serving_bridge.other_pose()
        reports = len(harness.statuses('execution'))
        ok = harness.send(trajectory_msg(*rest_to_rest(serving_bridge.holds, goal, 1.0)))
        assert ok.level == DiagnosticStatus.OK, ok.message
        (report,) = harness.wait_for_reports(reports + 1)[reports:]
        assert report_from_diagnostics(report)['completed'], report.message
        serving_bridge.holds = goal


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
    # Every state of the window has arrived: joint_states keeps its order, but the report and the
    # timelines, on other topics, may come before the last of them on a loaded machine.
    harness.wait_for_state_after(time_msg(seconds(timelines[1].header.stamp) + 1.6))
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
    # 2.5 s of motion (250 states to pair), not the 20 s taught plan.
    harness.send(trajectory_msg(*rest_to_rest(HOME, ABOVE_PICK, 2.5)))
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
            r'initial_positions\[1\] = -1.0 is outside',
        ),
        ({'initial_positions': [0.0, 1.0]}, r"needs 5 values, one per joint of \['arm_joint_1'"),
        ({'urdf_path': '/nonexistent.urdf'}, "urdf_path '/nonexistent.urdf' cannot be read"),
        ({'urdf_path': '/a.urdf', 'robot_description': '<robot/>'}, 'not both'),
        ({'robot_description': '<robot'}, 'robot_description: not well-formed XML'),
        ({'tip_link': 'gripper'}, "tip_link 'gripper' is not a link; candidate tips"),
        ({'joint_limits_file': '/nonexistent.yaml'}, 'nonexistent.yaml'),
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
