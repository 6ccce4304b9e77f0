"""MoveIt joint_limits.yaml over robot models: the shipped robots, the format, bad files."""

import re
import textwrap
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from fivebfive_planner.core import YOUBOT
from fivebfive_planner.robot.files import (
    load_robot_model,
    shipped_joint_limits,
    youbot_model,
    youbot_urdf_path,
)
from fivebfive_planner.robot.joint_limits_yaml import (
    JointLimitsFileError,
    apply_joint_limits,
    load_joint_limits,
    model_limits,
)
from fivebfive_planner.robot.urdf_model import UrdfError, parse_urdf

DATA = Path(pybullet_data.getDataPath())
PANDA = DATA / 'franka_panda' / 'panda.urdf'
IIWA = DATA / 'kuka_iiwa' / 'model.urdf'
# Two revolute joints and a continuous one, with the URDF's velocity and effort limits.
ARM = """<robot name="arm">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>
    <limit lower="-2" upper="2" effort="5" velocity="3"/></joint>
  <joint name="j3" type="continuous"><parent link="c"/><child link="d"/>
    <limit effort="5" velocity="4"/></joint>
</robot>"""


@pytest.fixture(scope='module')
def arm():
    return parse_urdf(ARM, source='arm.urdf')


def overlay(model, text, source='limits.yaml'):
    return apply_joint_limits(model, textwrap.dedent(text), source)


def field(model, name):
    return [getattr(joint, name) for joint in model.joints]


def test_the_youbot_from_its_urdf_and_yaml_is_todays_youbot():
    model = youbot_model()
    assert model.joint_names == YOUBOT.joint_names
    assert model.tip_link == 'tool' and model.name == 'youbot_arm'
    assert model_limits(model) == YOUBOT.limits
    np.testing.assert_array_equal(field(model, 'max_effort'), YOUBOT.max_effort)
    model.check_inertials()


def test_the_youbot_urdf_alone_has_its_ranges_to_ten_digits_and_no_acceleration_limits():
    limits = model_limits(load_robot_model(youbot_urdf_path()))
    assert limits.max_acceleration is None and limits.max_jerk is None
    np.testing.assert_allclose(limits.position_lower, YOUBOT.position_lower, atol=1e-9)
    np.testing.assert_allclose(limits.position_upper, YOUBOT.position_upper, atol=1e-9)


def test_the_panda_gets_moveit_s_published_limits():
    model = load_robot_model(PANDA, shipped_joint_limits('panda'), 'panda_grasptarget')
    limits = model_limits(model)
    np.testing.assert_array_equal(limits.max_velocity, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_array_equal(
        limits.max_acceleration, [3.75, 1.875, 2.5, 3.125, 3.75, 5.0, 5.0]
    )
    np.testing.assert_array_equal(limits.max_jerk, [300.0] * 7)
    np.testing.assert_array_equal(limits.position_lower[[1, 5]], [-1.8326, -0.0873])
    fingers = {joint.name: joint for joint in model.other_joints}
    assert fingers['panda_finger_joint1'].max_velocity == 0.1
    assert fingers['panda_finger_joint2'].max_acceleration == 1.0


def test_the_iiwa_keeps_its_urdf_limits_and_gets_acceleration_and_jerk():
    limits = model_limits(load_robot_model(IIWA, shipped_joint_limits('iiwa')))
    np.testing.assert_array_equal(limits.max_velocity, [10.0] * 7)
    np.testing.assert_array_equal(limits.max_acceleration, [10.0] * 7)
    np.testing.assert_array_equal(limits.max_jerk, [50.0] * 7)
    assert limits.has_ranges


def test_every_shipped_file_names_its_sources():
    for robot in ('youbot', 'panda', 'iiwa'):
        header = shipped_joint_limits(robot).read_text().split('joint_limits:')[0]
        assert header.count('#') >= 3, robot


def test_values_replace_the_urdf_s_and_has_false_removes_a_limit(arm):
    model = overlay(
        arm,
        """
        joint_limits:
          j1:
            has_velocity_limits: false
            has_position_limits: false
            has_acceleration_limits: true
            max_acceleration: 7
          j2:
            min_position: -1.5
            max_velocity: 0.5
            has_jerk_limits: true
            max_jerk: 90
        """,
    )
    assert field(model, 'max_velocity') == [None, 0.5, 4.0]
    assert field(model, 'position_lower') == [None, -1.5, None]
    assert field(model, 'position_upper') == [None, 2.0, None]
    assert field(model, 'max_acceleration') == [7.0, None, None]
    assert field(model, 'max_jerk') == [None, 90.0, None]
    assert field(arm, 'max_velocity') == [2.0, 3.0, 4.0], "the model it overlays stays as it was"


def test_moveit_s_own_layouts_are_read(arm):
    """MoveIt 2's wrapper, its scaling factors, and `has_*: false` with a placeholder value."""
    model = overlay(
        arm,
        """
        robot_description_planning:
          default_velocity_scaling_factor: 0.1
          default_acceleration_scaling_factor: 1
          joint_limits:
            j3:
              has_position_limits: true
              min_position: -6
              max_position: 6
              has_acceleration_limits: false
              max_acceleration: 0
        """,
    )
    assert (model.joints[2].position_lower, model.joints[2].position_upper) == (-6.0, 6.0)
    assert model.joints[2].max_acceleration is None
    assert overlay(arm, 'joint_limits:\n').joints == arm.joints


def test_model_limits_needs_a_limit_on_every_joint_or_none_and_ranges_may_be_missing(arm):
    limits = model_limits(
        overlay(arm, 'joint_limits:\n  j3: {min_position: -6, max_position: 6}\n')
    )
    np.testing.assert_array_equal(limits.position_upper, [1.0, 2.0, 6.0])
    np.testing.assert_array_equal(limits.max_velocity, [2.0, 3.0, 4.0])
    assert limits.max_acceleration is None
    # The continuous joint beside ranged ones: no range of its own, -inf to inf.
    unranged = model_limits(arm)
    np.testing.assert_array_equal(unranged.position_lower, [-1.0, -2.0, -np.inf])
    np.testing.assert_array_equal(unranged.position_upper, [1.0, 2.0, np.inf])
    removed = overlay(arm, 'joint_limits:\n  j1: {has_position_limits: false}\n')
    np.testing.assert_array_equal(model_limits(removed).position_lower, [-np.inf, -2.0, -np.inf])
    free = overlay(
        arm,
        'joint_limits:\n  j1: {has_position_limits: false}\n  j2: {has_position_limits: false}\n',
    )
    assert model_limits(free).position_lower is None, "no joint has a range: no ranges at all"
    partial = overlay(arm, 'joint_limits:\n  j2: {max_acceleration: 3}\n')
    with pytest.raises(
        ValueError, match=re.escape("joints ['j1', 'j3'] have no max_acceleration")
    ):
        model_limits(partial)


@pytest.mark.parametrize(
    'text, match',
    [
        (
            'joint_limits:\n  j1:\n    max_velocty: 1.0\n',
            r"limits\.yaml:3: joint_limits\.j1\.max_velocty: unknown key 'max_velocty'",
        ),
        (
            'joint_limits:\n  j1:\n    max_velocity: 1.0\n  j9:\n    max_velocity: 1.0\n',
            r"limits\.yaml:4: joint_limits\.j9: joint 'j9' is not a movable joint of 'arm' "
            r"\(arm\.urdf\); its movable joints are \['j1', 'j2', 'j3'\]",
        ),
        (
            'joint_limits:\n  j2:\n    max_acceleration: 0\n',
            r"limits\.yaml:3: joint_limits\.j2\.max_acceleration: must be > 0, got 0\.0",
        ),
        (
            'joint_limits:\n  j2:\n    max_jerk: -5\n',
            r"limits\.yaml:3: joint_limits\.j2\.max_jerk: must be > 0, got -5\.0",
        ),
        (
            'joint_limits:\n  j1:\n    min_position: 0.5\n    max_position: 0.5\n',
            r"limits\.yaml:3: joint_limits\.j1\.min_position: min_position must be below "
            r"max_position, got 0\.5 >= 0\.5",
        ),
        (
            'joint_limits:\n  j1:\n    min_position: 1.5\n',
            r"joint_limits\.j1\.min_position: min_position must be below max_position, got 1\.5",
        ),
        (
            'joint_limits:\n  j1:\n    max_velocity: fast\n',
            r"limits\.yaml:3: joint_limits\.j1\.max_velocity: must be a number, got 'fast'",
        ),
        (
            'joint_limits:\n  j1:\n    has_jerk_limits: yes please\n',
            r"joint_limits\.j1\.has_jerk_limits: must be true or false, got 'yes please'",
        ),
        (
            'joint_limits:\n  j1:\n    has_jerk_limits: true\n',
            r"joint_limits\.j1\.has_jerk_limits: is true but max_jerk is not given",
        ),
        (
            'joint_limits:\n  j3:\n    min_position: -1\n',
            r"joint_limits\.j3\.max_position: is needed: joint 'j3' \(continuous\) has no range",
        ),
        (
            'joint_limits:\n  j3:\n    has_position_limits: true\n',
            r"joint_limits\.j3\.has_position_limits: is true but min_position and max_position "
            r"are not given",
        ),
        ('joint_limit:\n  j1: {}\n', r"limits\.yaml:1: joint_limit: unknown key 'joint_limit'"),
        (
            'default_velocity_scaling_factor: 1.5\n',
            r"default_velocity_scaling_factor: must be in \(0, 1\], got 1\.5",
        ),
        (
            'robot_description_planning: {joint_limits: {}}\njoint_limits: {}\n',
            r"robot_description_planning: holds joint_limits, so no other top-level key",
        ),
        ('joint_limits:\n  j1: [1, 2]\n', r"joint_limits\.j1: must be a mapping with keys"),
        ('joint_limits: {j1: {max_velocity: 1}\n', r"limits\.yaml:\d+: document: not valid YAML"),
        ('', r"limits\.yaml: document: is empty"),
    ],
)
def test_a_bad_joint_limits_file_raises_one_error_naming_file_line_joint_key_and_value(
    arm, text, match
):
    with pytest.raises(JointLimitsFileError, match=match):
        apply_joint_limits(arm, text, 'limits.yaml')


def test_a_missing_file_is_an_error_naming_it(arm, tmp_path):
    missing = tmp_path / 'nope.yaml'
    with pytest.raises(JointLimitsFileError, match=re.escape(f"{missing}: document: cannot be")):
        load_joint_limits(arm, missing)
    with pytest.raises(UrdfError, match=re.escape(f"{missing}: cannot be read")):
        load_robot_model(missing)


def test_the_panda_s_moveit_file_rejects_a_joint_of_another_robot():
    model = load_robot_model(PANDA, tip_link='panda_hand')
    with pytest.raises(JointLimitsFileError, match="joint 'lbr_iiwa_joint_1' is not a movable"):
        load_joint_limits(model, shipped_joint_limits('iiwa'))


def test_shipped_robots_are_the_three():
    with pytest.raises(ValueError, match=r"robot must be one of \['youbot', 'panda', 'iiwa'\]"):
        shipped_joint_limits('ur5')
