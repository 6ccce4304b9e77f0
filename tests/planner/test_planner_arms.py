"""The planner node for arms other than the youBot: URDF parameters, the robot_description topic.

In-process tests (own Context each) with the Panda and the iiwa of pybullet_data and their shipped
joint_limits files; the topic in a SingleThreadedExecutor and a MultiThreadedExecutor, requests
before the arm is known, run-time descriptions the node refuses; and the console script's
start-up errors (exit status 1, one line).
"""

import re
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import (
    follower_contract_status,
    seconds,
    to_waypoints_msg,
)
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters
from fivebfive_planner.node.topics import FOLLOWER_CONTRACT, ROBOT_DESCRIPTION
from fivebfive_planner.robot.files import shipped_joint_limits
from fivebfive_planner.ros.spinning import spin_until
from fivebfive_sim_bridge.testing.processes import assert_start_up_refused
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import String

DATA = Path(pybullet_data.getDataPath())
URDF = {
    'panda': DATA / 'franka_panda' / 'panda.urdf',
    'iiwa': DATA / 'kuka_iiwa' / 'model.urdf',
}
TIPS = {'panda': 'panda_hand', 'iiwa': ''}
DEADLINE = 30.0  # s for any expected message on a loaded machine
TOLERANCE = 1e-6  # relative, on a limit; the core scales onto the tightest one exactly


def robot_parameters(robot, with_description=True):
    parameters = {'tip_link': TIPS[robot], 'joint_limits_file': str(shipped_joint_limits(robot))}
    if with_description:
        parameters['robot_description'] = URDF[robot].read_text()
    return parameters


class Setup:
    """A planner, a client and a node that publishes robot_description, on one executor."""

    def __init__(self, context, kind='single', overrides=None, description=None):
        self.describer = rclpy.create_node('describer', context=context)
        # Transient local, as robot_state_publisher offers it: a planner that starts later gets it.
        self.descriptions = self.describer.create_publisher(
            String, ROBOT_DESCRIPTION.name, ROBOT_DESCRIPTION.qos
        )
        if description is not None:
            self.descriptions.publish(String(data=description))
        overrides = [Parameter(name, value=value) for name, value in (overrides or {}).items()]
        self.planner = PlannerNode(context=context, parameter_overrides=overrides)
        self.node = rclpy.create_node('client', context=context)
        self.client = PlannerClient(self.node, self.planner.get_fully_qualified_name())
        if kind == 'single':
            self.executor = SingleThreadedExecutor(context=context)
        else:
            self.executor = MultiThreadedExecutor(num_threads=4, context=context)
        for node in (self.planner, self.node, self.describer):
            self.executor.add_node(node)
        self.spin_until(
            lambda: (
                self.client.readiness is not None
                and self.client.publisher.get_subscription_count()
            ),
            what="the planner's readiness",
        )

    def spin_until(self, predicate, what):
        spin_until(self.executor, predicate, DEADLINE, what=what, step=0.02)

    def readiness(self):
        return {pair.key: pair.value for pair in self.client.readiness.values}

    def describe(self, urdf, until):
        """Publish ``urdf`` on robot_description and wait until the readiness shows ``until``."""
        before = self.client.readiness
        self.descriptions.publish(String(data=urdf))
        self.spin_until(
            lambda: self.client.readiness is not before and until(self.readiness()),
            what="the readiness after the robot_description",
        )

    def request(self, names, times, positions):
        """Send waypoints; the status and, when OK, the plan (a JointTrajectory)."""
        planned = len(self.client.plans)
        number = self.client.send(to_waypoints_msg(names, times, positions))
        self.spin_until(lambda: self.client.answered(number), what=f"status {number}")
        status = self.client.status(number)
        if status.level != DiagnosticStatus.OK:
            return status, None
        self.spin_until(lambda: len(self.client.plans) > planned, what="the plan")
        return status, self.client.plans[-1]

    def close(self):
        self.executor.shutdown()
        for node in (self.planner, self.node, self.describer):
            node.destroy_node()


@pytest.fixture
def setup(ros_context, closing):
    return lambda *args, **kwargs: closing(Setup(ros_context, *args, **kwargs))


def waypoints_inside(settings, rng, count=5):
    """``count`` waypoints well inside the node's ranges, 1 s apart."""
    lower, upper = settings.position_lower, settings.position_upper
    middle, half = (lower + upper) / 2, (upper - lower) / 2
    positions = middle + 0.5 * half * rng.uniform(-1.0, 1.0, (count, lower.size))
    return np.arange(count, dtype=float), positions


def assert_plan_keeps_every_limit(status, plan, settings):
    names = list(settings.joint_names)
    assert list(plan.joint_names) == names
    positions, velocities, accelerations = (
        np.array([getattr(point, field) for point in plan.points])
        for field in ('positions', 'velocities', 'accelerations')
    )
    limits = settings.limits
    assert positions.shape[1] == len(names)
    assert np.all(positions >= settings.position_lower - 1e-8)
    assert np.all(positions <= settings.position_upper + 1e-8)
    assert np.all(np.abs(velocities) <= limits.max_velocity * (1 + TOLERANCE))
    assert np.all(np.abs(accelerations) <= limits.max_acceleration * (1 + TOLERANCE))
    times = np.array([seconds(point.time_from_start) for point in plan.points])
    jerks = np.diff(accelerations, axis=0) / np.diff(times)[:, None]
    assert np.all(np.abs(jerks) <= limits.max_jerk * (1 + 1e-3)), "finite differences"
    values = {pair.key: pair.value for pair in status.values}
    for kind in ('velocity', 'acceleration', 'jerk'):
        per_joint = [float(f) for f in values[f'peak_{kind}_fraction_per_joint'].split()]
        assert len(per_joint) == len(names) and max(per_joint) <= 1 + TOLERANCE, per_joint


@pytest.mark.parametrize('robot', list(URDF))
def test_the_panda_and_the_iiwa_are_planned_within_their_limits(setup, robot, rng):
    arm = setup(overrides=robot_parameters(robot))
    settings = arm.planner.settings
    readiness = arm.readiness()
    assert readiness['robot'] == settings.arm.model.name
    assert readiness['tip_link'] == settings.arm.model.tip_link
    assert (
        readiness['joints'].split() == list(settings.joint_names) and settings.arm.model.dof == 7
    )
    for times in ('given', 'assigned'):
        given, positions = waypoints_inside(settings, rng)
        status, plan = arm.request(
            settings.joint_names, given if times == 'given' else np.zeros(5), positions
        )
        assert status.level == DiagnosticStatus.OK, status.message
        assert_plan_keeps_every_limit(status, plan, settings)


@pytest.mark.parametrize('kind', ['single', 'multi'])
def test_the_arm_comes_from_the_topic_and_requests_before_it_are_refused(setup, kind, rng):
    arm = setup(kind, overrides=robot_parameters('panda', with_description=False))
    assert arm.client.readiness.level == DiagnosticStatus.WARN
    assert 'robot' not in arm.readiness()
    names = [f'panda_joint{k}' for k in range(1, 8)]
    status, _ = arm.request(names, np.arange(3.0), np.zeros((3, 7)))
    assert status.level == DiagnosticStatus.ERROR
    assert status.message == "no robot model yet: waiting for a URDF on /robot_description"
    arm.describe(URDF['panda'].read_text(), until=lambda values: values.get('robot') == 'panda')
    values = arm.readiness()
    assert arm.client.readiness.level == DiagnosticStatus.OK
    assert values['robot_source'] == '/robot_description' and values['tip_link'] == 'panda_hand'
    settings = arm.planner.settings
    # The shipped joint_limits file applies to the URDF from the topic.
    np.testing.assert_array_equal(settings.limits.max_acceleration[:2], [3.75, 1.875])
    status, plan = arm.request(names, *waypoints_inside(settings, rng))
    assert status.level == DiagnosticStatus.OK, status.message
    assert_plan_keeps_every_limit(status, plan, settings)


def test_a_follower_contract_heard_before_the_arm_applies_once_the_arm_is_known(setup):
    parameters = robot_parameters('panda')
    values = {spec.name: spec.default for spec in PLANNER_PARAMETERS} | parameters
    rules = settings_from_parameters(values).acceptance_rules
    arm = setup(overrides=robot_parameters('panda', with_description=False))
    contract = arm.describer.create_publisher(
        FOLLOWER_CONTRACT.msg_type, FOLLOWER_CONTRACT.name, FOLLOWER_CONTRACT.qos
    )
    name = '/follower: follower contract'
    contract.publish(follower_contract_status(name, rules))
    # Received (the node keeps the follower's messages as they come) before the arm is known.
    arm.spin_until(lambda: arm.planner._follower_inputs.contract is not None, what="the contract")
    assert arm.readiness().get('acceptance_rules') != name
    # Without an arm its joints mean nothing yet; the node keeps it and reads it for the Panda.
    arm.describe(URDF['panda'].read_text(), until=lambda values: values.get('robot') == 'panda')
    arm.spin_until(
        lambda: arm.readiness().get('acceptance_rules') == name, what="the contract in use"
    )


def youbot_request(arm):
    middle = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
    positions = middle + 0.1 * np.array([[0, 0, 0, 0, 0], [1, -1, 1, 1, -1], [0, 0, 0, 0, 0.0]])
    return arm.request(YOUBOT.joint_names, [0.0, 1.5, 3.0], positions)


def test_a_bad_robot_description_keeps_the_arm_in_use_and_says_why(setup, rng):
    # Published before the planner starts: transient local, it arrives all the same.
    arm = setup(description='<robot name="broken"><link name="a">')
    arm.spin_until(
        lambda: 'robot_description_refused' in arm.readiness(), what="the refusal in readiness"
    )
    values = arm.readiness()
    assert re.search(
        r"^/robot_description: .*(no element found|unclosed)", values['robot_description_refused']
    ), values
    assert values['robot'] == 'youbot_arm' and arm.client.readiness.level == DiagnosticStatus.OK
    status, _ = youbot_request(arm)
    assert status.level == DiagnosticStatus.OK, status.message
    # A good one then replaces the youBot: the iiwa with its URDF's limits only.
    arm.describe(URDF['iiwa'].read_text(), until=lambda values: values.get('robot') == 'lbr_iiwa')
    assert 'robot_description_refused' not in arm.readiness()
    settings = arm.planner.settings
    assert settings.limits.max_acceleration is None and len(settings.joint_names) == 7
    status, plan = arm.request(settings.joint_names, *waypoints_inside(settings, rng))
    assert status.level == DiagnosticStatus.OK, status.message
    assert len(plan.joint_names) == 7


def test_an_arm_that_does_not_fit_the_given_per_joint_values_is_refused(setup):
    arm = setup(overrides={'max_velocity': [1.0] * 5})
    arm.describe(
        URDF['iiwa'].read_text(),
        until=lambda values: 'robot_description_refused' in values,
    )
    values = arm.readiness()
    assert (
        'max_velocity needs one value per joint (7), got 5' in values['robot_description_refused']
    )
    assert values['robot'] == 'youbot_arm'
    status, _ = youbot_request(arm)
    assert status.level == DiagnosticStatus.OK, status.message


BROKEN_YAML = "joint_limits:\n  j1:\n    max_velocty: 1.0\n"
TWO_JOINTS = """<robot name="pair">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint>
</robot>"""


@pytest.mark.slow
@pytest.mark.parametrize(
    'parameters, problem',
    [
        ({'robot_description': '<robot name="broken"><link name="a">'}, r"no element found"),
        (
            {'robot_description': URDF['panda'].read_text()},
            r"tip_link .*candidate tips: .*panda_grasptarget",
        ),
        (
            {'robot_description': TWO_JOINTS, 'joint_limits_file': 'BROKEN'},
            r"limits\.yaml:3: joint_limits\.j1\.max_velocty: unknown key 'max_velocty'",
        ),
    ],
    ids=['malformed URDF', 'branching URDF without tip_link', 'misspelt joint_limits key'],
)
def test_start_up_errors_exit_1_with_one_line(ros_context, tmp_path, parameters, problem):
    limits = tmp_path / 'limits.yaml'
    limits.write_text(BROKEN_YAML)
    parameters = {
        name: str(limits) if value == 'BROKEN' else value for name, value in parameters.items()
    }
    assert_start_up_refused(
        'planner_node', parameters, tmp_path, ros_context.get_domain_id(), problem, DEADLINE
    )
