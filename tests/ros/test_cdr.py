"""The project's CDR writer against rclpy's own serializer and deserializer, and rosbags'.

rmw_fastrtps_cpp's ``serialize_message`` leaves alignment padding uninitialised and sizes its
buffer by an upper-bound estimate, so the comparison for ``JointTrajectory`` is: every data byte
equal, padding bytes (found by an independent scalar walk of the CDR rules below) zero in our
output, and rclpy's deserializer reads our bytes back as exactly the same message. The state
messages are read back by rclpy's deserializer in every alignment case; ``TFMessage`` bytes equal
rosbags' serialization (which zeroes its padding) exactly.
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from fivebfive_planner.core import YOUBOT
from fivebfive_planner.robot.youbot_urdf import arm_joints, joint_transforms
from fivebfive_planner.ros.cdr import (
    JointStateEncoder,
    PointStampedEncoder,
    encode_clock,
    encode_joint_trajectory,
    encode_tf_messages,
    split_seconds,
)
from geometry_msgs.msg import PointStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

FIELDS = ('positions', 'velocities', 'accelerations', 'effort')
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
TYPES = TYPESTORE.types
TF_TYPE = 'tf2_msgs/msg/TFMessage'


def reference_padding_mask(message, size):
    """Which of the first ``size`` bytes are alignment padding.

    Walking the message field by field.
    """
    padding = np.zeros(size, dtype=bool)
    offset = 0  # relative to the end of the 4-byte encapsulation header

    def align(to):
        nonlocal offset
        while offset % to:
            padding[4 + offset] = True
            offset += 1

    def string(text):
        nonlocal offset
        align(4)
        offset += 4 + len(text.encode()) + 1

    offset += 8  # stamp: int32 + uint32
    string(message.header.frame_id)
    align(4)
    offset += 4
    for name in message.joint_names:
        string(name)
    align(4)
    offset += 4
    for point in message.points:
        for field in FIELDS:
            values = getattr(point, field)
            align(4)
            offset += 4
            if len(values):
                align(8)
                offset += 8 * len(values)
        align(4)
        offset += 8
    assert 4 + offset == size, f"walk ended at {4 + offset}, encoder wrote {size} bytes"
    return padding


def random_message(rng, dof, count, frame_id, present):
    times = np.cumsum(rng.uniform(1e-3, 2.0, count))
    sec, nanosec = split_seconds(times)
    message = JointTrajectory()
    message.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
    message.header.stamp.nanosec = int(rng.integers(0, 10**9))
    message.header.frame_id = frame_id
    # Names of varying length move every later offset.
    message.joint_names = [f"joint_{'x' * int(rng.integers(0, 9))}{i}" for i in range(dof)]
    arrays = {
        field: (rng.normal(scale=3.0, size=(count, dof)) if field in present else None)
        for field in FIELDS
    }
    for k in range(count):
        point = JointTrajectoryPoint(
            time_from_start=Duration(sec=int(sec[k]), nanosec=int(nanosec[k]))
        )
        for field, values in arrays.items():
            if values is not None:
                setattr(point, field, values[k].tolist())
        message.points.append(point)
    return message, times, arrays


# Shapes that move every later offset: joint count, point count (0 included), frame_id length
# (each residue mod 4 and 8), and which point fields are present (an empty float64 sequence has
# no alignment padding after it).
MESSAGE_SHAPES = st.tuples(
    st.integers(1, 8),
    st.sampled_from([0, 1, 2, 3]) | st.integers(4, 300),
    st.text(alphabet='abcdefgh_0123456789', max_size=40),
    st.sets(st.sampled_from(FIELDS[1:])).map(lambda extra: ('positions', *sorted(extra))),
    st.integers(0, 2**32 - 1),
)


@settings(max_examples=150, deadline=None)
@given(MESSAGE_SHAPES)
def test_encoding_matches_rclpy_serializer(shape):
    dof, count, frame_id, present, seed = shape
    message, times, arrays = random_message(
        np.random.default_rng(seed), dof, count, frame_id, present
    )
    encoded = encode_joint_trajectory(
        (message.header.stamp.sec, message.header.stamp.nanosec),
        frame_id,
        message.joint_names,
        times,
        arrays['positions'],
        arrays['velocities'],
        arrays['accelerations'],
        arrays['effort'],
    )

    assert_same_as_rclpy(message, encoded)


def assert_same_as_rclpy(message, encoded):
    reference = serialize_message(message)
    assert len(reference) >= len(encoded)
    ours = np.frombuffer(encoded, dtype=np.uint8)
    theirs = np.frombuffer(reference, dtype=np.uint8)[: len(encoded)]
    padding = reference_padding_mask(message, len(encoded))
    np.testing.assert_array_equal(ours[~padding], theirs[~padding])
    assert not ours[padding].any()
    assert deserialize_message(encoded, JointTrajectory) == message


def test_encoding_of_a_10_001_point_trajectory_matches_rclpy(rng):
    message, times, arrays = random_message(
        rng, 5, 10_001, '', ('positions', 'velocities', 'accelerations')
    )
    encoded = encode_joint_trajectory(
        (message.header.stamp.sec, message.header.stamp.nanosec),
        '',
        message.joint_names,
        times,
        arrays['positions'],
        arrays['velocities'],
        arrays['accelerations'],
    )
    assert_same_as_rclpy(message, encoded)


def test_split_seconds_rounds_to_the_nearest_nanosecond():
    sec, nanosec = split_seconds([0.0, 0.01 * 3, 1.9999999996, 2.5])
    np.testing.assert_array_equal(sec, [0, 0, 2, 2])
    np.testing.assert_array_equal(nanosec, [0, 30_000_000, 0, 500_000_000])


@pytest.mark.parametrize(
    'argument, bad, match',
    [
        ('positions', np.zeros((3, 4)), r"positions must have shape \(2, 5\), got shape \(3, 4\)"),
        (
            'velocities',
            np.zeros((2, 4)),
            r"velocities must have shape \(2, 5\), got shape \(2, 4\)",
        ),
        ('times', np.zeros((2, 1)), r"times must have shape \(m,\), got shape \(2, 1\)"),
    ],
)
def test_encoding_rejects_mismatched_shapes(argument, bad, match):
    arguments = {'times': np.array([0.0, 1.0]), 'positions': np.zeros((2, 5)), 'velocities': None}
    arguments[argument] = bad
    with pytest.raises(ValueError, match=match):
        encode_joint_trajectory((0, 0), '', [f'j{i}' for i in range(5)], **arguments)


def test_encoding_rejects_missing_positions():
    with pytest.raises(ValueError, match="positions must be given, got None"):
        encode_joint_trajectory((0, 0), '', ['j'], np.array([0.0]), None)


def test_encoding_rejects_times_beyond_int32_seconds():
    with pytest.raises(ValueError, match="times must fit int32 seconds"):
        encode_joint_trajectory((0, 0), '', ['j'], np.array([0.0, 2.0**31]), np.zeros((2, 1)))


# --- the state messages ---


@pytest.mark.parametrize(
    'names, frame_id',
    [
        (list(YOUBOT.joint_names), 'arm_base'),
        (['j'], ''),
        (['a' * k for k in range(1, 9)], 'frame_with_7'),
    ],
)
def test_state_messages_read_back_as_rclpy_deserializes_them(rng, names, frame_id):
    """Every alignment case of the names and frame: the CDR bytes are the messages."""
    stamp = (1_700_000_123, 999_999_999)
    values = [rng.normal(size=len(names)).tolist() for _ in range(3)]
    state = deserialize_message(JointStateEncoder(names).encode(stamp, *values), JointState)
    assert (state.header.stamp.sec, state.header.stamp.nanosec) == stamp
    assert state.header.frame_id == '' and list(state.name) == list(names)
    assert [list(state.position), list(state.velocity), list(state.effort)] == values
    point = deserialize_message(
        PointStampedEncoder(frame_id).encode(stamp, [0.1, -0.2, 0.3]), PointStamped
    )
    assert point.header.frame_id == frame_id
    assert (point.header.stamp.sec, point.header.stamp.nanosec) == stamp
    assert (point.point.x, point.point.y, point.point.z) == (0.1, -0.2, 0.3)
    clock = deserialize_message(encode_clock((3, 250_000_000)), Clock)
    assert clock.clock == Time(sec=3, nanosec=250_000_000)


# --- TFMessage ---


def rosbags_tf(joints, stamp, translations, quaternions):
    time = TYPES['builtin_interfaces/msg/Time'](
        sec=int(stamp // 1_000_000_000), nanosec=int(stamp % 1_000_000_000)
    )
    transforms = [
        TYPES['geometry_msgs/msg/TransformStamped'](
            header=TYPES['std_msgs/msg/Header'](stamp=time, frame_id=joint.parent),
            child_frame_id=joint.child,
            transform=TYPES['geometry_msgs/msg/Transform'](
                translation=TYPES['geometry_msgs/msg/Vector3'](*map(float, translations[j])),
                rotation=TYPES['geometry_msgs/msg/Quaternion'](*map(float, quaternions[j])),
            ),
        )
        for j, joint in enumerate(joints)
    ]
    return bytes(TYPESTORE.serialize_cdr(TYPES[TF_TYPE](transforms=transforms), TF_TYPE))


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    count=st.integers(1, 20),
    # Any chain prefix: frame names of other lengths move the fields' alignment.
    joints=st.integers(1, 6),
)
def test_tf_bytes_equal_rosbags_serialization(seed, count, joints):
    rng = np.random.default_rng(seed)
    chain = arm_joints()[:joints]
    translations, quaternions = joint_transforms(rng.uniform(-3, 3, (count, 5)))
    translations = np.resize(translations, (joints, 3))
    quaternions = np.resize(quaternions, (count, joints, 4))
    stamps = rng.integers(0, 2**31 * 1_000_000_000, count)  # int32 seconds, as the bridge's
    frames = [(joint.parent, joint.child) for joint in chain]
    encoded = encode_tf_messages(frames, stamps, translations, quaternions)
    assert len(encoded) == count
    for k in range(count):
        assert encoded[k] == rosbags_tf(chain, stamps[k], translations, quaternions[k])
