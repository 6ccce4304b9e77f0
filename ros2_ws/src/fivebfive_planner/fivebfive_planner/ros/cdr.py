"""The project's one CDR writer: messages straight from numpy arrays and Python numbers.

``rclpy.Publisher.publish`` accepts an already serialized message (``bytes``), and building message
objects point by point is what makes large trajectories and fast state streams slow, so the
project encodes the CDR itself: a fixed, documented encoding (OMG DDS-XTypes, "XCDR version 1",
little endian, as written by ``rmw_fastrtps_cpp`` and ``rmw_cyclonedds_cpp``). No private rosidl
or rmw API is used.

The encoding rules, all applied by :class:`CdrLayout`:

* a 4-byte encapsulation header ``00 01 00 00`` (CDR, little endian), after which all alignment is
  counted from zero;
* every primitive is aligned to its own size (``uint32`` to 4, ``float64`` to 8);
* a string is ``uint32`` length (bytes including the terminating NUL), its bytes, then NUL;
* a sequence is a ``uint32`` element count followed by the elements; an empty sequence of
  ``float64`` is not followed by alignment padding (Fast CDR aligns only before the first element).

Padding bytes are written as zeros. A layout whose strings are known up front compiles to three
fast forms: the fixed bytes (:meth:`CdrLayout.template`), a numpy structured dtype placing the
variable fields, for many records or messages at once (:meth:`CdrLayout.dtype`), and a ``struct``
format packing one message in one call (:meth:`CdrLayout.struct`). The writers:

* :func:`encode_joint_trajectory` -- ``trajectory_msgs/JointTrajectory``: each point is a record
  of a structured dtype, so the whole trajectory is a handful of strided array assignments into
  one zeroed buffer;
* :class:`JointStateEncoder`, :class:`PointStampedEncoder`, :func:`encode_clock` --
  ``sensor_msgs/JointState``, ``geometry_msgs/PointStamped``, ``rosgraph_msgs/Clock``: one
  ``struct.pack`` of the numbers each;
* :func:`encode_tf_messages` -- ``tf2_msgs/TFMessage`` of many stamps at once.

``rclpy.serialization.serialize_message`` (rmw_fastrtps_cpp) leaves its padding bytes uninitialised
and returns a buffer sized by an upper-bound estimate, so its output has arbitrary padding and
trailing bytes; every byte that carries data is identical to these writers' output
(``tests/ros/test_cdr.py`` proves it, and reads every writer's bytes back with rclpy's
deserializer or compares them with rosbags' serializer).
"""

import functools
import struct

import numpy as np

ENCAPSULATION_CDR_LE = b'\x00\x01\x00\x00'
_NANOSECONDS = 1_000_000_000
_INT32_MAX = 2**31 - 1
# The primitives the writers use, by ``struct`` code (little endian, standard sizes).
_PRIMITIVES = {code: struct.Struct(f'<{code}') for code in 'bBhHiIqQfd'}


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


class CdrLayout:
    """A CDR layout, field by field: fixed bytes, and where each variable field goes.

    Add the fields in message order: variable numbers with :meth:`field`, fixed numbers (such as a
    sequence's count) with :meth:`number`, fixed strings with :meth:`string` and
    :meth:`strings`. Alignment padding is inserted as the CDR rules require.

    Parameters
    ----------
    start : int
        Offset of the first field from the end of the encapsulation header, where alignment
        counts from: 0 for a message; for a record inside one (a sequence element), its offset
        or that offset modulo 8.
    """

    def __init__(self, start=0):
        self._start = self._offset = start
        # ('fixed', bytes, is_padding) or ('field', name, code, count), in message order.
        self._items = []

    @property
    def size(self):
        """int: bytes from ``start`` to the end of the last field."""
        return self._offset - self._start

    def _pad(self, size):
        pad = (-self._offset) % size
        if pad:
            self._items.append(('fixed', bytes(pad), True))
            self._offset += pad

    def field(self, name, code, count=None):
        """A variable number of ``struct`` code ``code`` (``'i'``, ``'I'``, ``'d'``, ...).

        ``count`` given: an array of that many (an empty one takes no bytes and no alignment).
        """
        size = _PRIMITIVES[code].size
        if count != 0:
            self._pad(size)
        self._items.append(('field', name, code, count))
        self._offset += size * (1 if count is None else count)

    def number(self, code, value):
        """A fixed number of ``struct`` code ``code``, e.g. a sequence's element count."""
        data = _PRIMITIVES[code].pack(value)
        self._pad(len(data))
        self._items.append(('fixed', data, False))
        self._offset += len(data)

    def string(self, text):
        """A fixed string."""
        data = text.encode('utf-8') + b'\x00'
        self.number('I', len(data))
        self._items.append(('fixed', data, False))
        self._offset += len(data)

    def strings(self, texts):
        """A fixed ``sequence<string>``: its count, then each string."""
        self.number('I', len(texts))
        for text in texts:
            self.string(text)

    def template(self):
        """bytes, length :attr:`size`: the fixed bytes, zeros for padding and variable fields."""
        parts = []
        for kind, *item in self._items:
            if kind == 'fixed':
                parts.append(item[0])
            else:
                parts.append(bytes(_field_size(*item[1:])))
        return b''.join(parts)

    def dtype(self, base=0):
        """The variable fields as a numpy structured dtype over the layout's bytes.

        Parameters
        ----------
        base : int
            Bytes before ``start`` in each record (4 for the encapsulation header when the
            records are whole messages that begin with it).

        Returns
        -------
        numpy.dtype
            One field per :meth:`field` (shape ``(count,)`` when ``count`` is given), at its offset
            from ``start`` plus ``base``; ``itemsize`` ``base + size``. Bytes not covered by a
            field are fixed bytes or padding.
        """
        names, formats, offsets = [], [], []
        offset = base
        for kind, *item in self._items:
            if kind == 'fixed':
                offset += len(item[0])
                continue
            name, code, count = item
            names.append(name)
            formats.append(f'<{code}' if count is None else (f'<{code}', (count,)))
            offsets.append(offset)
            offset += _field_size(code, count)
        return np.dtype(
            {'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': base + self.size}
        )

    def struct(self):
        """A ``struct.Struct`` packing the layout, and its fixed runs.

        Returns
        -------
        packer : struct.Struct
            ``packer.pack(...)`` takes, in message order, each variable field's numbers and, in
            place of each run of fixed bytes between them, that run (one ``bytes`` argument).
            Runs of padding only are written by the format itself.
        constants : tuple of bytes
            The runs of fixed bytes, in order.
        """
        layout, constants = ['<'], []
        run, padding_only = b'', True

        def close_run():
            nonlocal run, padding_only
            if run:
                layout.append(f'{len(run)}x' if padding_only else f'{len(run)}s')
                if not padding_only:
                    constants.append(run)
            run, padding_only = b'', True

        for kind, *item in self._items:
            if kind == 'fixed':
                run += item[0]
                padding_only = padding_only and item[1]
            else:
                close_run()
                _, code, count = item
                layout.append(code if count is None else f'{count}{code}')
        close_run()
        return struct.Struct(''.join(layout)), tuple(constants)


def _field_size(code, count):
    return _PRIMITIVES[code].size * (1 if count is None else count)


def _stamped_layout(frame_id):
    """A ``std_msgs/Header``: variable ``sec`` and ``nanosec``, a fixed ``frame_id``."""
    layout = CdrLayout()
    layout.field('sec', 'i')
    layout.field('nanosec', 'I')
    layout.string(frame_id)
    return layout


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
    point = CdrLayout(start=phase)
    for field, length in zip(FIELDS, lengths):
        point.field(f'{field}_count', 'I')
        if length:
            point.field(field, 'd', length)
    point.field('sec', 'i')
    point.field('nanosec', 'I')
    return point.dtype()


@functools.lru_cache(maxsize=64)  # a publisher sends one frame and one set of joint names
def _prefix_packer(frame_id, joint_names):
    """Header, joint names and the points count: a packer of the stamp and the count."""
    prefix = _stamped_layout(frame_id)
    prefix.strings(joint_names)
    prefix.field('point_count', 'I')
    packer, (names,) = prefix.struct()
    return packer.pack, names


def _prefix(stamp, frame_id, joint_names, point_count):
    pack, names = _prefix_packer(frame_id, tuple(joint_names))
    return pack(*stamp, names, point_count)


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


class JointStateEncoder:
    """``sensor_msgs/JointState`` of fixed joint names, one ``struct.pack`` per message.

    Parameters
    ----------
    joint_names : sequence of str, length dof
    frame_id : str
        ``header.frame_id``.

    Attributes
    ----------
    encode : callable
        ``encode(stamp, positions, velocities, efforts) -> bytes``: ``stamp`` ``(sec, nanosec)``;
        sequences of dof floats each (rad, rad/s, N m).
    """

    def __init__(self, joint_names, frame_id=''):
        layout = _stamped_layout(frame_id)
        layout.strings(list(joint_names))
        for name in ('position', 'velocity', 'effort'):
            layout.number('I', len(joint_names))
            layout.field(name, 'd', len(joint_names))
        packer, constants = layout.struct()
        pack = packer.pack
        # The header's frame and the joint names with the position count; the other counts.
        names, velocity_count, effort_count = constants

        # A closure: its variables are found faster than attributes, once per state published.
        def encode(stamp, positions, velocities, efforts):
            return ENCAPSULATION_CDR_LE + pack(
                *stamp, names, *positions, velocity_count, *velocities, effort_count, *efforts
            )

        self.encode = encode


class PointStampedEncoder:
    """``geometry_msgs/PointStamped`` in a fixed frame, one ``struct.pack`` per message.

    Parameters
    ----------
    frame_id : str
        ``header.frame_id``.

    Attributes
    ----------
    encode : callable
        ``encode(stamp, point) -> bytes``: ``stamp`` ``(sec, nanosec)``; ``point`` (x, y, z).
    """

    def __init__(self, frame_id):
        layout = _stamped_layout(frame_id)
        layout.field('point', 'd', 3)
        packer, (frame,) = layout.struct()
        pack = packer.pack

        def encode(stamp, point):
            return ENCAPSULATION_CDR_LE + pack(*stamp, frame, *point)

        self.encode = encode


def _clock_packer():
    layout = CdrLayout()
    layout.field('sec', 'i')
    layout.field('nanosec', 'I')
    return layout.struct()[0].pack


_pack_clock = _clock_packer()


def encode_clock(stamp):
    """``rosgraph_msgs/Clock`` holding ``stamp`` ``(sec, nanosec)``, as CDR bytes."""
    return ENCAPSULATION_CDR_LE + _pack_clock(*stamp)


def encode_tf_messages(frames, stamps, translations, rotations):
    """``tf2_msgs/TFMessage`` CDR bytes of many stamps at once, one transform per frame pair.

    The frame names are the same in every message, so every message has one layout: fixed bytes
    (counts, names, padding) whose stamp and transform fields numpy fills for all messages
    together.

    Parameters
    ----------
    frames : sequence of (str, str)
        ``(header.frame_id, child_frame_id)`` of each transform.
    stamps : ndarray of int, shape (m,)
        Nanoseconds, >= 0, within ``int32`` seconds.
    translations : ndarray, shape (len(frames), 3) or (m, len(frames), 3)
        m: the same in every message, or one row per message (a prismatic joint's).
    rotations : ndarray, shape (m, len(frames), 4)
        Quaternions x, y, z, w.

    Returns
    -------
    list of bytes
        One message per stamp.
    """
    layout = CdrLayout()
    layout.number('I', len(frames))
    for j, (parent, child) in enumerate(frames):
        layout.field(f'sec{j}', 'i')
        layout.field(f'nanosec{j}', 'I')
        layout.string(parent)
        layout.string(child)
        layout.field(f'transform{j}', 'd', 7)
    template = np.frombuffer(ENCAPSULATION_CDR_LE + layout.template(), dtype=np.uint8)
    raw = np.tile(template, (len(stamps), 1))
    records = raw.view(layout.dtype(base=len(ENCAPSULATION_CDR_LE)))[:, 0]
    sec, nanosec = np.divmod(np.asarray(stamps, dtype=np.int64), _NANOSECONDS)
    translations = np.broadcast_to(translations, (len(stamps), len(frames), 3))
    for j in range(len(frames)):
        records[f'sec{j}'] = sec
        records[f'nanosec{j}'] = nanosec
        transform = records[f'transform{j}']  # a view, shape (m, 7)
        transform[:, :3] = translations[:, j]
        transform[:, 3:] = rotations[:, j]
    return [row.tobytes() for row in raw]
