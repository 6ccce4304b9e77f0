"""Messages <-> numpy for the planner node.

This is the only module that reads or writes message fields.

Incoming ``JointTrajectory`` waypoints are validated here, once, with errors that name the field,
the point index and the value (``points[3].positions[1] = nan``); the core then receives plain
arrays.
Outgoing trajectories are built either as CDR bytes (:func:`to_joint_trajectory_cdr`, fast) or as a
message object (:func:`to_joint_trajectory_msg`, for callers that need one).
A follower's acceptance rules travel as key/values of one ``DiagnosticStatus``
(:func:`follower_contract_status`, which the bridge publishes, and
:func:`acceptance_rules_from_status`, which the planner reads), both here so the keys are
written once.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from fivebfive_planner.core import AcceptanceRules, State, Trajectory, make_hermite
from fivebfive_planner.ros.cdr import encode_joint_trajectory, split_seconds

_NANOSECONDS = 1_000_000_000

_POINT_ARRAYS = ('positions', 'velocities', 'accelerations', 'effort')
# The follower contract's keys: one per scalar rule, one per per-joint rule and joint.
_CONTRACT_SCALARS = ('start_tolerance', 'start_velocity_tolerance', 'max_points', 'max_duration')
_CONTRACT_PER_JOINT = ('position_lower', 'position_upper', 'max_velocity', 'max_acceleration')


@dataclass(frozen=True)
class Waypoints:
    """A validated waypoint request, in the configured joint order.

    Attributes
    ----------
    times : ndarray, shape (n,), or None
        ``time_from_start`` of each waypoint (s), strictly increasing; None when all were zero
        (the planner assigns times from the limits).
    positions : ndarray, shape (n, dof)
        rad, columns in the configured ``joint_names`` order.
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``; ``(0, 0)`` means "start on receipt".
    frame_id : str
    ignored_fields : tuple of str
        Point fields that were given (correctly sized) but that the planner does not use, e.g.
        ``('velocities',)``.
    """

    times: Optional[np.ndarray]
    positions: np.ndarray
    stamp: tuple
    frame_id: str
    ignored_fields: tuple


def seconds(stamp):
    """A ``builtin_interfaces`` Time or Duration (or ``(sec, nanosec)``) in seconds, as float."""
    sec, nanosec = (stamp.sec, stamp.nanosec) if hasattr(stamp, 'sec') else stamp
    return sec + nanosec * 1e-9


def joint_order(names, expected):
    """Index into ``names`` of each ``expected`` joint.

    The message's joints reordered to the node's.

    Raises ``ValueError`` for empty, duplicate, missing or unexpected names, naming them.
    """
    if not names:
        raise ValueError(
            f"joint_names is empty; expected the joints {list(expected)} in any order"
        )
    first_index = {}
    for i, name in enumerate(names):
        if name in first_index:
            raise ValueError(
                f"joint_names[{i}] = {name!r} duplicates joint_names[{first_index[name]}]"
            )
        first_index[name] = i
    missing = [name for name in expected if name not in first_index]
    unexpected = [name for name in names if name not in expected]
    if missing or unexpected:
        raise ValueError(
            f"joint_names {list(names)} are not the configured joints {list(expected)}: "
            f"missing {missing}, unexpected {unexpected}"
        )
    return [first_index[name] for name in expected]


def stacked_point_field(points, field, dof, allow_empty):
    """One point field of every point as an array.

    Shape (n, dof), or None when empty in all points.

    Raises ``ValueError`` naming the first point whose size is wrong or whose values are not
    finite.
    """
    sizes = np.fromiter(
        (len(getattr(point, field)) for point in points), dtype=np.int64, count=len(points)
    )
    allowed = (sizes == dof) | ((sizes == 0) & allow_empty)
    wrong = np.flatnonzero(~allowed)
    if wrong.size:
        k = int(wrong[0])
        expected = f"0 or {dof}" if allow_empty else f"{dof}"
        raise ValueError(
            f"points[{k}].{field} has {sizes[k]} values, expected {expected} (one per joint)"
        )
    if not sizes.any():
        return None
    given = np.flatnonzero(sizes)
    values = np.frombuffer(
        b''.join([getattr(points[k], field).tobytes() for k in given]), dtype=np.float64
    ).reshape(len(given), dof)
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        row, column = bad[0]
        raise ValueError(f"points[{given[row]}].{field}[{column}] = {values[row, column]}")
    if given.size == len(points):
        return values
    full = np.zeros((len(points), dof))
    full[given] = values
    return full


def point_times(points):
    """``time_from_start`` of every point (s), as ``builtin_interfaces/Duration`` defines it.

    Raises ``ValueError`` naming the point and the value when a ``nanosec`` is not below 1e9 (an
    un-normalised duration) or a time is negative.

    Returns
    -------
    ndarray, shape (len(points),)
    """
    count = len(points)
    sec = np.fromiter((point.time_from_start.sec for point in points), dtype=np.int64, count=count)
    nanosec = np.fromiter(
        (point.time_from_start.nanosec for point in points), dtype=np.int64, count=count
    )
    unnormalised = np.flatnonzero(nanosec >= _NANOSECONDS)
    if unnormalised.size:
        k = int(unnormalised[0])
        raise ValueError(
            f"points[{k}].time_from_start.nanosec = {nanosec[k]} is not below 1e9 "
            f"(builtin_interfaces/Duration; sec = {sec[k]})"
        )
    times = sec + nanosec * 1e-9
    negative = np.flatnonzero(times < 0)
    if negative.size:
        k = int(negative[0])
        raise ValueError(f"points[{k}].time_from_start = {times[k]:.9g} s is negative")
    return times


def check_strictly_increasing(times):
    """Raise ``ValueError`` naming the first point whose time is not after the one before."""
    stalled = np.flatnonzero(np.diff(times) <= 0)
    if stalled.size:
        k = int(stalled[0]) + 1
        raise ValueError(
            f"points[{k}].time_from_start = {times[k]:.9g} s is not after "
            f"points[{k - 1}].time_from_start = {times[k - 1]:.9g} s (must strictly increase)"
        )


def stamp_from_header(header):
    """``header.stamp`` as ``(sec, nanosec)``, refusing an un-normalised ``nanosec`` (>= 1e9)."""
    sec, nanosec = header.stamp.sec, header.stamp.nanosec
    if nanosec >= _NANOSECONDS:
        raise ValueError(
            f"header.stamp.nanosec = {nanosec} is not below 1e9 "
            f"(builtin_interfaces/Time; sec = {sec})"
        )
    return sec, nanosec


def _waypoint_times(points):
    """``time_from_start`` of every waypoint (s), or None when all are zero (assigned later)."""
    times = point_times(points)
    zero = times == 0
    if zero.all():
        return None
    late_zeros = np.flatnonzero(zero[1:]) + 1
    if late_zeros.size:
        k, timed = int(late_zeros[0]), int(np.argmax(~zero))
        raise ValueError(
            f"points[{k}].time_from_start = 0 s but points[{timed}].time_from_start = "
            f"{times[timed]:.9g} s: time_from_start must be zero in every point (times assigned "
            "from the limits) or in none but the first"
        )
    check_strictly_increasing(times)
    return times


def waypoints_for_settings(msg, settings):
    """:func:`waypoints_from_msg` with the joints, ranges and size limit of the node's settings.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
    settings : fivebfive_planner.node.settings.PlannerSettings

    Returns
    -------
    Waypoints
    """
    return waypoints_from_msg(
        msg,
        settings.joint_names,
        settings.position_lower,
        settings.position_upper,
        settings.max_waypoints,
    )


def waypoints_from_msg(msg, joint_names, position_lower, position_upper, max_waypoints):
    """Validate a ``trajectory_msgs/JointTrajectory`` of waypoints and convert it to arrays.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
    joint_names : sequence of str, length dof
        The configured joints; ``msg.joint_names`` must be exactly these, in any order.
    position_lower, position_upper : ndarray, shape (dof,)
        Joint ranges (rad) in ``joint_names`` order; every waypoint must lie inside.
    max_waypoints : int
        Largest accepted number of points.

    Returns
    -------
    Waypoints

    Raises
    ------
    ValueError
        One rule per message: names the field, the point index and the offending value.
    """
    dof = len(joint_names)
    order = joint_order(list(msg.joint_names), list(joint_names))
    points = msg.points
    if not points:
        raise ValueError("points is empty; need at least one waypoint")
    if len(points) > max_waypoints:
        raise ValueError(
            f"points has {len(points)} waypoints, more than max_waypoints = {max_waypoints}"
        )
    stacked = {
        field: stacked_point_field(points, field, dof, allow_empty=field != 'positions')
        for field in _POINT_ARRAYS
    }
    times = _waypoint_times(points)
    positions = stacked['positions'][:, order]
    outside = (positions < position_lower) | (positions > position_upper)
    if outside.any():
        k, j = (int(i) for i in np.argwhere(outside)[0])
        raise ValueError(
            f"points[{k}].positions[{order[j]}] = {positions[k, j]:.9g} rad is outside the range "
            f"[{position_lower[j]:.9g}, {position_upper[j]:.9g}] rad of joint {joint_names[j]!r}"
        )
    ignored = tuple(
        field for field in ('velocities', 'accelerations', 'effort') if stacked[field] is not None
    )
    return Waypoints(
        times,
        positions,
        stamp_from_header(msg.header),
        msg.header.frame_id,
        ignored,
    )


@dataclass(frozen=True)
class CommandTimeline:
    """A trajectory follower's command from ``stamp`` on (the bridge's ``commanded_trajectory``).

    Attributes
    ----------
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``: the time of ``trajectory``'s t = 0, in the
        follower's stamp time base.
    trajectory : Trajectory
        The command, t in s from ``stamp``: the quintic Hermite interpolant of the message's points
        (the follower's command exactly), holding the last position at rest after them (and the
        first one before them).
    holds_still : bool
        Whether the follower holds still at one position from :attr:`stamp` on (one point): then
        its state is the same whatever clock reads the timeline.
    """

    stamp: tuple
    trajectory: Trajectory
    holds_still: bool = False

    def seconds_after_stamp(self, stamp):
        """Seconds from :attr:`stamp` to ``stamp`` (``(sec, nanosec)`` or a Time), exact in ns."""
        sec, nanosec = (stamp.sec, stamp.nanosec) if hasattr(stamp, 'sec') else stamp
        nanoseconds = (sec - self.stamp[0]) * _NANOSECONDS + (nanosec - self.stamp[1])
        return nanoseconds * 1e-9

    def state_at(self, stamp):
        """The commanded State (fields shape (dof,)) at ``stamp``, ``(sec, nanosec)`` or a Time.

        Before :attr:`stamp` the message says nothing: raises ValueError.
        """
        offset = self.seconds_after_stamp(stamp)
        if offset < 0:
            raise ValueError(
                f"stamp {seconds(stamp):.9f} s is {-offset:.9g} s before the command timeline's "
                f"stamp {seconds(self.stamp):.9f} s: the timeline does not reach back there"
            )
        return self.trajectory.state(offset)


def command_timeline_from_msg(msg, joint_names):
    """Read a ``commanded_trajectory`` message (``trajectory_msgs/JointTrajectory``).

    The bridge publishes its command from ``header.stamp`` on as points whose quintic Hermite
    interpolant (:func:`~fivebfive_planner.core.hermite.make_hermite`) is that command; one point
    means holding still there.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
        Positions, velocities and accelerations in every point.
    joint_names : sequence of str, length dof
        The configured joints; ``msg.joint_names`` must be exactly these, in any order.

    Returns
    -------
    CommandTimeline
        Columns in ``joint_names`` order.

    Raises
    ------
    ValueError
        Naming the field, point and value: joint names, no points, a missing or non-finite field,
        un-normalised or decreasing times, a single point that is not at rest.
    """
    order = joint_order(list(msg.joint_names), list(joint_names))
    stamp = stamp_from_header(msg.header)
    points = msg.points
    if not points:
        raise ValueError("points is empty: a command timeline has at least one point")
    times = point_times(points)
    check_strictly_increasing(times)
    dof = len(order)
    q, v, a = (
        stacked_point_field(points, field, dof, allow_empty=False)[:, order]
        for field in ('positions', 'velocities', 'accelerations')
    )
    if len(points) == 1:
        moving = np.flatnonzero((v[0] != 0) | (a[0] != 0))
        if moving.size:
            j = order[int(moving[0])]
            raise ValueError(
                f"points[0] is the only point (holding still) but its velocities[{j}] = "
                f"{points[0].velocities[j]} and accelerations[{j}] = "
                f"{points[0].accelerations[j]} are not both zero"
            )
        # Held: any span with the same state at rest at both ends is the constant.
        times, q, v, a = (np.concatenate([x, x]) for x in (times, q, v, a))
        times[1] += 1.0
    return CommandTimeline(stamp, make_hermite(times, q, v, a), holds_still=len(points) == 1)


def joint_state_from_msg(msg, joint_names):
    """The configured joints' measured state from a ``sensor_msgs/JointState``.

    Other joints are ignored.

    Parameters
    ----------
    msg : sensor_msgs.msg.JointState
    joint_names : sequence of str, length dof

    Returns
    -------
    State
        Positions (rad) and velocities (rad/s; zero when the message has none), in
        ``joint_names`` order, each shape (dof,); accelerations zero (a measurement has none).

    Raises
    ------
    ValueError
        When ``position`` (or a non-empty ``velocity``) and ``name`` differ in size, a configured
        joint is missing, or a value is not finite.
    """
    names = list(msg.name)
    index = {name: i for i, name in enumerate(names)}
    missing = [name for name in joint_names if name not in index]
    if missing:
        raise ValueError(f"joint_states has no position for {missing}")
    columns = [index[name] for name in joint_names]
    fields = []
    for field in ('position', 'velocity'):
        values = getattr(msg, field)
        if field == 'velocity' and not len(values):
            fields.append(np.zeros(len(columns)))
            continue
        if len(values) != len(names):
            raise ValueError(
                f"joint_states has {len(names)} names but {len(values)} values in {field}"
            )
        selected = np.asarray(values, dtype=float)[columns]
        bad = np.flatnonzero(~np.isfinite(selected))
        if bad.size:
            raise ValueError(
                f"joint_states {field}[{columns[bad[0]]}] = {selected[bad[0]]} "
                f"({joint_names[bad[0]]!r})"
            )
        fields.append(selected)
    return State(*fields, np.zeros(len(columns)))


def joint_state_from_cdr(serialized, joint_names):
    """:func:`joint_state_from_msg` of a serialized ``sensor_msgs/JointState`` (bytes)."""
    return joint_state_from_msg(deserialize_message(serialized, JointState), joint_names)


def to_joint_trajectory_cdr(stamp, frame_id, joint_names, samples):
    """The planned trajectory as serialized ``JointTrajectory`` bytes, for ``Publisher.publish``.

    Parameters
    ----------
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``.
    frame_id : str
    joint_names : sequence of str, length dof
    samples : fivebfive_planner.core.Samples
        ``times`` shape (m,) (s), ``positions``, ``velocities``, ``accelerations`` shape (m, dof).

    Returns
    -------
    bytes
        CDR, identical in content to serializing :func:`to_joint_trajectory_msg`'s message.
    """
    return encode_joint_trajectory(
        stamp,
        frame_id,
        joint_names,
        samples.times,
        samples.positions,
        samples.velocities,
        samples.accelerations,
    )


def trajectory_payload(planned, frame_id, settings):
    """The planned trajectory as ``publish()`` takes it, by ``settings.publish_mode``.

    CDR bytes (:func:`to_joint_trajectory_cdr`) or a message (:func:`to_joint_trajectory_msg`)
    of ``planned`` (a ``policy.Plan``) in ``settings.joint_names`` order.
    """
    convert = (
        to_joint_trajectory_cdr if settings.publish_mode == 'cdr' else to_joint_trajectory_msg
    )
    return convert(planned.stamp, frame_id, settings.joint_names, planned.samples)


def to_joint_trajectory_msg(stamp, frame_id, joint_names, samples):
    """The planned trajectory as a ``trajectory_msgs/JointTrajectory`` message object.

    Same parameters as :func:`to_joint_trajectory_cdr`. Its cost grows with one Python object per
    point; prefer the CDR bytes for publishing long trajectories.
    """
    msg = JointTrajectory()
    msg.header.stamp = Time(sec=int(stamp[0]), nanosec=int(stamp[1]))
    msg.header.frame_id = frame_id
    msg.joint_names = list(joint_names)
    sec, nanosec = split_seconds(samples.times)
    msg.points = [
        JointTrajectoryPoint(
            positions=q, velocities=v, accelerations=a, time_from_start=Duration(sec=s, nanosec=ns)
        )
        for q, v, a, s, ns in zip(
            samples.positions.tolist(),
            samples.velocities.tolist(),
            samples.accelerations.tolist(),
            sec.tolist(),
            nanosec.tolist(),
        )
    ]
    return msg


def to_waypoints_msg(joint_names, times, positions, stamp=(0, 0), frame_id=''):
    """A ``trajectory_msgs/JointTrajectory`` of waypoints, as clients send them to the planner.

    Parameters
    ----------
    joint_names : sequence of str, length dof
    times : array_like, shape (n,)
        ``time_from_start`` of each waypoint (s), >= 0; all zero to let the planner assign them.
    positions : array_like, shape (n, dof)
        rad, columns in ``joint_names`` order.
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``; ``(0, 0)`` means "start on receipt".
    frame_id : str

    Returns
    -------
    trajectory_msgs.msg.JointTrajectory
        Velocities and accelerations empty: the planner chooses them.
    """
    msg = JointTrajectory()
    msg.header.stamp = Time(sec=int(stamp[0]), nanosec=int(stamp[1]))
    msg.header.frame_id = frame_id
    msg.joint_names = list(joint_names)
    sec, nanosec = split_seconds(times)
    msg.points = [
        JointTrajectoryPoint(positions=q, time_from_start=Duration(sec=s, nanosec=ns))
        for q, s, ns in zip(
            np.asarray(positions, dtype=float).tolist(), sec.tolist(), nanosec.tolist()
        )
    ]
    return msg


def diagnostic_array(stamp, name, level, message, values):
    """A ``diagnostic_msgs/DiagnosticArray`` holding one status.

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time
    name : str
        Status name, ``"<node>: <task>"`` by ROS convention.
    level : bytes
        ``DiagnosticStatus.OK``, ``WARN`` or ``ERROR``.
    message : str
        One-line summary (the rejection reason for ERROR).
    values : mapping of str to object
        Key-value details; values are converted with ``str``.

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
    """
    status = DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id='',
        values=[KeyValue(key=key, value=str(value)) for key, value in values.items()],
    )
    array = DiagnosticArray()
    array.header.stamp = stamp
    array.status = [status]
    return array


def follower_contract_status(name, rules, time_base=None):
    """A follower's acceptance rules as a ``diagnostic_msgs/DiagnosticStatus``.

    Parameters
    ----------
    name : str
        Status name, ``"<follower node>: follower contract"``.
    rules : fivebfive_planner.core.AcceptanceRules
    time_base : FollowerTimeBase, optional
        What the follower's stamps count (keys ``time_base``, ``real_time_factor``).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticStatus
        Level OK; a key per scalar rule and one per rule and joint (``max_velocity.<joint>``),
        every number written so that it reads back exactly (``repr``); no ``max_acceleration``
        keys when the rules leave accelerations unchecked.
    """
    values = {name: repr(getattr(rules, name)) for name in _CONTRACT_SCALARS}
    if time_base is not None:
        values['time_base'] = time_base.stamps
        values['real_time_factor'] = repr(time_base.real_time_factor)
    for field in _CONTRACT_PER_JOINT:
        limits = getattr(rules, field)
        if limits is not None:
            for joint, value in zip(rules.joint_names, limits.tolist()):
                values[f'{field}.{joint}'] = repr(value)
    return DiagnosticStatus(
        level=DiagnosticStatus.OK,
        name=name,
        message="the acceptance rules this follower applies to planned_trajectory",
        hardware_id='',
        values=[KeyValue(key=key, value=value) for key, value in values.items()],
    )


@dataclass(frozen=True)
class FollowerTimeBase:
    """What a follower's stamps count, from its contract.

    Attributes
    ----------
    stamps : str
        ``'simulated'`` (simulated time, published on ``/clock``) or ``'system'`` (its node
        clock).
    real_time_factor : float
        Simulated seconds per wall second (0: as fast as it can).
    """

    stamps: str
    real_time_factor: float


def time_base_from_status(status):
    """The ``FollowerTimeBase`` a ``follower_contract`` status states, or None if it states none.

    Raises
    ------
    ValueError
        Naming the key and value: an unknown time base, a factor that is not a number >= 0.
    """
    values = {pair.key: pair.value for pair in status.values}
    if 'time_base' not in values:
        return None
    stamps = values['time_base']
    if stamps not in ('simulated', 'system'):
        raise ValueError(
            f"follower contract time_base = {stamps!r} is not 'simulated' or 'system'"
        )
    factor = _contract_number(values, 'real_time_factor')
    if not (np.isfinite(factor) and factor >= 0):
        raise ValueError(f"follower contract real_time_factor = {factor!r} is not >= 0")
    return FollowerTimeBase(stamps, factor)


def acceptance_rules_from_status(status, joint_names):
    """Read a ``follower_contract`` status: the follower's rules, in ``joint_names`` order.

    Parameters
    ----------
    status : diagnostic_msgs.msg.DiagnosticStatus
        As :func:`follower_contract_status` writes it.
    joint_names : sequence of str, length dof
        The planner's joints; the contract must name exactly these.

    Returns
    -------
    fivebfive_planner.core.AcceptanceRules

    Raises
    ------
    ValueError
        Naming the key and value: a key given twice, a rule missing, a value that is not a
        number, joints other than ``joint_names``, or rules that
        :class:`~fivebfive_planner.core.AcceptanceRules` refuses.
    """
    values = {}
    for pair in status.values:
        if pair.key in values:
            raise ValueError(f"follower contract key {pair.key!r} is given twice")
        values[pair.key] = pair.value
    follower_joints = {key.split('.', 1)[1] for key in values if key.startswith('max_velocity.')}
    unexpected = sorted(follower_joints - set(joint_names))
    if unexpected:
        raise ValueError(
            f"the follower contract names joints {unexpected} that joint_names "
            f"{list(joint_names)} does not: the follower moves another arm"
        )
    scalars = {name: _contract_number(values, name) for name in _CONTRACT_SCALARS}
    max_points = scalars.pop('max_points')
    if max_points != int(max_points):
        raise ValueError(f"follower contract max_points = {max_points!r} is not a whole number")
    per_joint = {}
    for field in _CONTRACT_PER_JOINT:
        keys = [f'{field}.{joint}' for joint in joint_names]
        if field == 'max_acceleration' and not any(key in values for key in keys):
            per_joint[field] = None  # the follower leaves accelerations unchecked
            continue
        per_joint[field] = np.array([_contract_number(values, key) for key in keys])
    return AcceptanceRules(
        **per_joint,
        **scalars,
        max_points=int(max_points),
        joint_names=tuple(joint_names),
    )


def _contract_number(values, key):
    if key not in values:
        raise ValueError(f"the follower contract has no {key!r}")
    try:
        return float(values[key])
    except ValueError:
        raise ValueError(f"follower contract {key} = {values[key]!r} is not a number") from None
