"""What the planner node does with validated waypoint requests: pure policy, no ROS.

:func:`newest_valid` picks the one request of a batch to plan (the others are superseded).
:func:`plan_request` decides where and when the motion starts — at the first waypoint, or from
the state the arm is commanded to have when the plan takes over (position, velocity and
acceleration, from the follower's ``commanded_trajectory``; the measured position as a fallback)
— applies the limit policy (scale or reject), keeps the sample budget and the joint ranges,
samples the plan, and checks it with the follower's own acceptance rules (the ones it publishes,
:func:`~fivebfive_planner.core.follower_contract.check_acceptance`), so that OK means the follower
will take it. :func:`planned_summary` says what was planned, for the status. Tests call them
without a node; :class:`~fivebfive_planner.node.planner_node.PlannerNode` only wires topics to
them.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from fivebfive_planner.core import Limits, Samples, State, Trajectory, check_acceptance, plan

# A plan may touch a limit to rounding error (the core scales onto it exactly); beyond this it
# breaks it.
LIMIT_TOLERANCE = 1e-6
LIMIT_KINDS = ('velocity', 'acceleration', 'jerk')
NANOSECONDS = 1_000_000_000
# A takeover of a moving arm starts a whole number of these after the follower's timeline stamp:
# the bridge's control step (1 ms by default), on which its timeline starts and to which it rounds
# a trajectory's start; off the grid the start would miss the planned state by up to half a step.
TAKEOVER_GRID = 1_000_000  # ns


@dataclass(frozen=True)
class ArmState:
    """What the planner knows about the arm when it plans.

    Attributes
    ----------
    timeline : fivebfive_planner.node.conversions.CommandTimeline, optional
        The follower's command from its stamp on (``commanded_trajectory``), in the node's clock.
    measured : State, optional
        The fallback when no follower publishes its command (a hardware driver): a recent
        ``joint_states`` position, its velocity (zero when not given), acceleration zero.
    """

    timeline: Optional[object] = None
    measured: Optional[State] = None

    @property
    def source(self):
        """str: where a plan from the current state starts, in words."""
        if self.timeline is not None:
            return 'commanded_trajectory'
        return 'joint_states' if self.measured is not None else 'none'


@dataclass(frozen=True)
class Plan:
    """A planned, sampled request ready to publish.

    Attributes
    ----------
    trajectory : Trajectory
        From t = 0 (the plan's ``stamp``, or its receipt by the follower for a zero stamp), hold
        included.
    samples : Samples
        ``trajectory`` every ``sample_period``, the last sample at its end.
    stamp : tuple of int
        ``header.stamp`` of the plan, ``(sec, nanosec)``; ``(0, 0)``: it starts on receipt.
    start_time : int or None
        The same stamp in node-clock ns (None for a zero one): the plan must reach the follower
        before it. The request's own stamp, or later when that was too soon (``now + lead``); for
        a plan that takes over a moving arm, the takeover time.
    start : str
        Where the motion starts, in words (for the status).
    waypoint_count : int
        Waypoints planned through, the start position included.
    """

    trajectory: Trajectory
    samples: Samples
    stamp: tuple
    start_time: Optional[int]
    start: str
    waypoint_count: int


def newest_valid(outcomes):
    """The index of the request to plan in a batch; the valid ones before it are superseded.

    Parameters
    ----------
    outcomes : sequence
        One entry per request, oldest first: the validated request, or an exception (rejected).

    Returns
    -------
    int or None
        The newest entry that is not an exception; None when every one is.
    """
    valid = [k for k, outcome in enumerate(outcomes) if not isinstance(outcome, Exception)]
    return valid[-1] if valid else None


def plan_request(request, settings, arm, now, lead, rules=None):
    """Plan, sample and check one validated request.

    Parameters
    ----------
    request : fivebfive_planner.node.conversions.Waypoints
    settings : fivebfive_planner.node.settings.PlannerSettings
    arm : ArmState
    now : int
        The node's clock (ns).
    lead : float
        Least time (s) from ``now`` to the start of a plan with a stamp (a takeover of the moving
        arm, or a request's stamp that is too soon): planning plus delivery.
    rules : fivebfive_planner.core.AcceptanceRules, optional
        What the follower accepts, in ``settings.joint_names`` order: the rules it publishes
        (``follower_contract``); default ``settings.acceptance_rules``, the planner's defaults.

    Returns
    -------
    Plan

    Raises
    ------
    ValueError
        The request cannot be planned as asked (one waypoint and no current position, a limit
        broken under ``limit_policy`` 'reject', too many samples, the ranges left, a stale stamp,
        a first waypoint due before the plan can take over), or the follower would refuse the
        plan (the reason is its own).
    fivebfive_planner.core.PlanningError
        The core could not compute the plan.
    """
    times, positions = request.times, request.positions
    stamp = request.stamp[0] * NANOSECONDS + request.stamp[1]
    from_current = times is not None and times[0] > 0
    if stamp and times is not None and stamp + round(times[-1] * NANOSECONDS) < now:
        raise ValueError(
            f"header.stamp = {_seconds(stamp):.9f} s plus the last waypoint's time_from_start "
            f"{times[-1]:.9g} s ends {(now - stamp) / NANOSECONDS - times[-1]:.6g} s in the past "
            f"(now {_seconds(now):.9f} s)"
        )
    start_time = _start_time(stamp, from_current, arm, now, lead)
    # The state the follower commands when the plan starts (on receipt, ~now, for a zero stamp).
    current = _commanded_at(arm, now if start_time is None else start_time)
    start_state, start = None, 'first waypoint'
    delay = (start_time - stamp) / NANOSECONDS if stamp else 0.0
    if from_current and current is not None:
        _check_current_position(current.positions, arm.source, settings)
        times = times - delay
        if times[0] <= 0:
            raise ValueError(
                f"points[0] is due at header.stamp + {request.times[0]:.9g} s = "
                f"{_seconds(stamp + round(request.times[0] * NANOSECONDS)):.9f} s, before the "
                f"plan can start at {_seconds(start_time):.9f} s (now + takeover_lead): give it "
                "a later time_from_start or header.stamp"
            )
        times = np.concatenate([[0.0], times])
        positions = np.vstack([current.positions, positions])
        if arm.timeline is None:
            start = 'joint_states'
        elif np.any(current.velocities) or np.any(current.accelerations):
            start = 'commanded_trajectory (moving)'
            start_state = (current.velocities, current.accelerations)
        else:
            start = 'commanded_trajectory (at rest)'
    elif from_current:
        start = (
            f"first waypoint (no commanded_trajectory, no joint_states within "
            f"{settings.joint_state_timeout} s): held there until its time_from_start "
            f"{times[0]:.9g} s"
        )
    elif delay > 0:
        start = f"first waypoint, {delay:.6g} s after header.stamp (the stamp was too soon)"
    if positions.shape[0] < 2:
        raise ValueError(
            "points has 1 waypoint and there is no current position to start from: "
            "need at least 2 waypoints, or 1 with time_from_start > 0 and the arm's state "
            "(commanded_trajectory, or joint_states within joint_state_timeout = "
            f"{settings.joint_state_timeout} s)"
        )
    trajectory = _planned(times, positions, settings, start_state)
    if trajectory.start_time > 0:
        # No current state: hold the first waypoint from t = 0, so every waypoint keeps its time.
        hold = Trajectory.assemble(positions[:1, None, :], np.array([0.0, trajectory.start_time]))
        trajectory = Trajectory.concatenate([hold, trajectory], info=trajectory.info)
    # Checked before sampling, so a huge plan is refused without allocating it.
    sample_count = int(np.ceil(trajectory.end_time / settings.sample_period - 1e-9)) + 1
    if sample_count > settings.max_samples:
        raise ValueError(
            f"the plan lasts {trajectory.end_time:.9g} s and needs {sample_count} points at "
            f"sample_period = {settings.sample_period} s, "
            f"more than max_samples = {settings.max_samples}"
        )
    samples = trajectory.sample(settings.sample_period)
    rules = settings.acceptance_rules if rules is None else rules
    _check_acceptance(trajectory, samples, current, start_time, now, rules)
    plan_stamp = (0, 0) if start_time is None else _split(start_time)
    return Plan(trajectory, samples, plan_stamp, start_time, start, positions.shape[0])


def planned_summary(planned, request, settings, timings):
    """The status of a planned request: a one-line message and its key-value details.

    Parameters
    ----------
    planned : Plan
    request : fivebfive_planner.node.conversions.Waypoints
    settings : fivebfive_planner.node.settings.PlannerSettings
    timings : mapping of str to float
        Measured durations (s) by name, e.g. ``planning_time`` -> reported as ``planning_time_ms``.

    Returns
    -------
    message : str
    values : dict of str to str
        ``method``, ``waypoints``, ``duration_s``, ``points``, ``start`` (in words), ``stamp``,
        ``time_scale``, ``timing`` (when the core timed the plan),
        ``peak_{velocity,acceleration,jerk}_fraction`` and ``..._per_joint``,
        ``unused_waypoint_fields``, ``nurbs_degree``, ``optimize``, and per entry of ``timings``
        its ``<name>_ms``; ``statuses.planned_status`` adds ``start_delay_s`` and the request's
        identity, the node ``acceptance_rules``.
    """
    trajectory = planned.trajectory
    usage = trajectory.info.get('limit_usage') or settings.limits.usage(trajectory)
    values = {
        'method': settings.method,
        'waypoints': planned.waypoint_count,
        'duration_s': f"{trajectory.end_time:.6g}",
        'points': len(planned.samples.times),
        'start': planned.start,
        'stamp': f"{planned.stamp[0]}.{planned.stamp[1]:09d}",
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


def _start_time(stamp, from_current, arm, now, lead):
    """When the plan starts (node-clock ns), or None for "on receipt" (a zero stamp).

    A non-zero stamp sooner than ``now + lead`` cannot be met: the plan starts then instead. A
    zero stamp starts on receipt, unless the plan starts from an arm that is moving: the state it
    starts from must be the one at a known time, the first :data:`TAKEOVER_GRID` step of the
    follower's timeline from ``now + lead`` on.
    """
    earliest = now + round(lead * NANOSECONDS)
    if stamp:
        return max(stamp, earliest)
    if from_current and arm.timeline is not None and _moves_after(arm.timeline, now):
        origin = arm.timeline.stamp[0] * NANOSECONDS + arm.timeline.stamp[1]
        return origin + -(-(earliest - origin) // TAKEOVER_GRID) * TAKEOVER_GRID
    return None


def _commanded_at(arm, at):
    """The state the follower commands at node-clock time ``at`` (ns), or None when unknown."""
    if arm.timeline is not None:
        # A timeline that starts later than ``at`` (the follower's clock a hair ahead) has
        # nothing earlier to say: its start is the soonest state it knows.
        offset = max(arm.timeline.seconds_after_stamp(_split(at)), 0.0)
        return arm.timeline.trajectory.state(offset)
    return arm.measured


def _moves_after(timeline, at):
    """Whether the command changes after node-clock time ``at`` (ns): a non-constant piece."""
    trajectory = timeline.trajectory
    offset = timeline.seconds_after_stamp(_split(at))
    later = trajectory.breakpoints[1:] > offset
    return bool(np.any(trajectory.coefficients[:-1, later] != 0))


def _planned(times, positions, settings, start_state):
    """The core's plan through the waypoints, under the limit policy."""
    check_limits_after = settings.limit_policy == 'reject' and times is not None
    options = settings.method_options()
    if start_state is not None:
        options['start_state'] = start_state
    trajectory = plan(
        settings.method,
        times,
        positions,
        # 'reject' plans the given times as they are, inside the ranges (the shape keeps them).
        limits=_ranges_only(settings.limits) if check_limits_after else settings.limits,
        **options,
    )
    if check_limits_after:
        trajectory = _check_limits(trajectory, settings)
    return trajectory


def _check_current_position(current, source, settings):
    outside = np.flatnonzero(
        (current < settings.position_lower) | (current > settings.position_upper)
    )
    if outside.size:
        j = int(outside[0])
        raise ValueError(
            f"the current position from {source}, {current[j]:.9g} rad for "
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


def _check_acceptance(trajectory, samples, current, start_time, now, rules):
    """Refuse a plan the follower would refuse: its ``rules``, from the state it commands then.

    Without any state of the arm the plan's own start stands in for it (only the rules about the
    plan itself apply).
    """
    if start_time is not None and (start_time - now) / NANOSECONDS > rules.max_duration:
        raise ValueError(
            f"the plan would start {(start_time - now) / NANOSECONDS:.6g} s from now "
            f"(header.stamp {_seconds(start_time):.9f} s), more than the follower's "
            f"max_duration = {rules.max_duration:g} s ahead"
        )
    if current is None:
        zeros = np.zeros_like(samples.positions[0])
        current = State(samples.positions[0], zeros, zeros)
    try:
        check_acceptance(samples, current, rules, plan=trajectory)
    except ValueError as error:
        raise ValueError(f"the trajectory follower would reject the plan: {error}") from None


def _split(nanoseconds):
    """``(sec, nanosec)`` of a time in integer nanoseconds."""
    return divmod(int(nanoseconds), NANOSECONDS)


def _seconds(nanoseconds):
    return nanoseconds / NANOSECONDS


def time_base_conflict(time_base, uses_sim_time):
    """Why the planner cannot read the follower's stamps on its own clock, or None if it can.

    The planner evaluates the follower's ``commanded_trajectory`` at its own "now": a different
    time base would put the arm where it is not, and every plan would start with a false jump.

    Parameters
    ----------
    time_base : fivebfive_planner.node.conversions.FollowerTimeBase or None
        The follower's, from its contract (None: it states none, nothing to compare).
    uses_sim_time : bool
        The planner's ``use_sim_time``.

    Returns
    -------
    str or None
    """
    if time_base is None:
        return None
    if time_base.stamps == 'simulated' and not uses_sim_time:
        return (
            "the follower stamps with simulated time (it publishes /clock) and this planner uses "
            "its own clock, so it cannot tell where the arm is: start the planner with "
            "use_sim_time:=true"
        )
    if time_base.stamps == 'system' and uses_sim_time:
        return (
            "this planner uses simulated time (use_sim_time) and the follower stamps with its "
            "system clock: start the planner without use_sim_time, or the follower with "
            "publish_clock:=true"
        )
    if time_base.stamps == 'system' and time_base.real_time_factor != 1.0:
        return (
            f"the follower simulates at real_time_factor {time_base.real_time_factor:g} but "
            "stamps with its system clock, which its motion does not follow: start the follower "
            "with publish_clock:=true and this planner with use_sim_time:=true"
        )
    return None
