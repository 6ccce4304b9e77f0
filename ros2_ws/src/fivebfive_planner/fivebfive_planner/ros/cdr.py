"""CDR encoding of ``trajectory_msgs/msg/JointTrajectory`` straight from numpy arrays.

Building a long ``JointTrajectory`` from Python message objects costs far more than planning it,
almost all of it creating one point object per sample. ``rclpy.Publisher.publish`` also accepts
an already serialized message (``bytes``), so the planner encodes the CDR itself: a fixed,
documented encoding (OMG DDS-XTypes, "XCDR version 1", little endian, as written by
``rmw_fastrtps_cpp`` and ``rmw_cyclonedds_cpp``): each point is a record of a numpy structured
dtype whose field offsets follow the CDR alignment rules, so the whole trajectory is a handful of
strided array assignments into one zeroed buffer. No private rosidl or rmw API is used.

The encoding rules used here:

* a 4-byte encapsulation header ``00 01 00 00`` (CDR, little endian), after which all alignment is
  counted from zero;
* every primitive is aligned to its own size (``uint32`` to 4, ``float64`` to 8);
* a string is ``uint32`` length (bytes including the terminating NUL), its bytes, then NUL;
* a sequence is a ``uint32`` element count followed by the elements; an empty sequence of
  ``float64`` is not followed by alignment padding (Fast CDR aligns only before the first element).

Padding bytes are written as zeros. ``rclpy.serialization.serialize_message`` (rmw_fastrtps_cpp)
leaves its padding bytes uninitialised and returns a buffer sized by an upper-bound estimate, so
its output has arbitrary padding and trailing bytes; every byte that carries data is identical to
the output of :func:`encode_joint_trajectory` (``tests/ros/test_cdr.py`` proves it on random
messages of many shapes).
"""

import functools
import struct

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


FIELDS = ('positions', 'velocities', 'accelerations', 'effort')


@functools.lru_cache(maxsize=64)  # few layouts (two phases, a few field sets): built once each
def _point_dtype(phase, lengths):
    """A numpy structured dtype laying out one ``JointTrajectoryPoint`` in CDR.

    Parameters
    ----------
    phase : {0, 4}
        The point's start offset modulo 8 (a point starts with a ``uint32``, so it is 4-aligned).
    lengths : tuple of int
        Number of values in each of :data:`FIELDS` (0 or the number of joints).

    Returns
    -------
    numpy.dtype
        Fields ``<name>_count`` (uint32) and ``<name>`` (float64, shape (length,)) for each
        non-empty array, then ``sec`` and ``nanosec``; ``itemsize`` is the distance to the next
        point. Bytes not covered by a field are alignment padding.

    Notes
    -----
    After the first non-empty array has been aligned to 8 the layout no longer depends on
    ``phase``, so the next point's phase is the same for both phases: every point but the first
    shares one layout, and its size is a multiple of 8.
    """
    names, formats, offsets = [], [], []
    offset = phase
    for field, length in zip(FIELDS, lengths):
        offset = _align(offset, 4)
        names.append(f'{field}_count'), formats.append('<u4'), offsets.append(offset - phase)
        offset += 4
        if length:
            offset = _align(offset, 8)
            names.append(field), formats.append(('<f8', (length,))), offsets.append(offset - phase)
            offset += 8 * length
    offset = _align(offset, 4)
    names += ['sec', 'nanosec']
    formats += ['<i4', '<u4']
    offsets += [offset - phase, offset + 4 - phase]
    return np.dtype(
        {'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': offset + 8 - phase}
    )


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


def encode_joint_trajectory(
    stamp,
    frame_id,
    joint_names,
    times,
    positions,
    velocities=None,
    accelerations=None,
    effort=None,
):
    """Serialize a ``trajectory_msgs/msg/JointTrajectory`` to CDR bytes for ``Publisher.publish``.

    Parameters
    ----------
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``.
    frame_id : str
        ``header.frame_id``.
    joint_names : sequence of str, length dof
    times : ndarray, shape (m,)
        ``time_from_start`` of each point, seconds, >= 0 (rounded to 1 ns as
        :func:`split_seconds`).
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
    for name, values in zip(FIELDS, (positions, velocities, accelerations, effort)):
        if values is None:
            fields.append(None)
            continue
        values = np.asarray(values, dtype=float)
        if values.shape != (count, dof):
            raise ValueError(f"{name} must have shape ({count}, {dof}), got shape {values.shape}")
        fields.append(values)
    sec, nanosec = split_seconds(times)
    if count and (sec.min() < -_INT32_MAX - 1 or sec.max() > _INT32_MAX):
        raise ValueError(
            f"times must fit int32 seconds, got range [{times.min()}, {times.max()}] s"
        )

    prefix = _prefix(stamp, frame_id, joint_names, count)
    lengths = tuple(0 if values is None else dof for values in fields)
    first = _point_dtype(len(prefix) % 8, lengths)  # offsets count from the end of the header
    rest = _point_dtype((len(prefix) + first.itemsize) % 8, lengths)
    body_size = len(prefix) + (first.itemsize + rest.itemsize * (count - 1) if count else 0)

    # Data offset 0 at buffer index 8, so float64 fields (8-aligned data offsets) are aligned in
    # memory too; the encapsulation header takes bytes 4..7 and bytes 0..3 are not sent.
    buffer = np.zeros(8 + body_size, dtype=np.uint8)  # zeros: the padding bytes
    buffer[4:8] = np.frombuffer(ENCAPSULATION_CDR_LE, dtype=np.uint8)
    buffer[8 : 8 + len(prefix)] = np.frombuffer(prefix, dtype=np.uint8)
    if count:
        start = 8 + len(prefix)
        records = [
            (buffer[start : start + first.itemsize].view(first), slice(0, 1)),
            (buffer[start + first.itemsize :].view(rest), slice(1, None)),
        ]
        for record, points in records:
            for field, values, length in zip(FIELDS, fields, lengths):
                record[f'{field}_count'] = length
                if length:
                    record[field] = values[points]
            record['sec'] = sec[points]
            record['nanosec'] = nanosec[points]
    return buffer[4:].tobytes()
