"""Which arm the planner plans for and the settings it gives, without a node: the pure policy.

The Panda and the iiwa from pybullet_data with the shipped joint_limits files, the youBot by
default, a continuous joint beside ranged ones, explicit per-joint overrides, bad files, and the
random serial arms of ``tests/robot/random_urdf.py`` planned and checked against their limits.
"""

import re
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node import robot_arm, statuses
from fivebfive_planner.node.conversions import Waypoints
from fivebfive_planner.node.policy import ArmState, plan_request
from fivebfive_planner.node.request_queue import RequestQueue
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters
from fivebfive_planner.robot.files import shipped_joint_limits, youbot_urdf_path
from hypothesis import HealthCheck, given, settings
from rclpy.exceptions import InvalidParameterValueException
from robot.random_urdf import random_arms

DATA = Path(pybullet_data.getDataPath())
ROBOTS = {
    'panda': (DATA / 'franka_panda' / 'panda.urdf', 'panda_hand'),
    'iiwa': (DATA / 'kuka_iiwa' / 'model.urdf', ''),
}
NOW = 1_000_000_000_000  # ns
# Two revolute joints and a continuous one between them.
CONTINUOUS_ARM = """<robot name="wrist">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>
    <limit effort="5" velocity="3"/></joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="d"/>
    <limit lower="-2" upper="2" effort="5" velocity="4"/></joint>
</robot>"""


def parameter_values(**changes):
    values = {spec.name: spec.default for spec in PLANNER_PARAMETERS}
    values.update(changes)
    return values


def robot_values(robot, **changes):
    urdf, tip = ROBOTS[robot]
    return parameter_values(
        robot_description=urdf.read_text(),
        tip_link=tip,
        joint_limits_file=str(shipped_joint_limits(robot)),
        **changes,
    )


def taught_waypoints(lower, upper, rng, count=5):
    """``count`` waypoints inside the ranges (a joint without one within +-3 rad), 1 s apart."""
    low = np.where(np.isfinite(lower), lower, -3.0)
    high = np.where(np.isfinite(upper), upper, 3.0)
    middle, half = (low + high) / 2, (high - low) / 2
    positions = middle + 0.6 * half * rng.uniform(-1.0, 1.0, (count, lower.size))
    return np.arange(count, dtype=float), positions


def assert_samples_keep_every_limit(planned, settings_in_force):
    """The published samples stay in every range and under every limit of ``settings``."""
    samples = planned.samples
    limits = settings_in_force.limits
    assert np.all(samples.positions >= settings_in_force.position_lower - 1e-8)
    assert np.all(samples.positions <= settings_in_force.position_upper + 1e-8)
    for name, values in (
        ('max_velocity', samples.velocities),
        ('max_acceleration', samples.accelerations),
    ):
        limit = getattr(limits, name)
        if limit is not None:
            peak = np.abs(values).max(axis=0)
            assert np.all(peak <= limit * (1 + 1e-6)), f"{name}: {peak} > {limit}"
    if limits.max_jerk is not None:
        jerk = planned.trajectory(samples.times, 3)
        assert np.all(np.abs(jerk).max(axis=0) <= limits.max_jerk * (1 + 1e-6))


def test_with_nothing_given_the_arm_is_the_default_youbot():
    values = parameter_values()
    arm = robot_arm.initial_arm(values)
    assert arm.source == robot_arm.DEFAULT_YOUBOT and arm.model.name == 'youbot_arm'
    assert robot_arm.reads_topic(values)
    planned = settings_from_parameters(values)
    assert planned.joint_names == YOUBOT.joint_names
    assert planned.limits == YOUBOT.limits


def test_the_shipped_youbot_urdf_from_the_topic_keeps_its_shipped_limits():
    values = parameter_values()
    text = youbot_urdf_path().read_text()
    arm = robot_arm.arm_from_description(text, values, '/robot_description')
    assert settings_from_parameters(values, arm).limits == YOUBOT.limits
    # Any other text (here one comment more) is another URDF: its own limits only.
    edited = robot_arm.arm_from_description(text + '<!-- -->', values, '/robot_description')
    assert settings_from_parameters(values, edited).limits.max_jerk is None


@pytest.mark.parametrize('given', ['tip_link', 'joint_limits_file'])
def test_tip_link_or_joint_limits_file_alone_waits_for_the_topic(given):
    value = 'panda_hand' if given == 'tip_link' else str(shipped_joint_limits('panda'))
    values = parameter_values(**{given: value})
    assert robot_arm.reads_topic(values) and robot_arm.initial_arm(values) is None
    waiting = settings_from_parameters(values)
    assert waiting.arm is None and waiting.joint_names == ()


@pytest.mark.parametrize('robot', list(ROBOTS))
def test_a_urdf_and_its_joint_limits_file_give_the_joints_and_limits(robot):
    values = robot_values(robot)
    planned = settings_from_parameters(values)
    model = planned.arm.model
    assert not robot_arm.reads_topic(values)
    assert len(planned.joint_names) == 7 and planned.joint_names == model.joint_names
    for name in ('max_velocity', 'max_acceleration', 'max_jerk'):
        expected = [getattr(joint, name) for joint in model.joints]
        np.testing.assert_array_equal(getattr(planned.limits, name), expected)
    np.testing.assert_array_equal(
        planned.position_lower, [joint.position_lower for joint in model.joints]
    )
    if robot == 'panda':
        np.testing.assert_array_equal(planned.limits.max_acceleration[:2], [3.75, 1.875])
        assert model.tip_link == 'panda_hand'


def test_explicit_per_joint_values_override_the_model_one_per_model_joint():
    slow = [0.5] * 7
    planned = settings_from_parameters(robot_values('panda', max_velocity=slow))
    np.testing.assert_array_equal(planned.limits.max_velocity, slow)
    np.testing.assert_array_equal(planned.limits.max_acceleration[:2], [3.75, 1.875])
    with pytest.raises(
        InvalidParameterValueException, match=r"max_jerk needs one value per joint \(7\), got 5"
    ):
        settings_from_parameters(robot_values('panda', max_jerk=[9.0] * 5))
    with pytest.raises(
        InvalidParameterValueException,
        match=r"joint_names must be the chain joints of 'panda' \['panda_joint1', .*\], got "
        r"\['a', 'b'\]",
    ):
        settings_from_parameters(robot_values('panda', joint_names=['a', 'b']))


def test_a_continuous_joint_has_no_range_and_the_rules_stay_finite():
    planned = settings_from_parameters(parameter_values(robot_description=CONTINUOUS_ARM))
    np.testing.assert_array_equal(planned.position_lower, [-1.0, -np.inf, -2.0])
    np.testing.assert_array_equal(planned.position_upper, [1.0, np.inf, 2.0])
    rules = planned.acceptance_rules
    assert np.all(np.isfinite(rules.position_lower)) and rules.position_lower[1] < -1e100
    times, positions = np.array([0.0, 1.0, 2.0]), np.array([[0, -5, 0], [0.5, 5, 1], [0, 9, 0.0]])
    plan = plan_request(Waypoints(times, positions, (0, 0), '', ()), planned, ArmState(), NOW, 0.2)
    assert_samples_keep_every_limit(plan, planned)
    assert np.ptp(plan.samples.positions[:, 1]) >= 14.0 - 1e-9, "the continuous joint turns on"


def test_a_half_open_range_given_explicitly_is_refused():
    with pytest.raises(
        InvalidParameterValueException,
        match=r"position_lower and position_upper of 'j2' must both be finite or be -\.inf and "
        r"\.inf \(no range\), got \[-1\.0, inf\]",
    ):
        settings_from_parameters(
            parameter_values(
                robot_description=CONTINUOUS_ARM,
                position_lower=[-1.0, -1.0, -2.0],
                position_upper=[1.0, np.inf, 2.0],
            )
        )


@pytest.mark.parametrize(
    'changes, parameter, problem',
    [
        ({'robot_description': '<robot name="x">'}, 'robot_description', r"no element found"),
        (
            {'robot_description': ROBOTS['panda'][0].read_text()},
            'robot_description',
            r"tip_link .*candidate tips: .*panda_grasptarget",
        ),
        (
            {'robot_description': CONTINUOUS_ARM, 'joint_limits_file': '/nonexistent/limits.yaml'},
            'joint_limits_file',
            r"/nonexistent/limits\.yaml: .*cannot be read",
        ),
    ],
    ids=['malformed XML', 'branching tree without tip_link', 'missing joint_limits_file'],
)
def test_bad_robot_parameters_are_one_refusal_naming_the_parameter(changes, parameter, problem):
    with pytest.raises(InvalidParameterValueException) as raised:
        settings_from_parameters(parameter_values(**changes))
    message = str(raised.value)
    assert '\n' not in message and parameter in message
    assert re.search(problem, message), message


def test_the_readiness_names_the_robot_the_tip_and_the_joints_or_what_it_waits_for():
    arm = robot_arm.initial_arm(robot_values('panda'))
    rules = settings_from_parameters(robot_values('panda')).acceptance_rules
    answers = {'planned': 0, 'superseded': 0, 'rejected': 0}
    level, message, values = statuses.readiness_status(
        True, RequestQueue(), answers, 'none', rules, 'defaults', 1.0, statuses.RobotState(arm)
    )
    assert level == DiagnosticStatus.OK and message.startswith('ready:')
    assert values['robot'] == 'panda' and values['tip_link'] == 'panda_hand'
    assert values['joints'] == ' '.join(f'panda_joint{k}' for k in range(1, 8))
    assert values['robot_source'] == robot_arm.FROM_PARAMETER
    waiting = statuses.RobotState(None, '/left/robot_description', refused='bad XML')
    level, message, values = statuses.readiness_status(
        True, RequestQueue(), answers, 'none', None, '', 1.0, waiting
    )
    assert level == DiagnosticStatus.WARN
    assert message == (
        "no robot model yet: waiting for a URDF on /left/robot_description "
        "(the last one was refused: bad XML)"
    )
    assert values['robot_description_refused'] == 'bad XML' and 'robot' not in values


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arm=random_arms())
def test_a_random_serial_arm_is_planned_within_its_limits_and_ranges(arm):
    values = parameter_values(robot_description=arm.urdf, tip_link=arm.tip_link)
    planned = settings_from_parameters(values)
    assert planned.joint_names == tuple(joint.name for joint in arm.joints)
    np.testing.assert_allclose(planned.limits.max_velocity, [j.velocity for j in arm.joints])
    expected_lower = [-np.inf if j.lower is None else j.lower for j in arm.joints]
    np.testing.assert_array_equal(planned.position_lower, expected_lower)
    rng = np.random.default_rng(len(arm.urdf))
    times, positions = taught_waypoints(planned.position_lower, planned.position_upper, rng)
    for stamp_times in (times, None):
        request = Waypoints(stamp_times, positions, (0, 0), '', ())
        plan = plan_request(request, planned, ArmState(), NOW, 0.2)
        assert_samples_keep_every_limit(plan, planned)
        np.testing.assert_allclose(plan.samples.positions[-1], positions[-1], atol=1e-9)
