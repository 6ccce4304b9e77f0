"""Messages <-> numpy for the simulation bridge: the only module of the bridge that touches message fields.

An incoming ``trajectory_msgs/JointTrajectory`` is validated here, once, with errors that name the field,
point index and value (``points[3].velocities[1] = nan``), and converted to arrays in the simulator's
joint order. Outgoing messages are built from arrays (``trajectory_msg`` too, for clients and benchmarks).
"""
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NANOSECONDS = 1_000_000_000


class TrajectorySamples(NamedTuple):
    """A received trajectory: ``times`` (m,) relative to its start (s); the rest (m, dof), or None.

    ``velocities`` / ``accelerations`` are None when the message carried none (every point empty).
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: object
    accelerations: object


def time_msg(seconds):
    """``builtin_interfaces/Time`` for ``seconds`` >= 0 (s), rounded to whole nanoseconds."""
    total = int(round(seconds * NANOSECONDS))
    return Time(sec=total // NANOSECONDS, nanosec=total % NANOSECONDS)


def _joint_order(names, expected):
    """Index into the message's joints for each expected joint; the message may list them in any order."""
    names = list(names)
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(f"joint_names lists {duplicates} more than once: {names}")
    missing = [name for name in expected if name not in names]
    unknown = [name for name in names if name not in expected]
    if missing or unknown:
        raise ValueError(f"joint_names must be exactly {list(expected)} in any order, got {names} "
                         f"(missing {missing}, unknown {unknown})")
    return np.array([names.index(name) for name in expected])


def _stacked(points, field, dof, optional):
    """``points[i].<field>`` as shape (m, dof), or None when optional and empty in every point."""
    rows = [getattr(point, field) for point in points]
    lengths = np.array([len(row) for row in rows])
    if optional and not lengths.any():
        return None
    wrong = np.flatnonzero(lengths != dof)
    if wrong.size:
        i = int(wrong[0])
        rule = f"{dof} values (or none in every point)" if optional else f"{dof} values"
        raise ValueError(f"points[{i}].{field} must hold {rule}, got {int(lengths[i])}")
    values = np.array(rows, dtype=float).reshape(len(points), dof)
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        i, j = (int(k) for k in bad[0])
        raise ValueError(f"points[{i}].{field}[{j}] = {float(values[i, j])} is not finite")
    return values


def trajectory_from_msg(msg, joint_names):
    """Validate a ``trajectory_msgs/JointTrajectory`` and convert it to arrays in ``joint_names`` order.

    Parameters
    ----------
    msg : trajectory_msgs.msg.JointTrajectory
    joint_names : sequence of str
        The simulator's joints; ``msg.joint_names`` must be exactly these, in any order.

    Returns
    -------
    TrajectorySamples

    Raises
    ------
    ValueError
        Naming the field, point and value: wrong joint names, no points, wrong lengths, non-finite
        values, ``time_from_start`` negative or not strictly increasing.
    """
    order = _joint_order(msg.joint_names, joint_names)
    points = msg.points
    if not points:
        raise ValueError("points is empty: nothing to execute")
    dof = len(order)
    times = np.array([point.time_from_start.sec + point.time_from_start.nanosec / NANOSECONDS
                      for point in points])
    if times[0] < 0:
        raise ValueError(f"points[0].time_from_start = {float(times[0])} s is negative")
    steps = np.diff(times)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f"points[{i}].time_from_start = {float(times[i])} s is not after "
                         f"points[{i - 1}].time_from_start = {float(times[i - 1])} s")
    arrays = [_stacked(points, field, dof, optional)
              for field, optional in (('positions', False), ('velocities', True), ('accelerations', True))]
    arrays = [None if values is None else values[:, order] for values in arrays]
    return TrajectorySamples(times, *arrays)


def trajectory_msg(joint_names, times, positions, velocities=None, accelerations=None):
    """``trajectory_msgs/JointTrajectory`` from samples: ``times`` (m,) in s, the rest (m, dof) or None."""
    seconds = np.asarray(times, dtype=float)
    nanoseconds = np.round(seconds * NANOSECONDS).astype(np.int64)
    msg = JointTrajectory(joint_names=list(joint_names))
    fields = [(name, np.asarray(values, dtype=float).tolist()) for name, values in
              (('positions', positions), ('velocities', velocities), ('accelerations', accelerations))
              if values is not None]
    for k, total in enumerate(nanoseconds.tolist()):
        point = JointTrajectoryPoint(time_from_start=Duration(sec=total // NANOSECONDS,
                                                              nanosec=total % NANOSECONDS))
        for name, rows in fields:
            setattr(point, name, rows[k])
        msg.points.append(point)
    return msg


def joint_state_msg(stamp, joint_names, positions, velocities, efforts):
    """``sensor_msgs/JointState`` from arrays of shape (dof,): rad, rad/s, N m."""
    return JointState(header=_header(stamp, ''), name=list(joint_names), position=positions.tolist(),
                      velocity=velocities.tolist(), effort=efforts.tolist())


def point_stamped_msg(stamp, frame_id, position):
    """``geometry_msgs/PointStamped`` of a position shape (3,) in metres."""
    msg = PointStamped(header=_header(stamp, frame_id))
    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in position)
    return msg


def clock_msg(stamp):
    """``rosgraph_msgs/Clock`` holding ``stamp``."""
    return Clock(clock=stamp)


def _header(stamp, frame_id):
    return Header(stamp=stamp, frame_id=frame_id)


def _diagnostics(stamp, name, level, message, values):
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id='',
                              values=[KeyValue(key=key, value=value) for key, value in values])
    return DiagnosticArray(header=_header(stamp, ''), status=[status])


def report_diagnostics(stamp, name, report):
    """``/diagnostics`` entry for an :class:`~fivebfive_sim_bridge.sim.ExecutionReport`.

    Level OK for a completed trajectory, WARN for a preempted one. Keys: ``completed``, ``duration``
    (s), and per joint ``<quantity>.<joint>`` for ``rms_error``, ``max_error``, ``final_error`` (rad),
    ``peak_effort`` (N m), ``effort_squared_integral`` (N^2 m^2 s) and ``saturated_steps``.
    """
    values = [('completed', str(report.completed)), ('duration', repr(report.duration))]
    for quantity in ('rms_error', 'max_error', 'final_error', 'peak_effort', 'effort_squared_integral',
                     'saturated_steps'):
        array = getattr(report, quantity)
        values += [(f'{quantity}.{joint}', repr(value)) for joint, value in zip(report.joint_names,
                                                                               array.tolist())]
    if report.completed:
        level, message = DiagnosticStatus.OK, (
            f"trajectory completed in {report.duration:.3f} s, worst RMS tracking error "
            f"{float(report.rms_error.max()):.2e} rad")
    else:
        level, message = DiagnosticStatus.WARN, f"trajectory preempted after {report.duration:.3f} s"
    return _diagnostics(stamp, name, level, message, values)


def report_from_diagnostics(status):
    """The per-joint figures of a :func:`report_diagnostics` status as ``{quantity: ndarray}``, plus
    ``completed`` (bool) and ``duration`` (float) -- for clients and tests."""
    values = {item.key: item.value for item in status.values}
    figures = {'completed': values['completed'] == 'True', 'duration': float(values['duration'])}
    joints = [key.split('.', 1)[1] for key in values if key.startswith('rms_error.')]
    for quantity in ('rms_error', 'max_error', 'final_error', 'peak_effort', 'effort_squared_integral',
                     'saturated_steps'):
        figures[quantity] = np.array([float(values[f'{quantity}.{joint}']) for joint in joints])
    return figures


def accepted_diagnostics(stamp, name, point_count, duration):
    """``/diagnostics`` OK entry: a trajectory was accepted and started."""
    return _diagnostics(stamp, name, DiagnosticStatus.OK,
                        f"executing trajectory of {point_count} points, {duration:.3f} s",
                        [('points', str(point_count)), ('duration', repr(duration))])


def rejected_diagnostics(stamp, name, reason):
    """``/diagnostics`` ERROR entry: a trajectory was rejected, with the reason."""
    return _diagnostics(stamp, name, DiagnosticStatus.ERROR, f"rejected: {reason}", [('reason', reason)])
