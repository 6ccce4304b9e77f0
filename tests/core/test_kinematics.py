"""youBot forward kinematics (the paper's Table 1) and the model numbers of ``core.kinematics``."""

import numpy as np
import pytest
from fivebfive_planner.core import kinematics
from fivebfive_planner.core.kinematics import (
    CANDLE_POSITIONS,
    YOUBOT,
    datasheet_to_dh,
    dh_to_ros_description,
    ros_description_to_dh,
    youbot_forward_kinematics,
    youbot_link_frames,
)

TOL = 1e-12
D1, D5 = 0.075, 0.218
A1, A2, A3 = 0.033, 0.155, 0.135
# The ROS description's joint ranges (youbot_description limits.urdf.xacro), rad.
ROS_LOWER = np.array([0.0, 0.0, -5.1836, 0.0, 0.0])
ROS_UPPER = np.array([5.8992, 2.7053, 0.0, 3.5779, 5.8469])
IDENTITY = np.eye(3)


def rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def homogeneous(rotation=IDENTITY, translation=(0.0, 0.0, 0.0)):
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = translation
    return transform


def elementary_fk(q):
    """Tool transform as the literal product Rz(theta) Tz(d) Tx(a) Rx(alpha).

    One joint at a time.
    """
    transform = np.eye(4)
    for theta, d, a, alpha in zip(q, YOUBOT.dh_d, YOUBOT.dh_a, YOUBOT.dh_alpha):
        c, s = np.cos(alpha), np.sin(alpha)
        rot_x = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        transform = (
            transform
            @ homogeneous(rot_z(theta))
            @ homogeneous(translation=(0, 0, d))
            @ homogeneous(translation=(a, 0, 0))
            @ homogeneous(rot_x)
        )
    return transform


@pytest.mark.parametrize(
    'q, position, rotation',
    [
        # DH zero: links 2 and 3 horizontal along x, last link hanging down.
        (np.zeros(5), [A1 + A2 + A3, 0.0, D1 - D5], np.diag([1.0, -1.0, -1.0])),
        # Candle: everything vertical, the tool straight above the shoulder.
        (CANDLE_POSITIONS, [A1, 0.0, D1 + A2 + A3 + D5], np.diag([-1.0, -1.0, 1.0])),
        # Joint 1 at 90 deg turns the stretched arm onto the y axis.
        (
            [np.pi / 2, 0, 0, 0, 0],
            [0.0, A1 + A2 + A3, D1 - D5],
            rot_z(np.pi / 2) @ np.diag([1.0, -1.0, -1.0]),
        ),
        # Wrist at 90 deg: the last link continues the horizontal arm.
        (
            [0, 0, 0, np.pi / 2, 0],
            [A1 + A2 + A3 + D5, 0.0, D1],
            [[0, 0, 1], [0, -1, 0], [1, 0, 0]],
        ),
        # Upper arm up, forearm forward, last link down.
        (
            [0, np.pi / 2, -np.pi / 2, 0, 0],
            [A1 + A3, 0.0, D1 + A2 - D5],
            np.diag([1.0, -1.0, -1.0]),
        ),
    ],
)
def test_hand_computed_poses(q, position, rotation):
    fk = youbot_forward_kinematics(q)
    np.testing.assert_allclose(fk.positions, position, atol=TOL)
    np.testing.assert_allclose(fk.rotations, rotation, atol=TOL)


def test_joint_5_turns_the_tool_about_its_axis_only():
    q = np.array([0.3, 1.1, -0.4, 0.8, 0.0])
    turned = q + [0, 0, 0, 0, 0.7]
    base, rolled = youbot_forward_kinematics(q), youbot_forward_kinematics(turned)
    np.testing.assert_allclose(rolled.positions, base.positions, atol=TOL)
    np.testing.assert_allclose(rolled.rotations, base.rotations @ rot_z(0.7), atol=TOL)


def test_matches_the_elementary_product(rng):
    for q in rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, size=(20, 5)):
        expected = elementary_fk(q)
        fk = youbot_forward_kinematics(q)
        np.testing.assert_allclose(fk.positions, expected[:3, 3], atol=TOL)
        np.testing.assert_allclose(fk.rotations, expected[:3, :3], atol=TOL)


def test_rotations_are_proper_orthonormal(rng):
    q = rng.uniform(-np.pi, np.pi, size=(200, 5))
    rotations = youbot_forward_kinematics(q).rotations
    np.testing.assert_allclose(
        rotations @ rotations.transpose(0, 2, 1),
        np.broadcast_to(np.eye(3), rotations.shape),
        atol=1e-12,
    )
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-12)


def test_vectorised_equals_per_sample(rng):
    q = rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, size=(50, 5))
    fk = youbot_forward_kinematics(q)
    assert fk.positions.shape == (50, 3) and fk.rotations.shape == (50, 3, 3)
    for i, sample in enumerate(q):
        single = youbot_forward_kinematics(sample)
        assert single.positions.shape == (3,) and single.rotations.shape == (3, 3)
        np.testing.assert_array_equal(fk.positions[i], single.positions)
        np.testing.assert_array_equal(fk.rotations[i], single.rotations)


def test_link_frames_end_in_the_tool_frame(rng):
    q = rng.uniform(-np.pi, np.pi, size=(10, 5))
    frames = youbot_link_frames(q)
    assert frames.shape == (10, 5, 4, 4)
    np.testing.assert_array_equal(frames[:, -1, :3, 3], youbot_forward_kinematics(q).positions)
    # Shoulder (frame 1) and elbow (frame 2) sit at the lengths of the table whatever the angles.
    np.testing.assert_allclose(frames[:, 0, 2, 3], D1, atol=TOL)
    np.testing.assert_allclose(
        np.linalg.norm(frames[:, 1, :3, 3] - frames[:, 0, :3, 3], axis=1), A2, atol=TOL
    )


# --- joint ranges in the DH zero ---


def test_ranges_have_the_published_widths():
    widths = np.degrees(YOUBOT.position_upper - YOUBOT.position_lower)
    np.testing.assert_allclose(widths, [338.0, 155.0, 297.0, 205.0, 335.0], atol=1e-9)


def test_ranges_in_dh_angles():
    np.testing.assert_allclose(
        np.degrees(YOUBOT.position_lower), [-169, 0, -146, -12.5, -167.5], atol=1e-9
    )
    np.testing.assert_allclose(
        np.degrees(YOUBOT.position_upper), [169, 155, 151, 192.5, 167.5], atol=1e-9
    )


def test_candle_lies_inside_every_range_at_the_published_distances():
    below = np.degrees(YOUBOT.candle_positions - YOUBOT.position_lower)
    above = np.degrees(YOUBOT.position_upper - YOUBOT.candle_positions)
    # DH angles run opposite to the data sheet's: its "+" end is the DH lower end.
    np.testing.assert_allclose(below, [169, 90, 146, 102.5, 167.5], atol=1e-9)
    np.testing.assert_allclose(above, [169, 65, 151, 102.5, 167.5], atol=1e-9)
    assert np.all(below > 0) and np.all(above > 0)


def test_candle_is_the_data_sheet_zero_and_stands_upright():
    q = datasheet_to_dh(np.zeros(5))
    np.testing.assert_array_equal(q, CANDLE_POSITIONS)
    fk = youbot_forward_kinematics(q)
    np.testing.assert_allclose(fk.positions[:2], [A1, 0.0], atol=TOL)
    np.testing.assert_allclose(fk.rotations[:, 2], [0.0, 0.0, 1.0], atol=TOL)
    # Every link frame stacks straight above the shoulder.
    np.testing.assert_allclose(
        youbot_link_frames(q)[:, :2, 3], np.tile([A1, 0.0], (5, 1)), atol=TOL
    )


def test_a2_plus_90_bends_the_upper_arm_down_to_the_offset_side():
    """The data sheet's A2 = +90 deg (towards the shoulder's offset) is the horizontal DH zero."""
    q = datasheet_to_dh(np.radians([0.0, 90.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(q[1], 0.0, atol=TOL)
    np.testing.assert_allclose(youbot_link_frames(q)[1, :3, 3], [A1 + A2, 0.0, D1], atol=TOL)


def test_ros_description_range_maps_onto_the_dh_range():
    # Every sense is reversed: the description's lower end stops are the DH upper ends.
    np.testing.assert_allclose(ros_description_to_dh(ROS_LOWER), YOUBOT.position_upper, atol=1e-4)
    np.testing.assert_allclose(ros_description_to_dh(ROS_UPPER), YOUBOT.position_lower, atol=1e-4)
    np.testing.assert_allclose(
        ros_description_to_dh(kinematics.ROS_CANDLE_POSITIONS), CANDLE_POSITIONS, atol=TOL
    )


def test_driver_soft_limits_lie_inside_the_dh_range():
    ends = ros_description_to_dh(
        np.stack([kinematics.ROS_DRIVER_SOFT_LOWER, kinematics.ROS_DRIVER_SOFT_UPPER])
    )
    assert np.all(ends.min(axis=0) > YOUBOT.position_lower)
    assert np.all(ends.max(axis=0) < YOUBOT.position_upper)


def test_ros_description_round_trip(rng):
    q = rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, size=(10, 5))
    np.testing.assert_allclose(ros_description_to_dh(dh_to_ros_description(q)), q, atol=TOL)


# --- the other model numbers ---


def test_model_arrays_are_read_only():
    with pytest.raises(ValueError, match='read-only'):
        YOUBOT.max_velocity[0] = 10.0


def test_published_limits():
    assert YOUBOT.joint_names == (
        'arm_joint_1',
        'arm_joint_2',
        'arm_joint_3',
        'arm_joint_4',
        'arm_joint_5',
    )
    np.testing.assert_allclose(YOUBOT.max_velocity, np.pi / 2)
    np.testing.assert_array_equal(YOUBOT.max_effort, [9.5, 9.5, 6.0, 2.0, 1.0])
    np.testing.assert_array_equal(YOUBOT.gear_ratio, [156, 156, 100, 71, 71])
    np.testing.assert_allclose(YOUBOT.link_masses.sum(), 4.985)


def test_default_acceleration_and_jerk_limits():
    assert np.all(YOUBOT.max_acceleration > 0)
    # Each joint reaches its acceleration limit in 0.2 s.
    np.testing.assert_allclose(YOUBOT.max_acceleration / YOUBOT.max_jerk, 0.2)


def test_centres_of_mass_lie_on_their_links():
    """Each CoM sits between the joint that moves its link and the link's distal frame."""
    distal = np.array([A2, A3])
    coms = YOUBOT.link_coms
    # Links 2 and 3: on the segment from the proximal joint (x = -a) to the distal frame (x = 0).
    assert np.all((coms[1:3, 0] > -distal) & (coms[1:3, 0] < 0))
    np.testing.assert_array_equal(coms[1:3, 1:], 0.0)
    # Links 4 and 5: on the wrist axis between joint 4 (frame 4 origin) and the tool (frame 5
    # origin).
    np.testing.assert_array_equal(coms[3:, :2], 0.0)
    assert 0 < coms[3, 2] < D5 and -D5 < coms[4, 2] < 0
    # Link 1: between the base axis (x1 = -a1) and the shoulder, below it.
    assert -A1 < coms[0, 0] < 0 and -D1 < coms[0, 1] < 0


def test_smallest_principal_moment_is_about_the_long_axis():
    long_axis = [1, 0, 0, 2, 2]
    np.testing.assert_array_equal(np.argmin(YOUBOT.link_inertias, axis=1), long_axis)


# --- bad input ---


@pytest.mark.parametrize('q', [np.zeros(4), np.zeros((3, 6)), np.zeros((2, 2, 5)), 0.0])
def test_rejects_wrong_shapes(q):
    with pytest.raises(ValueError, match=r'q must have shape \(5,\) or \(m, 5\), got shape'):
        youbot_forward_kinematics(q)


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_rejects_non_finite_angles(bad):
    q = np.zeros((3, 5))
    q[1, 2] = bad
    with pytest.raises(ValueError, match=rf'q must be finite, got {bad} at index \(1, 2\)'):
        youbot_forward_kinematics(q)


def test_conversions_name_their_argument():
    with pytest.raises(ValueError, match=r'angles must have shape'):
        datasheet_to_dh([0.0, 1.0])
    with pytest.raises(ValueError, match=r'positions must be finite'):
        ros_description_to_dh([0.0, np.nan, 0.0, 0.0, 0.0])
