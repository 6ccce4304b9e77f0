"""``fivebfive_sim_bridge.plant``: the arm is the robot model it is given, fingers held still."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.robot.files import youbot_model
from fivebfive_planner.robot.urdf_model import parse_urdf
from fivebfive_sim_bridge.bridge_robot import PybulletUrdf, load_robot
from fivebfive_sim_bridge.plant import ArmPlant, default_urdf_path

PANDA = Path(pybullet_data.getDataPath()) / 'franka_panda' / 'panda.urdf'


@pytest.fixture
def plant():
    arm = ArmPlant(default_urdf_path(), youbot_model())
    yield arm
    arm.close()


def test_joints_and_limits_are_the_models(plant):
    assert plant.joint_names == tuple(YOUBOT.joint_names)
    assert plant.published_joint_names == plant.joint_names  # nothing off the chain
    np.testing.assert_allclose(plant.position_upper, YOUBOT.position_upper, atol=1e-9)
    np.testing.assert_allclose(plant.max_effort, YOUBOT.max_effort)


def test_tracking_a_hold_keeps_the_pose(plant):
    pose = plant.reset(YOUBOT.candle_positions + 0.1)
    hold = [[pose.tolist()] * 200, [[0.0] * 5] * 200, [[0.0] * 5] * 200]
    measured, torques = plant.track(hold)
    assert len(measured) == len(torques) == 200
    np.testing.assert_allclose(plant.joint_states().positions, pose, atol=1e-4)
    # What the controller measured is the state before each step: the first is the reset pose.
    np.testing.assert_allclose(measured[0], pose, atol=1e-12)


def test_a_pose_of_another_length_is_refused(plant):
    with pytest.raises(ValueError, match=r'initial_positions must have shape \(5,\)'):
        plant.reset(np.zeros(4))


def test_a_model_of_another_urdf_is_refused():
    other = parse_urdf(PANDA.read_text(), 'panda_hand')
    with pytest.raises(ValueError, match=r"has movable joints \['arm_joint_1'.*its model has"):
        ArmPlant(default_urdf_path(), other)


def test_a_tip_link_the_urdf_lacks_is_named():
    with pytest.raises(ValueError, match="has no link named 'gripper'"):
        ArmPlant(default_urdf_path(), replace(youbot_model(), tip_link='gripper'))


def test_the_pandas_fingers_are_held_still_while_its_arm_moves():
    robot = load_robot(str(PANDA), tip_link='panda_hand')
    urdf = PybulletUrdf(robot)
    arm = ArmPlant(urdf.path, robot.model)
    try:
        assert arm.published_joint_names[7:] == ('panda_finger_joint1', 'panda_finger_joint2')
        start = np.array([0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0])
        arm.reset(start)
        steps = 500
        target = start + np.linspace(0, 0.3, steps)[:, None]
        rates = np.full((steps, 7), 0.3 / (steps * arm.time_step))
        measured, _ = arm.track([target.tolist(), rates.tolist(), np.zeros((steps, 7)).tolist()])
        assert np.asarray(measured).shape == (steps, 7)
        row = arm.measure()
        n, links = len(arm.published_joint_names), len(arm.link_tree.frames)
        assert len(row) == 3 * n + 3 + 7 * links
        np.testing.assert_allclose(row[7:9], [0.0, 0.0], atol=1e-4)  # the fingers, held at 0
        np.testing.assert_allclose(row[:7], target[-1], atol=1e-3)
        np.testing.assert_allclose(row[3 * n : 3 * n + 3], arm.tool_position())
        # Every link's frame follows, the tip's among them.
        frames = np.reshape(row[3 * n + 3 :], (links, 7))
        tip = [child for _, child in arm.link_tree.frames].index('panda_hand')
        np.testing.assert_array_equal(frames[tip, :3], arm.tool_position())
    finally:
        arm.close()
        urdf.close()
    assert not urdf.path.exists()  # its package:// meshes needed a file of its own
