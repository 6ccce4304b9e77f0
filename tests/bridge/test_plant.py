"""``fivebfive_sim_bridge.plant``: the arm is the joints and the tool link it is given."""

import numpy as np
import pytest
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_sim_bridge.plant import ArmPlant, default_urdf_path


@pytest.fixture
def plant():
    arm = ArmPlant(default_urdf_path(), YOUBOT.joint_names, 'tool')
    yield arm
    arm.close()


def test_joints_and_limits_are_the_urdfs(plant):
    assert plant.joint_names == tuple(YOUBOT.joint_names)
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


@pytest.mark.parametrize(
    'names', [YOUBOT.joint_names[::-1], YOUBOT.joint_names[:4]], ids=['reversed', 'four']
)
def test_joints_other_than_the_urdfs_movable_ones_in_order_are_refused(names):
    with pytest.raises(
        ValueError, match=r'must be the movable joints of urdf_path .* in its order'
    ):
        ArmPlant(default_urdf_path(), names, 'tool')


def test_a_joint_the_urdf_lacks_is_named():
    with pytest.raises(ValueError, match=r"lacks joints \['elbow'\]"):
        ArmPlant(default_urdf_path(), ['arm_joint_1', 'elbow'], 'tool')


def test_a_tool_link_the_urdf_lacks_is_named():
    with pytest.raises(ValueError, match="has no link named 'gripper'"):
        ArmPlant(default_urdf_path(), YOUBOT.joint_names, 'gripper')
