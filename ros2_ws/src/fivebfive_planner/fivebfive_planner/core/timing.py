"""Time-optimal waypoint times: 5-B-5's times and waypoint states, and the others' times.

For 5-B-5 (degree 5) the search runs over the waypoint times and the states (velocity and
acceleration of every joint) at the interior waypoints. With a state prescribed at every interior
waypoint the quintic NURBS through them (:func:`~fivebfive_planner.core.nurbs.make_interp_nurbs`
with ``point_derivatives``, knots of multiplicity 3) is, piece by piece, the quintic with those end
states, so each interval depends only on its own duration and its two end states. That makes the
search local:

1. **Start**: every state zero (a rest-to-rest quintic per interval: monotone, so inside the ranges
   whenever the waypoints are) and each interval as short as its limits allow.
2. **Spline states**: the velocities and accelerations of the clamped cubic spline through the
   waypoints at the current times, intervals re-fitted, repeated while the total shrinks (a state
   that takes an interval outside the ranges is zeroed).
3. **Coordinate search**: each interior state moves in a small pattern (velocity and acceleration
   up and down, step halved where nothing improves), all waypoints of one parity at once (their
   intervals are disjoint) and each joint on its own, keeping the move that most shortens the two
   intervals it touches.

An interval's shortest duration for given end states is found by bisection on a feasibility test
at ``_NODES`` points of the interval (velocity, acceleration, jerk and the ranges), where each
derivative is ``P h^-k + V h^(1-k) + A h^(2-k)`` with terms fixed by the states (the Hermite
basis, precomputed). Sampling may miss a peak between nodes by a little; the planner then makes the
result exact (:func:`~fivebfive_planner.core.planners.plan_5b5`).

The other planners' shapes are fixed by their times alone; :func:`resized_times` gives them (and
5-B-5 of degree 3, or optimised for jerk) the duration-only version: each interval is stretched or
shrunk by how far its exact peaks are from the limits, then the plan is scaled onto them, keeping
the shortest.
"""

import numpy as np
from scipy.interpolate import make_interp_spline

from .extremes import peak_abs

_NODES = np.linspace(0.0, 1.0, 13)
_BISECTION_STEPS = 22
_SHORTEST = 1e-3  # s: the shortest interval (repeated waypoints keep strictly increasing times)
_GROWTH_STEPS = 12  # factor-1.5 growths of the rest-to-rest guess before an interval is infeasible
_COMMON_GROWTH, _COMMON_GROWTH_STEPS = 1.03, 24
_SPLINE_ROUNDS = 4
_SEARCH_SWEEPS = 6
_FIRST_STEP = 0.3  # of the state's scale
_RESIZE_ROUNDS = 12
# Peak |v|, |a|, |j| of the rest-to-rest quintic over distance D in time T:
# 15/8 D/T, 10/sqrt(3) D/T^2, 60 D/T^3.
_REST_TO_REST_PEAKS = (15 / 8, 10 / np.sqrt(3), 60.0)
# The quintic Hermite basis on s in [0, 1], lowest power first: q(s) = q0 H0 + h v0 H1 +
# h^2 a0 H2 + q1 H3 + h v1 H4 + h^2 a1 H5.
_HERMITE = np.array(
    [
        [1, 0, 0, -10, 15, -6],
        [0, 1, 0, -6, 8, -3],
        [0, 0, 0.5, -1.5, 1.5, -0.5],
        [0, 0, 0, 10, -15, 6],
        [0, 0, 0, -4, 7, -3],
        [0, 0, 0, 0.5, -1, 0.5],
    ]
)


def _basis_at_nodes():
    """``B[k, b, i]``: the k-th s-derivative of basis function b at node i, k = 0..3."""
    powers = _NODES[:, None] ** np.arange(6)[None, :]  # (nodes, 6)
    table = []
    coefficients = _HERMITE.copy()
    for _ in range(4):
        table.append(coefficients @ powers.T)
        coefficients = np.concatenate(
            [coefficients[:, 1:] * np.arange(1, 6)[None, :], np.zeros((6, 1))], axis=1
        )
    return np.stack(table)


_BASIS = _basis_at_nodes()


class Bounds:
    """What an interval must respect, per item: arrays broadcasting with the interval batch.

    Attributes
    ----------
    lower, upper : ndarray
        Position range (rad); -inf / inf without ranges.
    derivative : list of ndarray
        Velocity, acceleration and jerk limits (inf where unlimited).
    """

    def __init__(self, limits, dof):
        orders = dict(limits.for_dof(dof))
        self.derivative = [orders.get(order, np.full(dof, np.inf)) for order in (1, 2, 3)]
        ranges = limits.ranges_for_dof(dof)
        self.lower, self.upper = (
            (np.full(dof, -np.inf), np.full(dof, np.inf)) if ranges is None else ranges
        )

    def expanded(self, shape):
        """The bounds for items of ``shape`` (..., dof) with one trailing node axis."""
        view = Bounds.__new__(Bounds)
        view.lower, view.upper = (np.broadcast_to(b, shape)[..., None] for b in self.range)
        view.derivative = [np.broadcast_to(b, shape)[..., None] for b in self.derivative]
        return view

    @property
    def range(self):
        """Tuple of ndarray: ``(lower, upper)``."""
        return self.lower, self.upper


def _terms(q0, v0, a0, q1, v1, a1):
    """Per order k = 0..3 the terms (P, V, A), shape (..., nodes).

    ``q^(k) = P / h^k + V / h^(k - 1) + A / h^(k - 2)`` at the nodes.
    """
    terms = []
    for k in range(4):
        b = _BASIS[k]
        if k == 0:
            fixed = q0[..., None] * b[0] + q1[..., None] * b[3]
        else:
            fixed = (q1 - q0)[..., None] * b[3]  # H0^(k) = -H3^(k) for k >= 1
        terms.append(
            (
                fixed,
                v0[..., None] * b[1] + v1[..., None] * b[4],
                a0[..., None] * b[2] + a1[..., None] * b[5],
            )
        )
    return terms


def _feasible(terms, h, bounds):
    """Whether each item meets its bounds at every node for duration ``h`` (shape (...))."""
    hh = h[..., None]
    fixed, velocity, acceleration = terms[0]
    q = fixed + hh * (velocity + hh * acceleration)
    ok = np.all((q >= bounds.lower - 1e-12) & (q <= bounds.upper + 1e-12), axis=-1)
    inverse = 1.0 / hh
    for k in range(1, 4):
        fixed, velocity, acceleration = terms[k]
        scale = inverse ** (k - 1)
        value = scale * (fixed * inverse + velocity + acceleration * hh)
        ok &= np.all(np.abs(value) <= bounds.derivative[k - 1], axis=-1)
    return ok


def shortest_durations(q0, v0, a0, q1, v1, a1, bounds):
    """Shortest duration of each quintic with the given end states that meets ``bounds``.

    Parameters
    ----------
    q0, v0, a0, q1, v1, a1 : ndarray, shape (..., dof)
        End states (rad, rad/s, rad/s^2).
    bounds : Bounds

    Returns
    -------
    ndarray, shape (..., dof)
        Seconds, per joint (sampled at the nodes, to the bisection's resolution); inf where no
        duration up to ``1.5^_GROWTH_STEPS`` times the rest-to-rest one is feasible.
    """
    terms = _terms(q0, v0, a0, q1, v1, a1)
    bounds = bounds.expanded(q0.shape)
    distance = np.abs(q1 - q0)
    guess = np.full(q0.shape, _SHORTEST)
    for order, peak in enumerate(_REST_TO_REST_PEAKS):
        limit = bounds.derivative[order][..., 0]
        guess = np.maximum(guess, (peak * distance / limit) ** (1.0 / (order + 1)))
    high = guess
    feasible = _feasible(terms, high, bounds)
    for _ in range(_GROWTH_STEPS):
        if feasible.all():
            break
        high = np.where(feasible, high, high * 1.5)
        feasible = _feasible(terms, high, bounds)
    low = np.minimum(np.full(q0.shape, _SHORTEST), high)
    for _ in range(_BISECTION_STEPS):
        middle = np.sqrt(low * high)
        ok = _feasible(terms, middle, bounds)
        high, low = np.where(ok, middle, high), np.where(ok, low, middle)
    return np.where(feasible, high, np.inf)


def common_durations(q0, v0, a0, q1, v1, a1, bounds):
    """Shortest duration at which every joint of each interval meets ``bounds`` at once.

    Parameters as :func:`shortest_durations`. A joint with nonzero end states need not stay
    feasible when its interval lasts longer than its own shortest duration (it overshoots
    further), so the largest of the joints' shortest durations is checked for all of them and
    grown in small steps where one fails.

    Returns
    -------
    durations : ndarray, shape (...)
        Seconds; inf where no duration was found.
    joint_durations : ndarray, shape (..., dof)
        :func:`shortest_durations`.
    """
    joint_durations = shortest_durations(q0, v0, a0, q1, v1, a1, bounds)
    terms = _terms(q0, v0, a0, q1, v1, a1)
    expanded = bounds.expanded(q0.shape)
    durations = joint_durations.max(axis=-1)

    def feasible(h):
        finite = np.isfinite(h)
        safe = np.where(finite, h, 1.0)
        return finite & _feasible(terms, np.broadcast_to(safe[..., None], q0.shape), expanded).all(
            axis=-1
        )

    ok = feasible(durations)
    for _ in range(_COMMON_GROWTH_STEPS):
        if ok.all():
            break
        durations = np.where(ok, durations, durations * _COMMON_GROWTH)
        ok = feasible(durations)
    return np.where(ok, durations, np.inf), joint_durations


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
        self.sweeps = 0

    def interval_durations(self, velocities=None, accelerations=None, intervals=slice(None)):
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
        )

    def solve(self):
        """Run the search; returns ``(times, velocities, accelerations, report)``, or None.

        ``times`` start at 0 (s); velocities and accelerations shape (n, dof). None when no
        duration of some interval meets the limits (only a moving start state can do that).
        """
        intervals, durations = self.interval_durations()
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

    def _spline_states(self, intervals, durations):
        """Step 2: states of the clamped cubic spline at the current times, while they pay."""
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
            v[1:-1], a[1:-1] = spline(times[1:-1], 1), spline(times[1:-1], 2)
            candidate, joint_durations = self.interval_durations(v, a)
            # A joint no duration fits (it leaves a range) is held at rest at that interval's
            # ends; then all of an interval's joints, if they still fail together.
            for _ in range(q.shape[0]):
                bad = ~np.isfinite(joint_durations)
                if not bad.any():
                    bad = np.broadcast_to(~np.isfinite(candidate)[:, None], bad.shape)
                if not bad.any():
                    break
                at_rest = np.zeros(v.shape, dtype=bool)
                at_rest[:-1] |= bad
                at_rest[1:] |= bad
                at_rest[[0, -1]] = False
                v[at_rest], a[at_rest] = 0.0, 0.0
                candidate, joint_durations = self.interval_durations(v, a)
            if not np.all(np.isfinite(candidate)) or candidate.sum() >= intervals.sum():
                break
            intervals, durations = candidate, joint_durations
            self.velocities, self.accelerations = v, a
        return intervals, durations

    def _coordinate_search(self, intervals, durations):
        """Step 3: pattern moves of each interior state, one parity of waypoints at a time."""
        q, v, a = self.positions, self.velocities, self.accelerations
        n, dof = q.shape
        if n < 3:
            return intervals
        moves = np.array(
            [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1), (1, -1), (-1, 1)], float
        )
        scales = [
            np.maximum(np.abs(x), 0.05 * _finite_or(limit, 1.0))
            for x, limit in ((v, self.bounds.derivative[0]), (a, self.bounds.derivative[1]))
        ]
        steps = [np.full((n, dof), _FIRST_STEP), np.full((n, dof), _FIRST_STEP)]
        for _ in range(_SEARCH_SWEEPS):
            self.sweeps += 1
            for parity in (1, 2):
                k = np.arange(parity, n - 1, 2)
                if k.size:
                    intervals = self._move(k, moves, scales, steps, intervals, durations)
        return intervals

    def _move(self, k, moves, scales, steps, intervals, durations):
        """One pattern step of the states at waypoints ``k`` (no two share an interval)."""
        q, v, a = self.positions, self.velocities, self.accelerations
        dof = q.shape[1]
        # Candidates, shape (K, C, dof): each joint's own moves, the other joints unchanged.
        velocity = v[k][:, None, :] + moves[None, :, 0, None] * (steps[0] * scales[0])[k][:, None]
        acceleration = (
            a[k][:, None, :] + moves[None, :, 1, None] * (steps[1] * scales[1])[k][:, None]
        )

        def at(x, index):
            return np.broadcast_to(x[index][:, None, :], velocity.shape)

        before = shortest_durations(
            at(q, k - 1), at(v, k - 1), at(a, k - 1), at(q, k), velocity, acceleration, self.bounds
        )
        after = shortest_durations(
            at(q, k), velocity, acceleration, at(q, k + 1), at(v, k + 1), at(a, k + 1), self.bounds
        )
        cost = np.maximum(before, _others(durations[k - 1])[:, None, :]) + np.maximum(
            after, _others(durations[k])[:, None, :]
        )  # (K, C, dof)
        best = np.argmin(cost, axis=1)  # (K, dof)
        rows, joints = np.arange(k.size)[:, None], np.arange(dof)[None, :]
        improved = cost[rows, best, joints] < cost[:, 0, :] - 1e-12
        old = v[k].copy(), a[k].copy()
        v[k] = np.where(improved, velocity[rows, best, joints], v[k])
        a[k] = np.where(improved, acceleration[rows, best, joints], a[k])
        # The moves of a waypoint's joints together: kept where its two intervals, checked for
        # every joint at their common duration, got shorter.
        touched = np.concatenate([k - 1, k])
        new_intervals, new_durations = self.interval_durations(intervals=touched)
        gain = (intervals[k - 1] + intervals[k]) - (
            new_intervals[: k.size] + new_intervals[k.size :]
        )
        keep = np.isfinite(gain) & (gain > 0)
        v[k] = np.where(keep[:, None], v[k], old[0])
        a[k] = np.where(keep[:, None], a[k], old[1])
        for offset, index in ((0, k - 1), (k.size, k)):
            part = slice(offset, offset + k.size)
            intervals[index] = np.where(keep, new_intervals[part], intervals[index])
            durations[index] = np.where(keep[:, None], new_durations[part], durations[index])
        shrink = ~(improved & keep[:, None])
        for step in steps:
            step[k] = np.where(shrink, step[k] / 2, step[k])
        return intervals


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
    need = np.zeros(len(trajectory.breakpoints) - 1)
    for order, limit in limits.for_dof(trajectory.dof):
        usage = (peak_abs(trajectory, order, per_piece=True) / limit).max(axis=1)
        need = np.maximum(need, usage ** (1.0 / order))
    return need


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
