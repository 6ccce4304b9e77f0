"""Write the youBot arm URDF from the core's model numbers (``fivebfive_planner.core.kinematics``).

The committed ``urdf/youbot_arm.urdf`` of the planner package is this module's output; a test keeps
it current. Regenerate with (from ``ros2_ws/src/fivebfive_planner``)::

    python -m fivebfive_planner.robot.youbot_urdf > urdf/youbot_arm.urdf

Frames
------
Joint ``arm_joint_i`` turns about the z axis of DH frame i-1, so the URDF frame of ``arm_link_i``
is DH frame i-1 turned by ``theta_i``, and the fixed part of the DH step,
``Tz(d_i) Tx(a_i) Rx(alpha_i)``, becomes the origin of the next joint (or of the fixed
``tool_joint`` for i = 5). Joint zero is therefore DH zero and the ``tool`` link's frame is DH
frame 5: PyBullet's tool pose equals ``youbot_forward_kinematics(q)``. The model's centres of mass
and inertias, given in DH frame i, are mapped into the URDF frame of link i through the same fixed
transform.
"""

import sys
from typing import NamedTuple
from xml.sax.saxutils import quoteattr

import numpy as np

from ..core import DOF, YOUBOT

BASE_LINK = 'arm_base'
TOOL_LINK = 'tool'
TOOL_JOINT = 'tool_joint'
LINK_NAMES = tuple(f'arm_link_{i}' for i in range(1, DOF + 1))
# The tool frame is massless in the model; PyBullet needs a positive mass on every moving link.
TOOL_MASS = 1e-6
TOOL_INERTIA = 1e-12
LINK_RADIUS = 0.03
# The description's joint-5 flange, 130 mm beyond joint 4 along the wrist axis (where link 5
# starts).
JOINT_5_FLANGE = 0.130

COM_NOTES = (
    "CoM 14.89 mm out from the joint-1 axis towards the shoulder, 16.87 mm below the shoulder",
    "CoM 85.97 mm from joint 2 along the 155 mm upper arm",
    "CoM 71.07 mm from joint 3 along the 135 mm forearm",
    "CoM 50.19 mm from joint 4 along the wrist axis",
    "CoM 130 - 16.83 = 113.17 mm from joint 4 along the wrist axis "
    "(link 5 starts at the 130 mm flange)",
)


class UrdfJoint(NamedTuple):
    """One joint of the URDF: names and its origin, ``Tz(d) Tx(a) Rx(alpha)`` of a DH step."""

    name: str
    parent: str
    child: str
    translation: np.ndarray  # shape (3,), m
    rotation_x: float  # rad, the origin's only rotation


def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def dh_fixed_part(i):
    """The fixed step of DH joint i (0-based): translation (3,) and rotation (3, 3) of Tz Tx Rx."""
    return (np.array([YOUBOT.dh_a[i], 0.0, YOUBOT.dh_d[i]]), _rot_x(YOUBOT.dh_alpha[i]))


def link_inertial(i):
    """CoM (3,) and inertia tensor (3, 3) of link i (0-based) in its URDF frame.

    Parameters
    ----------
    i : int
        0-based link index.

    Returns
    -------
    com : ndarray, shape (3,)
        m.
    inertia : ndarray, shape (3, 3)
        About the CoM, kg m^2.
    """
    translation, rotation = dh_fixed_part(i)
    com = translation + rotation @ YOUBOT.link_coms[i]
    inertia = rotation @ np.diag(YOUBOT.link_inertias[i]) @ rotation.T
    return com, inertia


def arm_joints():
    """The URDF's joints in chain order: ``arm_joint_1`` ... ``arm_joint_5``, then ``tool_joint``.

    Each origin is the previous DH step's fixed part (the first is the identity); the revolute
    joints turn about their child link's z axis.

    Returns
    -------
    tuple of UrdfJoint
    """
    joints = []
    parent, translation, rotation_x = BASE_LINK, np.zeros(3), 0.0
    for i, (joint, link) in enumerate(zip(YOUBOT.joint_names, LINK_NAMES)):
        joints.append(UrdfJoint(joint, parent, link, translation, rotation_x))
        parent = link
        translation, _ = dh_fixed_part(i)
        rotation_x = float(YOUBOT.dh_alpha[i])
    joints.append(UrdfJoint(TOOL_JOINT, parent, TOOL_LINK, translation, rotation_x))
    return tuple(joints)


def joint_transforms(positions):
    """Parent-to-child transforms of the URDF's revolute joints, as ``/tf`` carries them.

    Parameters
    ----------
    positions : array_like, shape (m, 5)
        DH joint angles (rad), in ``arm_joint_1..5`` order.

    Returns
    -------
    translations : ndarray, shape (5, 3)
        Each joint's origin (m): fixed.
    quaternions : ndarray, shape (m, 5, 4)
        Each child link's orientation in its parent, ``(x, y, z, w)``.

    Notes
    -----
    The origin turns by ``Rx(alpha)``, the joint by ``Rz(q)``; their product as a quaternion is
    ``(sin(alpha/2) cos(q/2), -sin(alpha/2) sin(q/2), cos(alpha/2) sin(q/2),
    cos(alpha/2) cos(q/2))``. The fixed ``tool_joint`` is the last of :func:`arm_joints`.
    """
    revolute = arm_joints()[:DOF]
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != DOF:
        raise ValueError(f"positions must have shape (m, {DOF}), got {positions.shape}")
    half_alpha = np.array([joint.rotation_x for joint in revolute]) / 2
    sx, cx = np.sin(half_alpha), np.cos(half_alpha)
    sz, cz = np.sin(positions / 2), np.cos(positions / 2)
    quaternions = np.stack([sx * cz, -sx * sz, cx * sz, cx * cz], axis=-1)
    return np.array([joint.translation for joint in revolute]), quaternions


def _num(value):
    # Round-off below 1e-15 from the rotations is noise; print it as the exact zero it stands for.
    value = 0.0 if abs(value) < 1e-15 else float(value)
    return f"{value:.10g}"


def _vec(values):
    return ' '.join(_num(v) for v in values)


def _inertial(mass, com, inertia):
    return (
        f'    <inertial>\n'
        f'      <origin xyz="{_vec(com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_num(mass)}"/>\n'
        f'      <inertia ixx="{_num(inertia[0, 0])}" ixy="{_num(inertia[0, 1])}" '
        f'ixz="{_num(inertia[0, 2])}" iyy="{_num(inertia[1, 1])}" iyz="{_num(inertia[1, 2])}" '
        f'izz="{_num(inertia[2, 2])}"/>\n'
        f'    </inertial>\n'
    )


def _shape(geometry, xyz, rpy, material):
    """One primitive, as both visual and collision."""
    origin = f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'
    return (
        f'    <visual>\n      {origin}\n      <geometry>{geometry}</geometry>\n'
        f'      <material name={quoteattr(material)}/>\n    </visual>\n'
        f'    <collision>\n      {origin}\n      <geometry>{geometry}</geometry>\n'
        '    </collision>\n'
    )


def _cylinder(start, end, radius, material):
    """A cylinder from ``start`` to ``end`` (link frame, axis-aligned segments only)."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    axis = int(np.argmax(np.abs(end - start)))
    # URDF cylinders lie along z; turn them onto x or y.
    rpy = {0: (0.0, np.pi / 2, 0.0), 1: (np.pi / 2, 0.0, 0.0), 2: (0.0, 0.0, 0.0)}[axis]
    length = float(np.linalg.norm(end - start))
    return _shape(
        f'<cylinder radius="{_num(radius)}" length="{_num(length)}"/>',
        (start + end) / 2,
        rpy,
        material,
    )


def _link_shapes(i):
    """Primitive shapes along link i (0-based) in its URDF frame (joint i at the origin)."""
    a, d = YOUBOT.dh_a, YOUBOT.dh_d
    if i == 0:
        return _cylinder((0, 0, 0), (0, 0, d[0]), LINK_RADIUS * 1.3, 'orange') + _cylinder(
            (0, 0, d[0]), (a[0], 0, d[0]), LINK_RADIUS, 'orange'
        )
    if i in (1, 2):
        return _cylinder((0, 0, 0), (a[i], 0, 0), LINK_RADIUS, 'orange')
    # Links 4 and 5 share the wrist axis: DH z4, which is -y in link 4's frame and z in link 5's.
    if i == 3:
        return _cylinder((0, 0, 0), (0, -JOINT_5_FLANGE, 0), LINK_RADIUS * 0.9, 'orange')
    return _cylinder((0, 0, JOINT_5_FLANGE), (0, 0, d[4]), LINK_RADIUS * 0.8, 'grey')


def _joint(name, parent, child, translation, rotation_x, kind, limits=None):
    text = (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{_vec(translation)}" rpy="{_num(rotation_x)} 0 0"/>\n'
    )
    if limits is not None:
        lower, upper, effort, velocity = limits
        text += (
            f'    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{_num(lower)}" upper="{_num(upper)}" effort="{_num(effort)}" '
            f'velocity="{_num(velocity)}"/>\n'
            f'    <dynamics damping="0" friction="0"/>\n'
        )
    return text + '  </joint>\n'


def youbot_urdf():
    """The youBot arm URDF as a string (deterministic: same model numbers, same bytes)."""
    parts = [
        '<?xml version="1.0"?>\n',
        '<!-- GENERATED by `python -m fivebfive_planner.robot.youbot_urdf` from\n'
        '     fivebfive_planner.core.kinematics.YOUBOT; do not edit by hand.\n'
        '     KUKA youBot arm, kinematics of the paper\'s Table 1 (standard DH) with joint zero = '
        'DH zero:\n'
        '     each joint turns about z of DH frame i-1, its origin is the previous DH step\'s\n'
        '     Tz(d) Tx(a) Rx(alpha), and the tool link\'s frame is DH frame 5.\n'
        '     Limits: data-sheet ranges mapped into the DH zero (see the kinematics module), '
        'data-sheet\n'
        '     efforts (N m) and velocities (rad/s). Masses and principal inertias: data sheet; '
        'centres of\n'
        '     mass placed on the DH links at the published distance from their joint '
        '(lateral offsets\n'
        '     dropped), inertia axes by the rule "smallest moment about the long axis".\n'
        '     Shapes are primitives only (no meshes). -->\n',
        '<robot name="youbot_arm">\n',
        '  <material name="orange"><color rgba="1 0.55 0 1"/></material>\n',
        '  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>\n',
        '  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>\n',
        f'  <link name="{BASE_LINK}">\n'
        '    <!-- base plate, fixed to the world: its inertia never enters the dynamics -->\n',
        _inertial(YOUBOT.base_mass, (0.0, 0.0, -0.01), np.eye(3) * 1e-3),
        _shape('<box size="0.16 0.16 0.02"/>', (0.0, 0.0, -0.01), (0.0, 0.0, 0.0), 'black'),
        '  </link>\n',
    ]
    *revolute, tool = arm_joints()
    for i, joint in enumerate(revolute):
        limits = (
            YOUBOT.position_lower[i],
            YOUBOT.position_upper[i],
            YOUBOT.max_effort[i],
            YOUBOT.max_velocity[i],
        )
        parts.append(_joint(*joint, kind='revolute', limits=limits))
        com, inertia = link_inertial(i)
        parts += [
            f'  <link name="{joint.child}">\n    <!-- {COM_NOTES[i]} -->\n',
            _inertial(YOUBOT.link_masses[i], com, inertia),
            _link_shapes(i),
            '  </link>\n',
        ]
    parts += [
        _joint(*tool, kind='fixed'),
        f'  <link name="{TOOL_LINK}">\n'
        '    <!-- DH frame 5; a token mass, PyBullet needs one -->\n',
        _inertial(TOOL_MASS, np.zeros(3), np.eye(3) * TOOL_INERTIA),
        '  </link>\n',
        '</robot>\n',
    ]
    return ''.join(parts)


def main():
    """Print the URDF to stdout."""
    sys.stdout.write(youbot_urdf())


if __name__ == '__main__':
    main()
