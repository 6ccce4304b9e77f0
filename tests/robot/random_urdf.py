"""A hypothesis strategy of random serial arms as URDF text, with what each was generated from.

``random_arms()`` draws 2-8 movable joints (revolute, continuous and prismatic, random axes,
origins, ranges and limits), a link of random mass and inertia behind each, sometimes a fixed
tool link at the end. Each example is a :class:`RandomArm`: the URDF and the :class:`ArmJoint`
list it was written from, so a test can check a parser, a planner or a simulator against the
generator. Ranges keep clear of +-pi and 0.3 m so random taught poses fit inside them.
"""

from typing import NamedTuple, Optional

import numpy as np
from hypothesis import strategies as st

JOINT_TYPES = ('revolute', 'continuous', 'prismatic')
MIN_JOINTS, MAX_JOINTS = 2, 8
ROOT_LINK = 'base_link'
TOOL_LINK = 'tool'
# The tool frame is nearly massless; PyBullet needs an <inertial> on every moving link.
TOOL_MASS, TOOL_INERTIA = 1e-3, 1e-6


class ArmJoint(NamedTuple):
    """One generated movable joint and the link it moves."""

    name: str
    type: str
    parent: str
    child: str
    origin_xyz: tuple  # m
    origin_rpy: tuple  # rad
    axis: tuple  # unit vector
    lower: Optional[float]  # rad or m; None for continuous
    upper: Optional[float]
    velocity: float  # rad/s or m/s
    effort: float  # N m or N
    mass: float  # kg, of the child link
    inertia: tuple  # (ixx, iyy, izz), kg m^2


class RandomArm(NamedTuple):
    """A generated arm: its URDF and what it was written from."""

    name: str
    urdf: str
    joints: tuple  # of ArmJoint, root to tip
    tip_link: str  # the tool link when there is one, else the last joint's child
    has_tool: bool


def _number(value):
    return repr(float(value))


def _vector(values):
    return ' '.join(_number(value) for value in values)


@st.composite
def unit_axes(draw):
    """A unit vector, either a signed coordinate axis or a random direction."""
    if draw(st.booleans()):
        axis = np.zeros(3)
        axis[draw(st.integers(0, 2))] = draw(st.sampled_from((-1.0, 1.0)))
        return tuple(axis)
    component = st.builds(
        lambda sign, size: sign * size, st.sampled_from((-1.0, 1.0)), st.floats(0.1, 1.0)
    )
    vector = np.array(draw(st.tuples(component, component, component)))
    return tuple(vector / np.linalg.norm(vector))


@st.composite
def arm_joints(draw, index, parent):
    """The ``index``-th joint, hung from link ``parent``."""
    kind = draw(st.sampled_from(JOINT_TYPES))
    if kind == 'revolute':
        lower = -draw(st.floats(0.5, 3.0))
        upper = draw(st.floats(0.5, 3.0))
    elif kind == 'prismatic':
        lower = -draw(st.floats(0.05, 0.3))
        upper = draw(st.floats(0.05, 0.3))
    else:
        lower = upper = None
    angle = st.floats(-np.pi, np.pi)
    return ArmJoint(
        name=f'joint_{index + 1}',
        type=kind,
        parent=parent,
        child=f'link_{index + 1}',
        origin_xyz=(0.0, 0.0, draw(st.floats(0.05, 0.5))),
        origin_rpy=draw(st.tuples(angle, angle, angle)),
        axis=draw(unit_axes()),
        lower=lower,
        upper=upper,
        velocity=draw(st.floats(0.5, 5.0)),
        effort=draw(st.floats(5.0, 200.0)),
        mass=draw(st.floats(0.1, 5.0)),
        inertia=draw(st.tuples(*[st.floats(1e-3, 0.1)] * 3)),
    )


def _inertial(mass, inertia):
    ixx, iyy, izz = inertia
    return (
        '    <inertial>\n      <origin xyz="0 0 0.05" rpy="0 0 0"/>\n'
        f'      <mass value="{_number(mass)}"/>\n'
        f'      <inertia ixx="{_number(ixx)}" ixy="0" ixz="0" iyy="{_number(iyy)}" iyz="0" '
        f'izz="{_number(izz)}"/>\n    </inertial>\n'
    )


def _link(name, mass, inertia):
    return (
        f'  <link name="{name}">\n'
        + _inertial(mass, inertia)
        + '    <visual><geometry><sphere radius="0.03"/></geometry></visual>\n  </link>\n'
    )


def _joint(joint):
    text = (
        f'  <joint name="{joint.name}" type="{joint.type}">\n'
        f'    <parent link="{joint.parent}"/>\n    <child link="{joint.child}"/>\n'
        f'    <origin xyz="{_vector(joint.origin_xyz)}" rpy="{_vector(joint.origin_rpy)}"/>\n'
        f'    <axis xyz="{_vector(joint.axis)}"/>\n'
    )
    bounds = (
        ''
        if joint.lower is None
        else f'lower="{_number(joint.lower)}" upper="{_number(joint.upper)}" '
    )
    return (
        text
        + f'    <limit {bounds}effort="{_number(joint.effort)}" '
        + f'velocity="{_number(joint.velocity)}"/>\n  </joint>\n'
    )


def arm_urdf(name, joints, has_tool):
    """The URDF text of a serial arm made of ``joints`` (and a fixed tool link if ``has_tool``)."""
    parts = ['<?xml version="1.0"?>\n', f'<robot name="{name}">\n']
    parts.append(_link(ROOT_LINK, 1.0, (0.01, 0.01, 0.01)))
    for joint in joints:
        parts += [_joint(joint), _link(joint.child, joint.mass, joint.inertia)]
    if has_tool:
        parts.append(
            f'  <joint name="tool_joint" type="fixed">\n'
            f'    <parent link="{joints[-1].child}"/>\n    <child link="{TOOL_LINK}"/>\n'
            '    <origin xyz="0 0 0.1" rpy="0 0 0"/>\n  </joint>\n'
            + _link(TOOL_LINK, TOOL_MASS, (TOOL_INERTIA,) * 3)
        )
    parts.append('</robot>\n')
    return ''.join(parts)


@st.composite
def random_arms(draw, min_joints=MIN_JOINTS, max_joints=MAX_JOINTS):
    """A :class:`RandomArm` with ``min_joints``..``max_joints`` movable joints."""
    count = draw(st.integers(min_joints, max_joints))
    joints, parent = [], ROOT_LINK
    for index in range(count):
        joint = draw(arm_joints(index, parent))
        joints.append(joint)
        parent = joint.child
    has_tool = draw(st.booleans())
    name = f'random_arm_{count}'
    return RandomArm(
        name=name,
        urdf=arm_urdf(name, joints, has_tool),
        joints=tuple(joints),
        tip_link=TOOL_LINK if has_tool else joints[-1].child,
        has_tool=has_tool,
    )
