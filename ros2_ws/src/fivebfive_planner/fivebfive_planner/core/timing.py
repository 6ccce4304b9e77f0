"""Time-optimal waypoint times: 5-B-5's times and waypoint states, and the others' times.

For 5-B-5 (degree 5) the search runs over the waypoint times and the states (velocity and
acceleration of every joint) at the interior waypoints. With a state prescribed at every interior
waypoint the quintic NURBS through them (:func:`~fivebfive_planner.core.make_interp_nurbs`
with ``point_derivatives``, knots of multiplicity 3) is, piece by piece, the quintic with those end
states, so each interval depends only on its own duration and its two end states. That makes the
search local:

1. **Start**: every state zero (a rest-to-rest quintic per interval: monotone, so inside the ranges
   whenever the waypoints are) and each interval as short as its limits allow.
2. **Spline states**: the velocities and accelerations of the clamped cubic spline through the
   waypoints at the current times, intervals re-fitted, repeated while the total shrinks; then
   the same with every joint that turns back at a waypoint turning there, if that is shorter.
   The states are clipped to the limits, and a joint whose spline velocity would overshoot a
   range end past a turning waypoint turns there (a state that still fits no duration is
   halved, then set to rest).
3. **Coordinate search**: each interior state moves in a small pattern (velocity and acceleration
   up and down and diagonally, step halved where nothing improves and doubled where a move
   pays), all waypoints of one parity at once (their intervals are disjoint) and each joint on
   its own, keeping the move that most shortens the two intervals it touches. Only joints that
   (nearly) set one of those intervals move; a waypoint's moves are then checked for all its
   joints together.

Joints on a range end at a waypoint pass it at rest, accelerating inwards;
:meth:`HermiteTiming.hold` keeps a joint at rest where the planner's exact check found it out of
range, and :meth:`HermiteTiming.refine` searches again from there.

An interval's shortest duration for given end states comes from
:mod:`~fivebfive_planner.core.intervals` (sampled; the planner then makes the result exact,
:func:`~fivebfive_planner.core.planners.plan_5b5`).

The other planners' shapes are fixed by their times alone; :func:`resized_times` gives them (and
5-B-5 of degree 3, or optimised for jerk) the duration-only version: each interval is stretched or
shrunk by how far its exact peaks are from the limits, then the plan is scaled onto them, keeping
the shortest.
"""

import numpy as np
from scipy.interpolate import make_interp_spline

from .extremes import peak_abs
from .intervals import (
    Bounds,
    IntervalTerms,
    common_durations,
    filled,
    grown_until_feasible,
    rest_to_rest_durations,
    search_durations,
)
from .limits import LimitUsage

# Beyond this many waypoints 5-B-5 gets resized intervals instead of the state search, whose cost
# grows with the waypoints and would hold up a node (the benchmark prints it for 10 and 100).
TIME_OPTIMAL_MAX_WAYPOINTS = 100
_SPLINE_ROUNDS = 3
_SHRINK_STEPS = 4
_SEARCH_SWEEPS = 6
_SWEEP_GAIN = 1e-3  # relative shortening below which the search stops
_BINDING = 0.98  # a joint this close to its interval's duration takes part in the moves
_FIRST_STEP = 0.3  # of the state's scale
_SMALLEST_STEP = 0.2  # scale of a state near zero, of its limit
_SMALLEST_TURN = 1e-3  # of the acceleration limit: the least deceleration an overshoot assumes
_STEP_GROWTH = 2.0  # a state's step after a move that pays (halved after one that does not)
_TURN = 0.6  # of the acceleration limit: how hard a joint turning back at a waypoint turns
# Pattern moves of (velocity, acceleration), in steps; the first is "stay".
_MOVES = np.array(
    [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1), (1, -1), (-1, 1)], float
)
_RESIZE_ROUNDS = 12


class HermiteTiming:
    """Waypoint times and states of the time-optimal search (module notes).

    Parameters
    ----------
    positions : ndarray, shape (n, dof)
    limits : Limits
    start_state : (velocity, acceleration) or None
        Fixed state at waypoint 0 (default rest); the last waypoint is always at rest.
    """

    def __init__(self, positions, limits, start_state=None):
        self.positions = positions
        n, dof = positions.shape
        self.bounds = Bounds(limits, dof)
        self.velocities = np.zeros((n, dof))
        self.accelerations = np.zeros((n, dof))
        if start_state is not None:
            self.velocities[0], self.accelerations[0] = start_state
        # A joint on a range end at a waypoint passes it at rest, accelerating inwards (or not).
        self.at_lower = positions <= self.bounds.lower
        self.at_upper = positions >= self.bounds.upper
        self.at_lower[[0, -1]] = self.at_upper[[0, -1]] = False
        self.held = np.zeros((n, dof), dtype=bool)
        self._changed = np.zeros(n, dtype=bool)  # waypoints whose states hold() changed
        self.sweeps = 0

    def pinned(self, velocities, accelerations, waypoints=slice(None)):
        """The states with every joint on a range end (at ``waypoints``) at rest there.

        Also at rest: the states :meth:`hold` set there.
        """
        return _rest_where(
            velocities,
            accelerations,
            self.at_lower[waypoints],
            self.at_upper[waypoints],
            self.held[waypoints],
        )

    def hold(self, waypoints, joint):
        """Keep ``joint`` at rest at the interior ones of ``waypoints`` from now on.

        For a state the exact check found taking the joint out of its range: a piece with both
        ends at rest is monotone.
        """
        for waypoint in waypoints:
            if 0 < waypoint < self.positions.shape[0] - 1:
                self.held[waypoint, joint] = True
                self._changed[waypoint] = True
        self.velocities, self.accelerations = self.pinned(self.velocities, self.accelerations)

    def refine(self):
        """Search again from the states :meth:`hold` changed: ``(times, v, a)`` or None.

        Only the intervals next to a changed state are fitted again; then every state moves
        again, with fresh steps (searching only near the changed states leaves the others where a
        held state no longer suits them, and the plans come out longer).
        """
        n = self.positions.shape[0]
        changed = np.flatnonzero(self._changed)
        touched = np.unique(np.clip(np.concatenate([changed - 1, changed]), 0, n - 2))
        intervals, durations = self.intervals.copy(), self.durations.copy()
        intervals[touched], durations[touched] = self.interval_durations(intervals=touched)
        intervals, durations = self._fitted(
            self.velocities, self.accelerations, intervals, durations
        )
        if not np.all(np.isfinite(intervals)):
            return None
        self._changed[:] = False
        intervals = self._coordinate_search(intervals, durations)
        times = np.concatenate([[0.0], np.cumsum(intervals)])
        return times, self.velocities.copy(), self.accelerations.copy()

    def interval_durations(
        self, velocities=None, accelerations=None, intervals=slice(None), hint=None
    ):
        """:func:`common_durations` of the intervals (all, or a slice / index array of them)."""
        v = self.velocities if velocities is None else velocities
        a = self.accelerations if accelerations is None else accelerations
        q = self.positions
        starts = np.arange(q.shape[0] - 1)[intervals]
        return common_durations(
            q[starts],
            v[starts],
            a[starts],
            q[starts + 1],
            v[starts + 1],
            a[starts + 1],
            self.bounds,
            hint,
        )

    def solve(self):
        """Run the search; returns ``(times, velocities, accelerations, report)``, or None.

        ``times`` start at 0 (s); velocities and accelerations shape (n, dof). None when no
        duration of some interval meets the limits (only a moving start state can do that).
        """
        intervals, durations = self._resting_durations()
        if not np.all(np.isfinite(intervals)):
            return None
        initial = float(intervals.sum())
        intervals, durations = self._spline_states(intervals, durations)
        intervals = self._coordinate_search(intervals, durations)
        times = np.concatenate([[0.0], np.cumsum(intervals)])
        report = {
            'method': 'time-optimal (interval durations and waypoint states)',
            'rest_at_every_waypoint_duration': initial,
            'searched_duration': float(times[-1]),
            'iterations': self.sweeps,
        }
        return times, self.velocities.copy(), self.accelerations.copy(), report

    def _resting_durations(self):
        """Step 1: :meth:`interval_durations` with every state zero (exact from rest).

        ``(intervals, joint_durations)``; searched only from a moving start or a waypoint
        outside the ranges.
        """
        q, bounds = self.positions, self.bounds
        inside = np.all((q >= bounds.lower) & (q <= bounds.upper))
        if not inside or np.any(self.velocities[0]) or np.any(self.accelerations[0]):
            return self.interval_durations()
        durations = rest_to_rest_durations(q[:-1], q[1:], bounds)
        return durations.max(axis=1), durations

    def _spline_states(self, intervals, durations):
        """Step 2: states of the clamped cubic spline at the current times, while they pay.

        Then the same states with every joint that turns back at a waypoint turning there
        (at rest, accelerating back at ``_TURN`` of its limit), if that pays.
        """
        q = self.positions
        if q.shape[0] < 3:
            return intervals, durations
        start = [(1, self.velocities[0])]
        for _ in range(_SPLINE_ROUNDS):
            times = np.concatenate([[0.0], np.cumsum(intervals)])
            spline = make_interp_spline(
                times, q, k=3, bc_type=(start, [(1, np.zeros(q.shape[1]))])
            )
            v, a = self.velocities.copy(), self.accelerations.copy()
            v[1:-1], a[1:-1] = self._within_reach(spline(times[1:-1], 1), spline(times[1:-1], 2))
            paid, intervals, durations = self._if_shorter(v, a, intervals, durations)
            if not paid:
                break
        before, after = q[1:-1] - q[:-2], q[2:] - q[1:-1]
        turning = before * after < 0
        v, a = self.velocities.copy(), self.accelerations.copy()
        v[1:-1][turning] = 0.0
        a[1:-1] = np.where(
            turning, -np.sign(before) * _TURN * _finite_or(self.bounds.derivative[1], 0.0), a[1:-1]
        )
        return self._if_shorter(v, a, intervals, durations)[1:]

    def _if_shorter(self, v, a, intervals, durations):
        """Take the states ``v``, ``a`` (pinned, then fitted) if their intervals are shorter.

        Returns ``(taken, intervals, joint_durations)``.
        """
        v, a = self.pinned(v, a)
        candidate, joint_durations = self._fitted(
            v, a, *self.interval_durations(v, a, hint=durations)
        )
        if not np.all(np.isfinite(candidate)) or candidate.sum() >= intervals.sum():
            return False, intervals, durations
        self.velocities, self.accelerations = v, a
        return True, candidate, joint_durations

    def _within_reach(self, velocities, accelerations):
        """Interior spline states, shape (n - 2, dof), limited so the intervals can fit.

        Each state is clipped to the velocity and acceleration limits (a state beyond them fits
        no duration). Where a joint turns back at a waypoint and the spline's velocity there
        would carry it past the waypoint further than the room to its range end
        (``v^2 / (2 |a|)`` at the spline's own acceleration), it turns at the waypoint instead:
        at rest, accelerating back. Then :meth:`_fitted` seldom has anything to shrink.
        """
        q, bounds = self.positions, self.bounds
        v = np.clip(velocities, -bounds.derivative[0], bounds.derivative[0])
        a = np.clip(accelerations, -bounds.derivative[1], bounds.derivative[1])
        before, after = q[1:-1] - q[:-2], q[2:] - q[1:-1]
        peak = before > 0  # a joint turning back at its peak (else at its trough)
        room = np.where(peak, bounds.upper - q[1:-1], q[1:-1] - bounds.lower)
        overshoot = v**2 / (2 * np.maximum(np.abs(a), _SMALLEST_TURN * bounds.derivative[1]))
        turn = (before * after < 0) & (overshoot >= room)
        v = np.where(turn, 0.0, v)
        a = np.where(turn & peak, np.minimum(a, 0.0), a)
        a = np.where(turn & ~peak, np.maximum(a, 0.0), a)
        return v, a

    def _fitted(self, v, a, candidate, joint_durations):
        """Durations once no joint leaves a range: ``(intervals, joint_durations)``.

        A joint no duration fits (it leaves a range) has its states (``v``, ``a``, changed in
        place) at that interval's ends halved, and after ``_SHRINK_STEPS`` halvings set to rest;
        where every joint fits alone but not all at once, the joints that fail at the longest
        of their durations (they overshoot further when the interval lasts longer). Only the
        intervals next to a changed state are fitted again. From rest every interval fits.
        """
        q = self.positions
        for attempt in range(_SHRINK_STEPS + q.shape[0]):
            bad = ~np.isfinite(joint_durations)
            if not bad.any():
                failed = np.flatnonzero(~np.isfinite(candidate))
                if failed.size == 0:
                    break
                terms = IntervalTerms(
                    q[failed],
                    v[failed],
                    a[failed],
                    q[failed + 1],
                    v[failed + 1],
                    a[failed + 1],
                    self.bounds,
                )
                longest = joint_durations[failed].max(axis=1, keepdims=True)
                failing = ~terms.feasible(filled(longest, terms.shape))
                failing[~failing.any(axis=1)] = True  # none alone: all of them
                bad[failed] = failing
            changed = np.zeros(v.shape, dtype=bool)
            changed[:-1] |= bad
            changed[1:] |= bad
            changed[[0, -1]] = False
            factor = 0.5 if attempt < _SHRINK_STEPS else 0.0
            v[changed] *= factor
            a[changed] *= factor
            waypoints = changed.any(axis=1)
            refit = np.flatnonzero(waypoints[:-1] | waypoints[1:])
            # The durations before the shrink are the hint (unless some joint had none).
            candidate[refit], joint_durations[refit] = self.interval_durations(
                v, a, intervals=refit, hint=joint_durations[refit]
            )
        return candidate, joint_durations

    def _coordinate_search(self, intervals, durations):
        """Step 3: pattern moves of each interior state, one parity of waypoints at a time.

        The result is also kept as ``self.intervals`` and ``self.durations``.
        """
        q, v, a = self.positions, self.velocities, self.accelerations
        n, dof = q.shape
        if n < 3:
            self.intervals, self.durations = intervals, durations
            return intervals
        moves = _MOVES
        scales = [
            np.maximum(np.abs(x), _SMALLEST_STEP * _finite_or(limit, 1.0))
            for x, limit in ((v, self.bounds.derivative[0]), (a, self.bounds.derivative[1]))
        ]
        steps = [np.full((n, dof), _FIRST_STEP), np.full((n, dof), _FIRST_STEP)]
        for _ in range(_SEARCH_SWEEPS):
            self.sweeps += 1
            before = intervals.sum()
            for parity in (1, 2):
                k = np.arange(parity, n - 1, 2)
                if k.size:
                    intervals = self._move(k, moves, scales, steps, intervals, durations)
            if intervals.sum() > before * (1 - _SWEEP_GAIN):
                break  # a sweep that gains this little leaves little for the next
        self.intervals, self.durations = intervals, durations
        return intervals

    def _move(self, k, moves, scales, steps, intervals, durations):
        """One pattern step of the states at waypoints ``k`` (no two share an interval).

        Only the joints that (nearly) set one of a waypoint's two intervals move: the others
        cannot shorten it.
        """
        q, v, a = self.positions, self.velocities, self.accelerations
        binding = (durations[k - 1] >= _BINDING * intervals[k - 1, None]) | (
            durations[k] >= _BINDING * intervals[k, None]
        )
        rows, joints = np.nonzero(binding)
        if rows.size == 0:
            return intervals
        at = k[rows]  # the waypoint of each moving (waypoint, joint) pair
        # Candidates, shape (P, C): each pair's moves, everything else unchanged.
        velocity = (
            v[at, joints][:, None]
            + moves[None, :, 0] * (steps[0] * scales[0])[at, joints][:, None]
        )
        acceleration = (
            a[at, joints][:, None]
            + moves[None, :, 1] * (steps[1] * scales[1])[at, joints][:, None]
        )
        velocity, acceleration = self._pinned_pairs(velocity, acceleration, at, joints)

        def column(x, index):
            return filled(x[index, joints][:, None], velocity.shape)

        # Both intervals of every candidate in one batch: (2P, C). A candidate that needs longer
        # than the hint bracket's top (1.5 times the current duration) cannot win; it counts as
        # infeasible, without growing the bracket. One that needs less than the bracket gets its
        # low end: the next sweep starts from there.
        start_q = np.concatenate([column(q, at - 1), column(q, at)])
        end_q = np.concatenate([column(q, at), column(q, at + 1)])
        bounds = self.bounds.for_joints(np.concatenate([joints, joints]))
        terms = IntervalTerms(
            start_q,
            np.concatenate([column(v, at - 1), velocity]),
            np.concatenate([column(a, at - 1), acceleration]),
            end_q,
            np.concatenate([velocity, column(v, at + 1)]),
            np.concatenate([acceleration, column(a, at + 1)]),
            bounds,
        )
        both = search_durations(
            terms,
            start_q,
            end_q,
            bounds,
            np.concatenate([column(durations, at - 1), column(durations, at)]),
            growth=(),
            lowering=0,
        )
        before, after = both[: rows.size], both[rows.size :]
        others_before = _others(durations[k - 1])[rows, joints][:, None]
        others_after = _others(durations[k])[rows, joints][:, None]
        cost = np.maximum(before, others_before) + np.maximum(after, others_after)  # (P, C)
        best = np.argmin(cost, axis=1)
        pairs = np.arange(rows.size)
        improved = cost[pairs, best] < cost[:, 0] - 1e-12
        old = v[k].copy(), a[k].copy()
        v[at, joints] = np.where(improved, velocity[pairs, best], v[at, joints])
        a[at, joints] = np.where(improved, acceleration[pairs, best], a[at, joints])
        # The joints' durations with their chosen moves; the common duration of each interval
        # checked for all its joints together, and the moves of a waypoint kept where its two
        # intervals got shorter.
        chosen = np.concatenate([durations[k - 1], durations[k]])  # (2K, dof)
        chosen[rows, joints] = np.where(improved, before[pairs, best], chosen[rows, joints])
        chosen[k.size + rows, joints] = np.where(
            improved, after[pairs, best], chosen[k.size + rows, joints]
        )
        touched = np.concatenate([k - 1, k])
        new_intervals = grown_until_feasible(
            IntervalTerms(
                q[touched],
                v[touched],
                a[touched],
                q[touched + 1],
                v[touched + 1],
                a[touched + 1],
                self.bounds,
            ),
            chosen.max(axis=1),
        )
        gain = (intervals[k - 1] + intervals[k]) - (
            new_intervals[: k.size] + new_intervals[k.size :]
        )
        keep = np.isfinite(gain) & (gain > 0)
        v[k] = np.where(keep[:, None], v[k], old[0])
        a[k] = np.where(keep[:, None], a[k], old[1])
        for offset, index in ((0, k - 1), (k.size, k)):
            part = slice(offset, offset + k.size)
            intervals[index] = np.where(keep, new_intervals[part], intervals[index])
            durations[index] = np.where(keep[:, None], chosen[part], durations[index])
        shrink = ~(improved & keep[rows])
        for step in steps:
            step[at, joints] = np.where(
                shrink, step[at, joints] / 2, step[at, joints] * _STEP_GROWTH
            )
        return intervals

    def _pinned_pairs(self, velocities, accelerations, waypoints, joints):
        """:meth:`pinned` for candidates of (waypoint, joint) pairs, shape (P, C)."""
        return _rest_where(
            velocities,
            accelerations,
            self.at_lower[waypoints, joints][:, None],
            self.at_upper[waypoints, joints][:, None],
            self.held[waypoints, joints][:, None],
        )


def _rest_where(velocities, accelerations, lower, upper, held):
    """States at rest where on a range end (accelerating inwards only) or held (at rest)."""
    velocities = np.where(lower | upper | held, 0.0, velocities)
    accelerations = np.where(lower, np.maximum(accelerations, 0.0), accelerations)
    accelerations = np.where(upper, np.minimum(accelerations, 0.0), accelerations)
    return velocities, np.where(held, 0.0, accelerations)


def _others(durations):
    """For each joint, the largest duration among the other joints: shape like ``durations``."""
    if durations.shape[-1] == 1:
        return np.zeros_like(durations)
    ordered = np.sort(durations, axis=-1)
    top, second = ordered[..., -1:], ordered[..., -2:-1]
    return np.where(durations >= top, second, top)


def _finite_or(values, default):
    return np.where(np.isfinite(values), values, default)


def interval_need(trajectory, limits):
    """Per piece, the factor its duration would need for its tightest limit (exact peaks).

    ``max(v / v_max, sqrt(a / a_max), cbrt(j / j_max))`` over joints, shape (m,).
    """
    return need_and_usage(trajectory, limits)[0]


def need_and_usage(trajectory, limits):
    """:func:`interval_need` and the whole plan's :meth:`Limits.usage`, from one peak search."""
    limited = limits.for_dof(trajectory.dof)
    usage = np.zeros((3, trajectory.dof))
    if not limited:
        return np.zeros(len(trajectory.breakpoints) - 1), LimitUsage(*usage)
    orders = np.array([order for order, _ in limited])
    peaks = peak_abs(trajectory, orders, per_piece=True)  # (orders, m, dof)
    pieces = peaks / np.array([limit for _, limit in limited])[:, None, :]
    usage[orders - 1] = pieces.max(axis=1)
    need = (pieces.max(axis=2) ** (1.0 / orders[:, None])).max(axis=0)
    return need, LimitUsage(*usage)


def resized_times(build, times, limits, rounds=_RESIZE_ROUNDS):
    """Duration-only timing: intervals resized by their exact need, then scaled onto the limits.

    Parameters
    ----------
    build : callable
        ``build(times) -> Trajectory`` whose pieces are the waypoint intervals.
    times : ndarray, shape (n,)
        Starting times (e.g. :meth:`Limits.assign_times`).
    limits : Limits

    Returns
    -------
    times : ndarray, shape (n,)
        The shortest times found, scaled so the tightest limit is met exactly.
    report : dict
    """
    start = times[0]
    best, best_duration, initial = None, np.inf, None
    rounds_run = 0
    for _ in range(rounds):
        rounds_run += 1
        trajectory = build(times)
        scale = limits.scale_factor(trajectory)
        times = start + (times - start) * scale
        duration = times[-1] - start
        if initial is None:
            initial = duration
        if duration < best_duration * (1 - 1e-4):
            best, best_duration = times, duration
        elif duration >= best_duration:
            break
        trajectory = build(times)
        need = interval_need(trajectory, limits)
        if need.size != times.size - 1:
            break
        times = start + np.concatenate([[0.0], np.cumsum(np.diff(times) * np.maximum(need, 0.3))])
    report = {
        'method': 'resized intervals (durations only)',
        'uniform_duration': float(initial),
        'searched_duration': float(best_duration),
        'iterations': rounds_run,
    }
    return best, report
