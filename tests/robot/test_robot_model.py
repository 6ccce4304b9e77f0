"""Robot models from URDFs: pybullet_data's Panda and iiwa, random serial arms, and bad URDFs."""

import re
from pathlib import Path

import numpy as np
import pybullet
import pybullet_data
import pytest
from fivebfive_planner.robot.urdf_model import UrdfError, parse_urdf
from hypothesis import given, settings
from pybullet_utils.bullet_client import BulletClient
from random_urdf import random_arms

DATA = Path(pybullet_data.getDataPath())
PANDA = DATA / 'franka_panda' / 'panda.urdf'
IIWA = DATA / 'kuka_iiwa' / 'model.urdf'
PANDA_TIPS = ['panda_leftfinger', 'panda_rightfinger', 'panda_grasptarget']


def load(path, tip_link=''):
    return parse_urdf(path.read_text(), tip_link, path.name)


def bullet_joints(path):
    """PyBullet's reading of a URDF: ``{joint name: (type, lower, upper, effort, velocity)}``."""
    client = BulletClient(connection_mode=pybullet.DIRECT)
    try:
        body = client.loadURDF(str(path), useFixedBase=True)
        kinds = {
            pybullet.JOINT_REVOLUTE: 'revolute',
            pybullet.JOINT_PRISMATIC: 'prismatic',
            pybullet.JOINT_FIXED: 'fixed',
        }
        return {
            info[1].decode(): (kinds[info[2]], info[8], info[9], info[10], info[11])
            for info in (client.getJointInfo(body, j) for j in range(client.getNumJoints(body)))
        }
    finally:
        client.disconnect()


@pytest.mark.parametrize('tip', ['panda_grasptarget', 'panda_hand', 'panda_link8'])
def test_the_panda_has_seven_arm_joints_and_its_fingers_off_the_chain(tip):
    model = load(PANDA, tip)
    assert model.name == 'panda' and model.root_link == 'panda_link0' and model.tip_link == tip
    assert model.joint_names == tuple(f'panda_joint{i}' for i in range(1, 8))
    assert [joint.name for joint in model.other_joints] == [
        'panda_finger_joint1',
        'panda_finger_joint2',
    ]
    assert model.other_joints[1].mimic == 'panda_finger_joint1'
    assert all(joint.type == 'revolute' for joint in model.joints)
    np.testing.assert_array_equal(
        [joint.position_upper for joint in model.joints],
        [2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671],
    )
    np.testing.assert_array_equal(
        [joint.max_velocity for joint in model.joints], [2.175] * 4 + [2.61] * 3
    )
    assert [joint.max_effort for joint in model.joints] == [87.0] * 4 + [12.0] * 3
    assert all(joint.max_acceleration is None and joint.max_jerk is None for joint in model.joints)
    model.check_inertials()


@pytest.mark.parametrize('path', [PANDA, IIWA], ids=['panda', 'iiwa'])
def test_ranges_efforts_and_velocities_are_the_ones_pybullet_reads(path):
    model = load(path, 'panda_hand' if path == PANDA else '')
    bullet = bullet_joints(path)
    for joint in model.joints + model.other_joints:
        kind, lower, upper, effort, velocity = bullet[joint.name]
        assert kind == joint.type
        assert (lower, upper, effort, velocity) == (
            joint.position_lower,
            joint.position_upper,
            joint.max_effort,
            joint.max_velocity,
        )
    movable = {name for name, values in bullet.items() if values[0] != 'fixed'}
    assert movable == {joint.name for joint in model.joints + model.other_joints}


def test_the_panda_without_tip_link_lists_its_candidate_tips():
    with pytest.raises(UrdfError, match=re.escape(f"candidate tips: {PANDA_TIPS}")) as caught:
        load(PANDA)
    assert str(caught.value).startswith('panda.urdf: ') and 'tip_link is required' in str(
        caught.value
    )


def test_a_panda_chain_through_a_mimic_finger_is_refused():
    with pytest.raises(UrdfError, match="joint 'panda_finger_joint2' on the chain"):
        load(PANDA, 'panda_rightfinger')


def test_the_iiwa_is_one_path_so_its_tip_is_found():
    model = load(IIWA)
    assert model.name == 'lbr_iiwa' and model.root_link == 'lbr_iiwa_link_0'
    assert model.tip_link == 'lbr_iiwa_link_7' and model.other_joints == ()
    assert model.joint_names == tuple(f'lbr_iiwa_joint_{i}' for i in range(1, 8))
    np.testing.assert_allclose(
        [joint.position_upper for joint in model.joints],
        np.radians([170, 120, 170, 120, 170, 120, 175]),
        atol=1e-9,
    )
    np.testing.assert_array_equal([joint.max_velocity for joint in model.joints], [10.0] * 7)
    model.check_inertials()


@settings(max_examples=60, deadline=None)
@given(arm=random_arms())
def test_a_random_serial_arm_reads_back_as_generated(arm):
    found_tip = parse_urdf(arm.urdf, source=arm.name)
    named_tip = parse_urdf(arm.urdf, arm.tip_link, arm.name)
    for model in (found_tip, named_tip):
        assert model.tip_link == arm.tip_link and model.root_link == 'base_link'
        assert model.joint_names == tuple(joint.name for joint in arm.joints)
        assert model.other_joints == ()
        for read, made in zip(model.joints, arm.joints):
            assert (read.type, read.parent, read.child) == (made.type, made.parent, made.child)
            np.testing.assert_array_equal(read.origin_xyz, made.origin_xyz)
            np.testing.assert_array_equal(read.origin_rpy, made.origin_rpy)
            np.testing.assert_allclose(read.axis, made.axis, atol=1e-15)
            assert (read.position_lower, read.position_upper) == (made.lower, made.upper)
            assert (read.max_velocity, read.max_effort) == (made.velocity, made.effort)
            assert model.link_masses[made.child] == made.mass
            assert model.moved_links[made.child] == made.name
        model.check_inertials()


def arm_text(joints='', links='<link name="a"/><link name="b"/>', extra=''):
    """A small URDF: ``links`` (a, b), ``joints`` (a revolute a->b) and ``extra`` elements."""
    joint = joints or (
        '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>'
        '<limit lower="-1" upper="1" effort="5" velocity="2"/></joint>'
    )
    return f'<robot name="bad">{links}{joint}{extra}</robot>'


def revolute(name, parent, child, limit='lower="-1" upper="1" effort="5" velocity="2"', more=''):
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
        f'<child link="{child}"/><limit {limit}/>{more}</joint>'
    )


BRANCHED_LINKS = '<link name="a"/><link name="b"/><link name="c"/>'
BRANCHED = revolute('j1', 'a', 'b') + revolute('j2', 'a', 'c')


@pytest.mark.parametrize(
    'text, tip, match',
    [
        ('<robot name="x"><link name="a">', '', r"bad\.urdf: not well-formed XML"),
        ('<model name="x"/>', '', r"root element must be <robot>, got <model>"),
        (
            arm_text(BRANCHED, BRANCHED_LINKS),
            '',
            r"tip_link is required; candidate tips: \['b', 'c'\]",
        ),
        (arm_text(BRANCHED, BRANCHED_LINKS), 'd', r"tip_link 'd' is not a link; candidate tips"),
        (
            arm_text(
                revolute('j1', 'a', 'b') + revolute('j2', 'b', 'c', more='<mimic joint="j1"/>'),
                BRANCHED_LINKS,
            ),
            '',
            r"joint 'j2' on the chain to 'c' mimics 'j1'",
        ),
        (
            arm_text(
                '<joint name="free" type="floating"><parent link="a"/><child link="b"/></joint>'
            ),
            '',
            r"joint 'free' is floating",
        ),
        (
            arm_text(
                '<joint name="slide" type="planar"><parent link="a"/><child link="b"/></joint>'
            ),
            '',
            r"joint 'slide' is planar",
        ),
        (
            arm_text('<joint name="j1" type="hinge"><parent link="a"/><child link="b"/></joint>'),
            '',
            r"joint 'j1' has type 'hinge'",
        ),
        (
            arm_text(
                '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>'
            ),
            '',
            r"joint 'j1': a revolute joint needs <limit>",
        ),
        (
            arm_text(revolute('j1', 'a', 'b', 'lower="1" upper="1" effort="5" velocity="2"')),
            '',
            r"joint 'j1': <limit lower> must be below upper, got 1.0 >= 1.0",
        ),
        (
            arm_text(revolute('j1', 'a', 'b', 'lower="-1" upper="1" effort="5" velocity="0"')),
            '',
            r"joint 'j1': <limit velocity> must be > 0, got 0.0",
        ),
        (
            arm_text(revolute('j1', 'a', 'b', 'lower="-1" upper="1" effort="5"')),
            '',
            r"joint 'j1': <limit> needs velocity",
        ),
        (
            arm_text(revolute('j1', 'a', 'b', 'lower="-1" upper="one" effort="5" velocity="2"')),
            '',
            r"joint 'j1': upper='one' must be a finite number",
        ),
        (
            arm_text(revolute('j1', 'a', 'b', more='<axis xyz="0 0 0"/>')),
            '',
            r"joint 'j1': axis xyz must not be zero",
        ),
        (
            arm_text(revolute('j1', 'a', 'b', more='<origin xyz="0 0"/>')),
            '',
            r"joint 'j1': xyz='0 0' must be three finite numbers",
        ),
        (arm_text(revolute('j1', 'a', 'z')), '', r"joint 'j1': <child link> 'z' is not a link"),
        (
            arm_text(revolute('j1', 'a', 'b') + revolute('j2', 'c', 'b'), BRANCHED_LINKS),
            '',
            r"link 'b' is the child of joints 'j1' and 'j2'",
        ),
        (
            arm_text(links=BRANCHED_LINKS),
            '',
            r"one root link \(no parent joint\), got \['a', 'c'\]",
        ),
        (
            arm_text(revolute('j1', 'a', 'b') + revolute('j1', 'b', 'c'), BRANCHED_LINKS),
            '',
            r"joint name 'j1' is used twice",
        ),
        (
            arm_text(links='<link name="a"/><link name="a"/><link name="b"/>'),
            '',
            r"link name 'a' is used twice",
        ),
        (
            arm_text(
                '<joint name="weld" type="fixed"><parent link="a"/><child link="b"/></joint>'
            ),
            '',
            r"the chain from 'a' to 'b' has no movable joint",
        ),
    ],
)
def test_a_bad_urdf_raises_one_error_naming_the_problem(text, tip, match):
    with pytest.raises(UrdfError, match=match) as caught:
        parse_urdf(text, tip, 'bad.urdf')
    assert str(caught.value).startswith('bad.urdf: ')


INERTIAL = (
    '<inertial><mass value="{}"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>'
)


@pytest.mark.parametrize(
    'links, match',
    [
        (
            f'<link name="a"/><link name="b"/><link name="c">{INERTIAL.format(1)}</link>',
            r"link 'b' \(moved by joint 'j1'\) has no <inertial>",
        ),
        (
            f'<link name="a"/><link name="b">{INERTIAL.format(1)}</link><link name="c"/>',
            r"link 'c' \(moved by joint 'j1'\) has no <inertial>",
        ),
        (
            f'<link name="a"/><link name="b">{INERTIAL.format(0)}</link>'
            f'<link name="c">{INERTIAL.format(0)}</link>',
            r"link 'b' \(the child of joint 'j1'\) has mass 0.0",
        ),
    ],
)
def test_a_link_the_simulator_moves_needs_an_inertial_and_a_joint_child_a_mass(links, match):
    tool = '<joint name="tool_joint" type="fixed"><parent link="b"/><child link="c"/></joint>'
    model = parse_urdf(arm_text(links=links, extra=tool), source='arm.urdf')
    assert model.tip_link == 'c'
    with pytest.raises(UrdfError, match=match):
        model.check_inertials()


def test_a_massless_frame_behind_a_fixed_joint_and_an_unmoved_root_are_fine_for_the_simulator():
    links = (
        f'<link name="a"/><link name="b">{INERTIAL.format(1)}</link>'
        f'<link name="c">{INERTIAL.format(0)}</link>'
    )
    tool = '<joint name="tool_joint" type="fixed"><parent link="b"/><child link="c"/></joint>'
    parse_urdf(arm_text(links=links, extra=tool)).check_inertials()


@settings(max_examples=20, deadline=None)
@given(arm=random_arms())
def test_pybullet_loads_a_random_arm_with_the_generated_joints(arm, tmp_path_factory):
    path = tmp_path_factory.mktemp('arm') / 'arm.urdf'
    path.write_text(arm.urdf)
    bullet = bullet_joints(path)
    for joint in arm.joints:
        kind, lower, upper, effort, velocity = bullet[joint.name]
        # PyBullet reads a continuous joint as revolute with no range (lower > upper).
        assert kind == ('revolute' if joint.type == 'continuous' else joint.type)
        assert (effort, velocity) == (joint.effort, joint.velocity)
        if joint.lower is not None:
            assert (lower, upper) == (joint.lower, joint.upper)


def test_the_model_is_immutable():
    model = load(IIWA)
    with pytest.raises(AttributeError):
        model.tip_link = 'lbr_iiwa_link_6'
    with pytest.raises(TypeError):
        model.link_masses['lbr_iiwa_link_7'] = 0.0
    with pytest.raises(ValueError):
        model.joints[0].axis[0] = 1.0
