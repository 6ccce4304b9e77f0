"""The bridge's tf and tf_static: every URDF link's transform, consistent with tool_position.

A subscriber of both (tf_static joining late, as a tf listener started after the bridge does)
sees each fixed URDF joint once on tf_static and each movable one in every tf message, so every
link but the root is the child of exactly one transform with the URDF's parent; every tf message
carries a joint_states stamp; and chaining the transforms from the root link to the tip link
gives the tool_position of the same stamp, while the arm moves. The URDF is read here with the
standard library, apart from the code under test; the youBot (one fixed joint, the tool frame)
and the Panda (fixed joints and prismatic fingers off the chain).
"""

import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from bridge_harness import spin_until, status_stamp
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.robot.files import shipped_joint_limits
from fivebfive_planner.ros.qos import STATE_CLIENT_QOS, TF_STATIC_QOS
from motions import rest_to_rest
from scipy.spatial.transform import Rotation
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

PANDA = Path(pybullet_data.getDataPath()) / 'franka_panda' / 'panda.urdf'
# Bridge parameters and a pose to move to.
ARMS = {
    'youbot': ({}, np.asarray(YOUBOT.candle_positions) + [0.4, -0.3, 0.3, -0.4, 0.5]),
    'panda': (
        {
            'urdf_path': str(PANDA),
            'tip_link': 'panda_hand',
            'joint_limits_file': str(shipped_joint_limits('panda')),
        },
        np.array([0.3, -0.3, 0.2, -1.0, 0.2, 0.8, 0.3]),
    ),
}
MOVE = 2.0  # s
# m: the simulator's own link frames, but PyBullet's carry round-off of single precision (1e-8 m
# seen), and tf_static's fixed transforms were taken at another pose.
TOLERANCE = 1e-6


def urdf_joints(text):
    """``{child link: (parent link, fixed?)}`` of every URDF joint."""
    return {
        joint.find('child').get('link'): (
            joint.find('parent').get('link'),
            joint.get('type') == 'fixed',
        )
        for joint in ElementTree.fromstring(text).findall('joint')
    }


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def latest(messages):
    """The newest stamp (ns) of tool_position or tf messages received."""
    last = messages[-1]
    return stamp_ns((last.transforms[0] if isinstance(last, TFMessage) else last).header.stamp)


def frames(msg):
    """``{child: (parent, translation (3,), rotation)}`` of a TFMessage; each child once."""
    children = [t.child_frame_id for t in msg.transforms]
    assert len(children) == len(set(children)), children
    return {
        t.child_frame_id: (
            t.header.frame_id,
            np.array([t.transform.translation.x, t.transform.translation.y,
                      t.transform.translation.z]),
            Rotation.from_quat([t.transform.rotation.x, t.transform.rotation.y,
                                t.transform.rotation.z, t.transform.rotation.w]),
        )
        for t in msg.transforms
    }  # fmt: skip


def origin_in_root(link, root, tree):
    """``link``'s origin in ``root``'s frame, chaining the transforms of ``tree`` (m)."""
    position = np.zeros(3)
    while link != root:
        parent, translation, rotation = tree[link]
        position = translation + rotation.apply(position)
        link = parent
    return position


def move_msg(names, start, goal):
    times, positions, velocities, accelerations = rest_to_rest(start, goal, MOVE)
    msg = JointTrajectory(joint_names=list(names))
    for t, q, v, a in zip(times, positions, velocities, accelerations):
        point = JointTrajectoryPoint(
            positions=q.tolist(), velocities=v.tolist(), accelerations=a.tolist()
        )
        point.time_from_start.sec, point.time_from_start.nanosec = divmod(round(t * 1e9), 10**9)
        msg.points.append(point)
    return msg


@pytest.mark.parametrize('arm', ARMS)
def test_tf_carries_every_link_consistent_with_tool_position(harness_factory, arm):
    overrides, goal = ARMS[arm]
    harness = harness_factory(overrides=overrides)
    model = harness.node.settings.robot.model
    joints = urdf_joints(harness.node.settings.robot.urdf)
    moving = {child for child, (_, fixed) in joints.items() if not fixed}
    tf, tf_static = [], []
    harness.client.create_subscription(TFMessage, 'tf', tf.append, STATE_CLIENT_QOS)
    harness.client.create_subscription(TFMessage, 'tf_static', tf_static.append, TF_STATIC_QOS)
    spin_until(harness.executor, lambda: tf and tf_static)

    state = harness.states[-1]
    start = [state.position[list(state.name).index(name)] for name in model.joint_names]
    status = harness.send(move_msg(model.joint_names, start, goal))
    assert status.level == status.OK, status.message
    end = stamp_ns(status_stamp(harness, harness.wait_for_reports(1)[0]))
    for stream in (harness.tools, tf):
        spin_until(harness.executor, lambda s=stream: latest(s) >= end)

    assert len(tf_static) == 1
    static = frames(tf_static[0])
    assert set(static) == set(joints) - moving
    tools = {stamp_ns(tool.header.stamp): tool.point for tool in harness.tools}
    state_stamps = {stamp_ns(state.header.stamp) for state in harness.states}
    checked = []
    for msg in tf:
        tree = frames(msg)
        assert set(tree) == moving
        assert {child: tree[child][0] for child in tree} == {c: joints[c][0] for c in moving}
        stamps = {stamp_ns(t.header.stamp) for t in msg.transforms}
        assert len(stamps) == 1, stamps
        stamp = stamps.pop()
        # (A tf message may arrive before the joint_states of its stamp: another reader.)
        assert stamp in state_stamps or stamp > max(state_stamps), stamp
        if stamp in tools:
            tool = tools[stamp]
            tip = origin_in_root(model.tip_link, model.root_link, {**static, **tree})
            assert np.abs(tip - [tool.x, tool.y, tool.z]).max() < TOLERANCE, (stamp, tip, tool)
            checked.append(tip)
    # tf's writer keeps the newest 100 (tf2's QoS): a lagging reader may miss some, not the move.
    assert len(checked) >= 50
    assert np.ptp(np.array(checked), axis=0).max() > 0.05
