"""The generated youBot URDF: current, consistent with the core's model, and right in PyBullet."""

import itertools
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pybullet
import pytest
from fivebfive_planner.core.kinematics import YOUBOT, youbot_forward_kinematics, youbot_link_frames
from fivebfive_planner.robot import youbot_urdf
from pybullet_utils.bullet_client import BulletClient

URDF_PATH = (
    Path(__file__).resolve().parents[2]
    / 'ros2_ws'
    / 'src'
    / 'fivebfive_planner'
    / 'urdf'
    / 'youbot_arm.urdf'
)
GRAVITY = 9.81
# Decimal digits the generator prints (10 significant) bound how well the file can match the model.
PRINT_TOL = 1e-9


@pytest.fixture(scope='module')
def tree():
    return ElementTree.parse(URDF_PATH).getroot()


@pytest.fixture
def bullet():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    client.setGravity(0, 0, -GRAVITY)
    body = client.loadURDF(
        str(URDF_PATH), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE
    )
    try:
        yield client, body
    finally:
        client.disconnect()


def set_positions(client, body, q):
    for index, angle in enumerate(q):
        client.resetJointState(body, index, float(angle))


def test_committed_urdf_is_current():
    assert URDF_PATH.read_text() == youbot_urdf.youbot_urdf(), (
        "urdf/youbot_arm.urdf is stale: run python -m fivebfive_planner.robot.youbot_urdf > "
        + str(URDF_PATH)
    )


def test_joints_carry_the_model_limits(tree):
    joints = [j for j in tree.iter('joint') if j.get('type') == 'revolute']
    assert [j.get('name') for j in joints] == list(YOUBOT.joint_names)
    limits = np.array(
        [
            [float(j.find('limit').get(key)) for key in ('lower', 'upper', 'effort', 'velocity')]
            for j in joints
        ]
    )
    np.testing.assert_allclose(limits[:, 0], YOUBOT.position_lower, atol=PRINT_TOL)
    np.testing.assert_allclose(limits[:, 1], YOUBOT.position_upper, atol=PRINT_TOL)
    np.testing.assert_array_equal(limits[:, 2], YOUBOT.max_effort)
    np.testing.assert_allclose(limits[:, 3], YOUBOT.max_velocity, atol=PRINT_TOL)


def test_links_carry_the_model_masses(tree):
    masses = {
        link.get('name'): float(link.find('inertial/mass').get('value'))
        for link in tree.iter('link')
    }
    np.testing.assert_array_equal(
        [masses[name] for name in youbot_urdf.LINK_NAMES], YOUBOT.link_masses
    )
    assert masses[youbot_urdf.BASE_LINK] == YOUBOT.base_mass
    assert masses[youbot_urdf.TOOL_LINK] < 1e-5


def test_only_primitive_shapes(tree):
    geometries = [child.tag for g in tree.iter('geometry') for child in g]
    assert geometries and set(geometries) <= {'box', 'cylinder', 'sphere'}
    assert not list(tree.iter('mesh'))


def test_pybullet_reads_the_masses_inertias_and_limits(bullet):
    client, body = bullet
    for index in range(len(YOUBOT.joint_names)):
        info = client.getJointInfo(body, index)
        assert info[1].decode() == YOUBOT.joint_names[index]
        np.testing.assert_allclose(
            info[8:11],
            [YOUBOT.position_lower[index], YOUBOT.position_upper[index], YOUBOT.max_effort[index]],
            atol=PRINT_TOL,
        )
        dynamics = client.getDynamicsInfo(body, index)
        assert dynamics[0] == YOUBOT.link_masses[index]
        # PyBullet stores the principal moments in the URDF link frame; Rx(alpha) only permutes
        # them.
        _, inertia = youbot_urdf.link_inertial(index)
        np.testing.assert_allclose(dynamics[2], np.diag(inertia), atol=1e-15)
        np.testing.assert_allclose(
            sorted(dynamics[2]), sorted(YOUBOT.link_inertias[index]), atol=1e-15
        )


def test_pybullet_tool_frame_equals_the_core_kinematics(bullet, rng):
    client, body = bullet
    tool = client.getNumJoints(body) - 1
    assert client.getJointInfo(body, tool)[12].decode() == youbot_urdf.TOOL_LINK
    for q in rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, size=(100, 5)):
        set_positions(client, body, q)
        state = client.getLinkState(body, tool, computeForwardKinematics=True)
        fk = youbot_forward_kinematics(q)
        # The bound is 0.1 mm; the URDF is exact up to its printed digits.
        np.testing.assert_allclose(state[4], fk.positions, atol=1e-4)
        rotation = np.reshape(client.getMatrixFromQuaternion(state[5]), (3, 3))
        np.testing.assert_allclose(rotation, fk.rotations, atol=1e-6)


def gravity_torques(q):
    """Static gravity torques from the core's DH frames and CoMs alone.

    tau_j = z_j . sum (p_i - o_j) x F_i.
    """
    frames = youbot_link_frames(q)
    axes = np.vstack([[0.0, 0.0, 1.0], frames[:-1, :3, 2]])
    origins = np.vstack([np.zeros(3), frames[:-1, :3, 3]])
    coms = frames[:, :3, :3] @ YOUBOT.link_coms[:, :, None]
    coms = coms[:, :, 0] + frames[:, :3, 3]
    forces = np.zeros((5, 3))
    forces[:, 2] = -GRAVITY * YOUBOT.link_masses
    # The torque a joint must supply balances gravity's moment about its axis.
    return np.array(
        [-axes[j] @ np.cross(coms[j:] - origins[j], forces[j:]).sum(axis=0) for j in range(5)]
    )


def test_pybullet_gravity_matches_the_model_centres_of_mass(bullet, rng):
    client, body = bullet
    for q in rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, size=(30, 5)):
        torques = client.calculateInverseDynamics(body, list(q), [0.0] * 5, [0.0] * 5)
        # The tool link's token mass (1e-6 kg) is the only difference.
        np.testing.assert_allclose(torques, gravity_torques(q), atol=1e-5)


def test_holding_the_stretched_arm_needs_the_published_lever_arms(bullet):
    """Arm stretched horizontally: joint 2 lifts every link beyond it, at its CoM's distance."""
    client, body = bullet
    torques = client.calculateInverseDynamics(body, [0.0] * 5, [0.0] * 5, [0.0] * 5)
    reach = YOUBOT.dh_a[1] + YOUBOT.dh_a[2]
    lever = (
        YOUBOT.link_masses[1] * 0.08597
        + YOUBOT.link_masses[2] * (0.155 + 0.07107)
        + YOUBOT.link_masses[3:].sum() * reach
    )
    np.testing.assert_allclose(torques[1], GRAVITY * lever, rtol=1e-6)


def test_default_acceleration_limits_fit_the_effort_limits(bullet, rng):
    """Worst case: every joint at its velocity and acceleration limit at once.

    Any signs, any pose.
    """
    client, body = bullet
    stretched = [[0, 0, 0, 0, 0], [0, 0, 0, np.pi / 2, 0], [0, 0.2, -0.08, 1.3, 0]]
    poses = np.vstack(
        [stretched, rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, size=(10, 5))]
    )
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=5)))
    worst = np.zeros(5)
    for q, velocity_signs in itertools.product(poses, signs):
        for acceleration_signs in signs:
            torques = client.calculateInverseDynamics(
                body,
                list(q),
                list(velocity_signs * YOUBOT.max_velocity),
                list(acceleration_signs * YOUBOT.max_acceleration),
            )
            worst = np.maximum(worst, np.abs(torques))
    assert np.all(worst <= YOUBOT.max_effort), (
        f"peak torques {worst} over limits {YOUBOT.max_effort}"
    )
    # Joint 2 is the tight one: the limits are not needlessly low either.
    assert worst[1] > 0.9 * YOUBOT.max_effort[1]
