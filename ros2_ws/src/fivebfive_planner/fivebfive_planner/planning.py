"""What the planner node does with one validated waypoint request: pure policy, no ROS.

:func:`plan_request` decides where the motion starts (the current position or the first waypoint,
held until its time), applies the limit policy (scale or reject), keeps the sample budget and the
joint ranges, and samples the plan. :func:`planned_summary` says what was planned, for the status.
Tests call both without a node; :class:`~fivebfive_planner.planner_node.PlannerNode` only wires
topics to them.
"""

from dataclasses import dataclass

import numpy as np

from .core import Limits, Samples, Trajectory, plan, quintic_segment
from .core.limits import RANGE_TOLERANCE

# A plan may touch a limit to rounding error (the core scales onto it exactly); beyond this it
# breaks it.
LIMIT_TOLERANCE = 1e-6
POSITION_TOLERANCE = RANGE_TOLERANCE  # rad; samples within the core's tolerance count as inside
LIMIT_KINDS = ('velocity', 'acceleration', 'jerk')


@dataclass(frozen=True)
class Plan:
    """A planned, sampled request ready to publish.

    Attributes
    ----------
    trajectory : Trajectory
        From t = 0 (the request's ``header.stamp``), hold included.
    samples : Samples
        ``trajectory`` every ``sample_period``, the last sample at its end.
    start : str
        Where the motion starts, in words (for the status).
    waypoint_count : int
        Waypoints planned through, the start position included.
    """

    trajectory: Trajectory
    samples: Samples
    start: str
    waypoint_count: int


def plan_request(request, settings, current_positions, now):
    """Plan and sample one validated request.

    Parameters
    ----------
    request : fivebfive_planner.conversions.Waypoints
    settings : fivebfive_planner.planner_settings.PlannerSettings
    current_positions : ndarray, shape (dof,), or None
        The arm's measured position (rad), when recent enough to start from.
    now : float
        The node's clock (s), to refuse a ``header.stamp`` whose plan would be over already.

    Returns
    -------
    Plan

    Raises
    ------
    ValueError
        The request cannot be planned as asked (one waypoint and no current position, a limit
        broken under ``limit_policy`` 'reject', too many samples, the ranges left, a stale stamp).
    fivebfive_planner.core.PlanningError
        The core could not compute the plan.
    """
    times, positions, start = request.times, request.positions, 'first waypoint'
    if times is not None and times[0] > 0:
        if current_positions is not None:
            _check_current_position(current_positions, settings)
            times = np.concatenate([[0.0], times])
            positions = np.vstack([current_positions, positions])
            start = 'joint_states'
        else:
            start = (
                f"first waypoint (no joint_states within {settings.joint_state_timeout} s): "
                f"held there until its time_from_start {times[0]:.9g} s"
            )
    if positions.shape[0] < 2:
        raise ValueError(
            "points has 1 waypoint and there is no current position to start from: "
            "need at least 2 waypoints, or 1 with time_from_start > 0 "
            "and joint_states received within "
            f"joint_state_timeout = {settings.joint_state_timeout} s"
        )
    check_limits_after = settings.limit_policy == 'reject' and times is not None
    trajectory = plan(
        settings.method,
        times,
        positions,
        # 'reject' plans the given times as they are, inside the ranges (the shape keeps them).
        limits=_ranges_only(settings.limits) if check_limits_after else settings.limits,
        **settings.method_options(),
    )
    if check_limits_after:
        trajectory = _check_limits(trajectory, settings)
    if trajectory.start_time > 0:
        # No current state: hold the first waypoint from t = 0, so every waypoint keeps its time.
        hold = quintic_segment(
            positions[0], 0.0, 0.0, positions[0], 0.0, 0.0, trajectory.start_time
        )
        trajectory = Trajectory.concatenate([hold, trajectory], info=trajectory.info)
    _check_stamp(request.stamp, trajectory, now)
    # Checked before sampling, so a huge plan is refused without allocating it.
    sample_count = int(np.ceil(trajectory.end_time / settings.sample_period - 1e-9)) + 1
    if sample_count > settings.max_samples:
        raise ValueError(
            f"the plan lasts {trajectory.end_time:.9g} s and needs {sample_count} points at "
            f"sample_period = {settings.sample_period} s, "
            f"more than max_samples = {settings.max_samples}"
        )
    samples = trajectory.sample(settings.sample_period)
    _check_positions(samples, settings)
    return Plan(trajectory, samples, start, positions.shape[0])


def planned_summary(planned, request, settings, timings):
    """The status of a planned request: a one-line message and its key-value details.

    Parameters
    ----------
    planned : Plan
    request : fivebfive_planner.conversions.Waypoints
    settings : fivebfive_planner.planner_settings.PlannerSettings
    timings : mapping of str to float
        Measured durations (s) by name, e.g. ``planning_time`` -> reported as ``planning_time_ms``.

    Returns
    -------
    message : str
    values : dict of str to str
    """
    trajectory = planned.trajectory
    usage = trajectory.info.get('limit_usage') or settings.limits.usage(trajectory)
    values = {
        'method': settings.method,
        'waypoints': planned.waypoint_count,
        'duration_s': f"{trajectory.end_time:.6g}",
        'points': len(planned.samples.times),
        'start': planned.start,
        'time_scale': f"{trajectory.info.get('time_scale', 1.0):.6g}",
        **{f"{name}_ms": f"{seconds * 1e3:.3f}" for name, seconds in timings.items()},
        'unused_waypoint_fields': ' '.join(request.ignored_fields),
    }
    if settings.method == '5b5':
        values.update(nurbs_degree=settings.nurbs_degree, optimize=settings.optimize)
    if 'timing' in trajectory.info:  # times assigned by the core (all time_from_start zero)
        values['timing'] = trajectory.info['timing']['method']
    summary = []
    for kind, fractions in zip(LIMIT_KINDS, usage):
        values[f'peak_{kind}_fraction'] = f"{fractions.max():.4f}"
        values[f'peak_{kind}_fraction_per_joint'] = ' '.join(f"{f:.4f}" for f in fractions)
        summary.append(f"{kind[0]} {fractions.max():.0%}")
    message = (
        f"{settings.method}: {planned.waypoint_count} waypoints, {trajectory.end_time:.3f} s, "
        f"{len(planned.samples.times)} points; peak of limit {', '.join(summary)}"
    )
    return message, {key: str(value) for key, value in values.items()}


def _check_current_position(current, settings):
    outside = np.flatnonzero(
        (current < settings.position_lower) | (current > settings.position_upper)
    )
    if outside.size:
        j = int(outside[0])
        raise ValueError(
            f"the current position from joint_states, {current[j]:.9g} rad for "
            f"{settings.joint_names[j]!r}, is outside the range "
            f"[{settings.position_lower[j]:.9g}, {settings.position_upper[j]:.9g}] rad: "
            "cannot start a plan there"
        )


def _ranges_only(limits):
    return Limits(position_lower=limits.position_lower, position_upper=limits.position_upper)


def _check_limits(trajectory, settings):
    """The trajectory with its usage in ``info['limit_usage']``, or ValueError naming a limit."""
    usage = settings.limits.usage(trajectory)
    for kind, fractions in zip(LIMIT_KINDS, usage):
        j = int(np.argmax(fractions))
        if fractions[j] > 1 + LIMIT_TOLERANCE:
            limit = getattr(settings.limits, f'max_{kind}')[j]
            raise ValueError(
                f"the plan for the given times breaks max_{kind} of {settings.joint_names[j]!r}: "
                f"peak {fractions[j] * limit:.6g} > {limit:.6g} ({fractions[j]:.0%} of the limit) "
                "and limit_policy is 'reject' (use 'scale' to slow the plan, or give slower times)"
            )
    return trajectory.with_info(limit_usage=usage)


def _check_stamp(stamp, trajectory, now):
    if stamp == (0, 0):
        return
    start = stamp[0] + stamp[1] * 1e-9
    if start + trajectory.end_time < now:
        raise ValueError(
            f"header.stamp = {start:.9f} s plus the plan's {trajectory.end_time:.6g} s ends "
            f"{now - start - trajectory.end_time:.6g} s in the past (now {now:.9f} s)"
        )


def _check_positions(samples, settings):
    below = samples.positions < settings.position_lower - POSITION_TOLERANCE
    above = samples.positions > settings.position_upper + POSITION_TOLERANCE
    outside = below | above
    if outside.any():
        k, j = (int(i) for i in np.argwhere(outside)[0])
        bound, value = (
            ('position_lower', settings.position_lower[j])
            if below[k, j]
            else ('position_upper', settings.position_upper[j])
        )
        raise ValueError(
            f"the planned trajectory leaves the range of {settings.joint_names[j]!r} at "
            f"t = {samples.times[k]:.6g} s: {samples.positions[k, j]:.6g} rad beyond {bound} = "
            f"{value:.6g} rad (the spline overshoots between waypoints; move waypoints away from "
            "the limit or add one where it overshoots)"
        )
