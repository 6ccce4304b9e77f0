"""The hand-written CDR encoder against rclpy's own serializer and deserializer.

rmw_fastrtps_cpp's ``serialize_message`` leaves alignment padding uninitialised and sizes its
buffer by an upper-bound estimate, so the comparison is: every data byte equal, padding bytes
(found by an independent scalar walk of the CDR rules below) zero in our output, and rclpy's
deserializer reads our bytes back as exactly the same message.
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from fivebfive_planner.ros.cdr import encode_joint_trajectory, split_seconds
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

FIELDS = ('positions', 'velocities', 'accelerations', 'effort')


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
