"""Messages <-> numpy for the simulation bridge: its only module that touches message fields.

An incoming ``trajectory_msgs/JointTrajectory`` is validated here, once, with errors that name the
field, point index and value (``points[3].velocities[1] = nan``), and converted to arrays in the
simulator's joint order. The joint-name and point-field rules are the planner's
(:mod:`fivebfive_planner.node.conversions`); the bridge adds its own: a point field is given
in every point or in none, and a message may hold at most ``max_points`` points lasting at most
``max_duration``. Trajectory messages for clients are the planner's ``to_joint_trajectory_msg``;
the bridge's own command timeline (``commanded_trajectory``) is :func:`command_timeline_cdr`.
"""

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.core import Samples, check_duration, check_sample_count
from fivebfive_planner.node.conversions import (
    check_strictly_increasing,
    diagnostic_array,
    joint_order,
    point_times,
    stacked_point_field,
    stamp_from_header,
    to_joint_trajectory_cdr,
)
from fivebfive_planner.ros.cdr import (
    JointStateEncoder,
    PointStampedEncoder,
    encode_clock,
    split_seconds,
)


def time_msg(seconds):
    """``builtin_interfaces/Time`` for ``seconds`` >= 0 (s), rounded to whole nanoseconds."""
    sec, nanosec = split_seconds([seconds])
    return Time(sec=int(sec[0]), nanosec=int(nanosec[0]))


def stamp_msg(stamp):
    """``builtin_interfaces/Time`` of a stamp ``(sec, nanosec)``, exactly."""
    return Time(sec=int(stamp[0]), nanosec=int(stamp[1]))


def _times(points, max_duration):
    """``time_from_start`` of every point (s): >= 0, increasing, at most ``max_duration``."""
    times = point_times(points)
    check_strictly_increasing(times)
    check_duration(times, max_duration, 'points[{}].time_from_start')
    return times


def _every_point_or_none(points, field, dof):
    """``points[i].<field>`` as shape (m, dof), or None when empty in every point.

    Empty in some points only is an error.
    """
    values = stacked_point_field(points, field, dof, allow_empty=True)
    if values is not None:
        empty = next((i for i, point in enumerate(points) if not len(getattr(point, field))), None)
        if empty is not None:
            raise ValueError(
                f"points[{empty}].{field} is empty but other points give {dof} values: "
                f"give {field} in every point or in none"
            )
    return values


def trajectory_from_msg(msg, joint_names, max_points, max_duration):
    """Validate a ``JointTrajectory`` message and convert it to arrays in ``joint_names`` order.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
    joint_names : sequence of str
        The simulator's joints; ``msg.joint_names`` must be exactly these, in any order.
    max_points : int
        Largest accepted number of points (checked before any point is read).
    max_duration : float
        Latest accepted ``time_from_start`` (s).

    Returns
    -------
    fivebfive_planner.core.Samples
        ``times`` (m,) relative to the trajectory's start (s); the rest (m, dof), velocities and
        accelerations None when the message carried none (every point empty).

    Raises
    ------
    ValueError
        Naming the field, point and value: wrong joint names, no or too many points, wrong lengths,
        non-finite values, ``time_from_start`` negative, not strictly increasing or beyond
        ``max_duration``.
    """
    order = joint_order(list(msg.joint_names), list(joint_names))
    stamp_from_header(msg.header)
    points = msg.points
    if not points:
        raise ValueError("points is empty: nothing to execute")
    check_sample_count(len(points), max_points, 'points')
    times = _times(points, max_duration)
    dof = len(order)
    positions = stacked_point_field(points, 'positions', dof, allow_empty=False)
    velocities, accelerations = (
        _every_point_or_none(points, field, dof) for field in ('velocities', 'accelerations')
    )
    return Samples(
        times,
        *(
            None if values is None else values[:, order]
            for values in (positions, velocities, accelerations)
        ),
    )


def command_timeline_cdr(stamp, joint_names, samples):
    """The ``commanded_trajectory`` message, serialized: the command from ``stamp`` on.

    Parameters
    ----------
    stamp : tuple of int
        ``(sec, nanosec)``: when the timeline's t = 0 is, in the bridge's stamp time base.
    joint_names : sequence of str, length dof
        The simulator's joints, in its order.
    samples : fivebfive_planner.core.Samples
        From :meth:`~fivebfive_sim_bridge.sim.ArmSim.command_timeline`: ``times`` (m,) from 0
        (s), the states (m, dof); their quintic Hermite interpolant is the command.

    Returns
    -------
    bytes
        CDR of a ``trajectory_msgs/JointTrajectory`` (empty ``frame_id``) for ``publish``; read it
        with :func:`fivebfive_planner.node.conversions.command_timeline_from_msg`.
    """
    return to_joint_trajectory_cdr(stamp, '', joint_names, samples)


class StateEncoder:
    """``joint_states``, ``tool_position`` and ``/clock`` as CDR bytes for ``Publisher.publish``.

    The joint names and ``frame_id`` are fixed, so each message is one ``struct.pack`` of its
    numbers, by the project's CDR writer (:mod:`fivebfive_planner.ros.cdr`).

    Parameters
    ----------
    joint_names : sequence of str, length dof
    frame_id : str
        Of ``tool_position``.

    Attributes
    ----------
    joint_state : callable
        ``joint_state(stamp, positions, velocities, efforts) -> bytes``:
        ``sensor_msgs/JointState``, ``stamp`` ``(sec, nanosec)``, sequences of dof floats (rad,
        rad/s, N m); ``frame_id`` empty.
    tool_position : callable
        ``tool_position(stamp, position) -> bytes``: ``geometry_msgs/PointStamped`` of (x, y, z)
        in metres in ``frame_id``.
    clock : callable
        ``clock(stamp) -> bytes``: ``rosgraph_msgs/Clock``.
    """

    def __init__(self, joint_names, frame_id):
        # Bound methods, not wrappers: the bridge calls them for every state.
        self.joint_state = JointStateEncoder(joint_names).encode
        self.tool_position = PointStampedEncoder(frame_id).encode
        self.clock = encode_clock


_REPORT_QUANTITIES = (
    'rms_error',
    'max_error',
    'final_error',
    'peak_effort',
    'effort_squared_integral',
    'saturated_steps',
)
_REPORT_LEVELS = {
    'completed': DiagnosticStatus.OK,
    'preempted': DiagnosticStatus.WARN,
    'aborted': DiagnosticStatus.ERROR,
}


def report_diagnostics(stamp, name, report, reason=''):
    """``/diagnostics`` entry for an execution report.

    ``report`` is a :class:`~fivebfive_sim_bridge.execution_report.ExecutionReport`.

    Level OK for a completed trajectory, WARN for a preempted one, ERROR for an aborted one (with
    ``reason``, e.g. the bridge shutting down). Keys: ``outcome``, ``completed``, ``duration`` (s),
    and per joint ``<quantity>.<joint>`` for ``rms_error``, ``max_error``, ``final_error`` (rad),
    ``peak_effort`` (N m), ``effort_squared_integral`` (N^2 m^2 s) and ``saturated_steps``.
    """
    values = {
        'outcome': report.outcome,
        'completed': str(report.completed),
        'duration': repr(report.duration),
    }
    for quantity in _REPORT_QUANTITIES:
        array = getattr(report, quantity)
        values.update(
            (f'{quantity}.{joint}', repr(value))
            for joint, value in zip(report.joint_names, array.tolist())
        )
    if report.completed:
        message = (
            f"trajectory completed in {report.duration:.3f} s, worst RMS tracking error "
            f"{float(report.rms_error.max()):.2e} rad"
        )
    else:
        message = f"trajectory {report.outcome} after {report.duration:.3f} s"
        if reason:
            message += f": {reason}"
    return diagnostic_array(stamp, name, _REPORT_LEVELS[report.outcome], message, values)


def report_from_diagnostics(status):
    """The figures of a :func:`report_diagnostics` status, for clients and tests.

    The per-joint figures as ``{quantity: ndarray}``, plus ``outcome`` (str), ``completed``
    (bool) and ``duration`` (float).
    """
    values = {item.key: item.value for item in status.values}
    figures = {
        'outcome': values['outcome'],
        'completed': values['completed'] == 'True',
        'duration': float(values['duration']),
    }
    joints = [key.split('.', 1)[1] for key in values if key.startswith('rms_error.')]
    for quantity in _REPORT_QUANTITIES:
        figures[quantity] = np.array([float(values[f'{quantity}.{joint}']) for joint in joints])
    return figures


def accepted_diagnostics(stamp, name, point_count, duration):
    """``/diagnostics`` OK entry: a trajectory was accepted and started."""
    return diagnostic_array(
        stamp,
        name,
        DiagnosticStatus.OK,
        f"executing trajectory of {point_count} points, {duration:.3f} s",
        {'points': str(point_count), 'duration': repr(duration)},
    )


def rejected_diagnostics(stamp, name, reason):
    """``/diagnostics`` ERROR entry: a trajectory was rejected, with the reason."""
    return diagnostic_array(
        stamp, name, DiagnosticStatus.ERROR, f"rejected: {reason}", {'reason': reason}
    )
