"""CDR encoding of ``trajectory_msgs/msg/JointTrajectory`` straight from numpy arrays.

Building a 10 001-point ``JointTrajectory`` from Python message objects costs ~100 ms, almost all of it
creating the point objects. ``rclpy.Publisher.publish`` also accepts an already serialized message
(``bytes``), so the planner encodes the CDR itself: a fixed, documented encoding (OMG DDS-XTypes,
"XCDR version 1", little endian, as written by ``rmw_fastrtps_cpp`` and ``rmw_cyclonedds_cpp``), built
with vectorised numpy stores into one buffer. No private rosidl or rmw API is used.

The encoding rules used here:

* a 4-byte encapsulation header ``00 01 00 00`` (CDR, little endian), after which all alignment is
  counted from zero;
* every primitive is aligned to its own size (``uint32`` to 4, ``float64`` to 8);
* a string is ``uint32`` length (bytes including the terminating NUL), its bytes, then NUL;
* a sequence is a ``uint32`` element count followed by the elements; an empty sequence of ``float64``
  is not followed by alignment padding (Fast CDR aligns only before the first element).

Padding bytes are written as zeros. ``rclpy.serialization.serialize_message`` (rmw_fastrtps_cpp) leaves
its padding bytes uninitialised and returns a buffer sized by an upper-bound estimate, so its output has
arbitrary padding and trailing bytes; every byte that carries data is identical to the output of
:func:`encode_joint_trajectory` (``tests/test_cdr.py`` proves it on random messages of many shapes).
"""
import struct
from typing import NamedTuple

import numpy as np

ENCAPSULATION_CDR_LE = b'\x00\x01\x00\x00'
_NANOSECONDS = 1_000_000_000
_INT32_MAX = 2**31 - 1


def _align(offset, size):
    return offset + (-offset) % size


def split_seconds(seconds):
    """Split times in seconds into ``builtin_interfaces`` ``(sec, nanosec)``, rounding to 1 ns.

    Parameters
    ----------
    seconds : array_like, shape (m,)
        Non-negative times, seconds.

    Returns
    -------
    sec : ndarray of int64, shape (m,)
    nanosec : ndarray of int64, shape (m,)
        ``0 <= nanosec < 1e9``.
    """
    total = np.rint(np.asarray(seconds, dtype=float) * _NANOSECONDS).astype(np.int64)
    return np.divmod(total, _NANOSECONDS)


class _PointLayout(NamedTuple):
    """Byte offsets inside one ``JointTrajectoryPoint``, relative to the point's first byte."""

    count_offsets: tuple   # one per sequence field (positions, velocities, accelerations, effort)
    data_offsets: tuple    # offset of the first float64 of each sequence (meaningless when empty)
    time_offset: int       # time_from_start.sec; nanosec follows at + 4
    size: int              # bytes up to the next point's start


def _point_layout(phase, lengths):
    """Layout of one point that starts at an offset congruent to ``phase`` (0 or 4) modulo 8."""
    offset = phase
    count_offsets, data_offsets = [], []
    for length in lengths:
        offset = _align(offset, 4)
        count_offsets.append(offset - phase)
        offset += 4
        if length:
            offset = _align(offset, 8)
        data_offsets.append(offset - phase)
        offset += 8 * length
    offset = _align(offset, 4)
    time_offset = offset - phase
    offset += 8
    return _PointLayout(tuple(count_offsets), tuple(data_offsets), time_offset, offset - phase)


def _point_phases(first_phase, count, layouts):
    """Start offset modulo 8 of each of ``count`` points, the first at ``first_phase``.

    A point starts 4-aligned, so its phase is 0 or 4 and the next phase is a function of it; such a
    sequence over two states is periodic with period 1 or 2 from its second element on.
    """
    phases = np.empty(count, dtype=np.int64)
    phase = first_phase
    for k in range(min(count, 3)):
        phases[k] = phase
        phase = (phase + layouts[phase].size) % 8
    if count > 3:
        phases[3:] = phases[1:3][np.arange(count - 3) % 2]
    return phases


def _prefix(stamp, frame_id, joint_names, point_count):
    """Header, joint names and the points count: short, so plain ``struct`` packing."""
    parts = [struct.pack('<iI', *stamp)]
    offset = 8

    def put(data):
        nonlocal offset
        pad = (-offset) % 4  # every item here starts with a uint32
        parts.append(b'\x00' * pad + data)
        offset += pad + len(data)

    def string(text):
        data = text.encode('utf-8') + b'\x00'
        put(struct.pack('<I', len(data)) + data)

    string(frame_id)
    put(struct.pack('<I', len(joint_names)))
    for name in joint_names:
        string(name)
    put(struct.pack('<I', point_count))
    return b''.join(parts)


def encode_joint_trajectory(stamp, frame_id, joint_names, times, positions, velocities=None,
                            accelerations=None, effort=None):
    """Serialize a ``trajectory_msgs/msg/JointTrajectory`` to CDR bytes for ``Publisher.publish``.

    Parameters
    ----------
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``.
    frame_id : str
        ``header.frame_id``.
    joint_names : sequence of str, length dof
    times : ndarray, shape (m,)
        ``time_from_start`` of each point, seconds, >= 0 (rounded to 1 ns as :func:`split_seconds`).
    positions : ndarray, shape (m, dof)
        rad (or m for prismatic joints).
    velocities, accelerations, effort : ndarray, shape (m, dof), optional
        None leaves that field empty in every point.

    Returns
    -------
    bytes
        The serialized message, including the 4-byte encapsulation header.

    Raises
    ------
    ValueError
        If an array's shape disagrees with ``times`` and ``joint_names``, or a time is out of the
        ``int32`` seconds range of ``builtin_interfaces/Duration``.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1:
        raise ValueError(f"times must have shape (m,), got shape {times.shape}")
    if positions is None:
        raise ValueError("positions must be given, got None")
    count, dof = times.shape[0], len(joint_names)
    fields = []
    for name, values in (('positions', positions), ('velocities', velocities),
                         ('accelerations', accelerations), ('effort', effort)):
        if values is None:
            fields.append(None)
            continue
        values = np.asarray(values, dtype=float)
        if values.shape != (count, dof):
            raise ValueError(f"{name} must have shape ({count}, {dof}), got shape {values.shape}")
        fields.append(values)
    sec, nanosec = split_seconds(times)
    if count and (sec.min() < -_INT32_MAX - 1 or sec.max() > _INT32_MAX):
        raise ValueError(f"times must fit int32 seconds, got range [{times.min()}, {times.max()}] s")

    prefix = _prefix(stamp, frame_id, joint_names, count)
    lengths = tuple(0 if values is None else dof for values in fields)
    layouts = {phase: _point_layout(phase, lengths) for phase in (0, 4)}
    data_start = len(prefix)  # relative to the end of the encapsulation header; 4-aligned
    phases = _point_phases(data_start % 8, count, layouts)
    sizes = np.array([layouts[0].size, layouts[4].size], dtype=np.int64)[phases // 4]
    starts = data_start + np.cumsum(sizes) - sizes
    body_size = data_start + int(sizes.sum())

    # Buffer index 8 is data offset 0, so float64 stores at 8-aligned data offsets are aligned
    # in memory too; the encapsulation header sits in bytes 4..7 and bytes 0..3 are dropped.
    buffer = np.zeros(8 + _align(body_size, 8), dtype=np.uint8)
    buffer[4:8] = np.frombuffer(ENCAPSULATION_CDR_LE, dtype=np.uint8)
    buffer[8:8 + data_start] = np.frombuffer(prefix, dtype=np.uint8)
    body = buffer[8:]
    as_uint32, as_float64 = body.view('<u4'), body.view('<f8')
    is_phase4 = phases == 4
    columns = np.arange(dof)
    for index, values in enumerate(fields):
        count_at = starts + np.where(is_phase4, layouts[4].count_offsets[index],
                                     layouts[0].count_offsets[index])
        as_uint32[count_at // 4] = lengths[index]
        if values is not None and dof:
            data_at = starts + np.where(is_phase4, layouts[4].data_offsets[index],
                                        layouts[0].data_offsets[index])
            as_float64[(data_at // 8)[:, None] + columns] = values
    time_at = (starts + np.where(is_phase4, layouts[4].time_offset, layouts[0].time_offset)) // 4
    as_uint32[time_at] = sec.astype('<i4').view('<u4')
    as_uint32[time_at + 1] = nanosec
    return buffer[4:8 + body_size].tobytes()
