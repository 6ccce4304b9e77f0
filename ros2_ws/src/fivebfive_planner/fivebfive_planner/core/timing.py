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
   that takes a joint outside its range is halved, then set to rest).
3. **Coordinate search**: each interior state moves in a small pattern (velocity and acceleration
   up and down and diagonally, step halved where nothing improves and doubled where a move
   pays), all waypoints of one parity at once (their intervals are disjoint) and each joint on
   its own, keeping the move that most shortens the two intervals it touches. Only joints that
   (nearly) set one of those intervals move; a waypoint's moves are then checked for all its
   joints together.

Joints on a range end at a waypoint pass it at rest, accelerating inwards;
:meth:`HermiteTiming.hold` keeps a joint at rest where the planner's exact check found it out of
range, and :meth:`HermiteTiming.refine` searches again from there.

An interval's shortest duration for given end states is found by bisection on a feasibility test
at ``_NODES`` points of the interval (velocity, acceleration, jerk and the ranges, the ranges also
half-way between the nodes), where each derivative is ``P h^-k + V h^(1-k) + A h^(2-k)`` with
terms fixed by the states (the Hermite basis, precomputed). Sampling may miss a peak between
nodes by a little; the planner then makes the result exact
(:func:`~fivebfive_planner.core.planners.plan_5b5`).

The other planners' shapes are fixed by their times alone; :func:`resized_times` gives them (and
5-B-5 of degree 3, or optimised for jerk) the duration-only version: each interval is stretched or
shrunk by how far its exact peaks are from the limits, then the plan is scaled onto them, keeping
the shortest.
"""

import numpy as np
from scipy.interpolate import make_interp_spline

from .extremes import peak_abs
from .limits import LimitUsage

# Beyond this many waypoints 5-B-5 gets resized intervals instead of the state search, whose cost
# grows with the waypoints and would hold up a node (the benchmark prints it for 10 and 100).
TIME_OPTIMAL_MAX_WAYPOINTS = 100
_NODES = np.linspace(0.0, 1.0, 11)
_BISECTION_STEPS = 12
_BRACKET = 8.0  # the bisection starts on [rest-to-rest / _BRACKET, feasible]
_HINT_BRACKET, _HINT_BISECTION_STEPS = 1.5, 8
_SHORTEST = 1e-3  # s: the shortest interval (repeated waypoints keep strictly increasing times)
# Growths of the first guess, in turn, before an interval counts as infeasible: small steps where
# the answer usually is, then large ones (a joint carried out of its range is infeasible at every
# duration, and each step costs a test of the whole batch).
_GROWTH = (1.5, 1.5, 4.0, 4.0, 4.0, 4.0)
_MOVE_GROWTH = (1.5,)  # the same for a candidate move, from 1.5 times its current duration
_LOWERING_STEPS = 12  # moves of the bracket's low end by the bracket's ratio
_COMMON_GROWTH, _COMMON_GROWTH_STEPS = 1.05, 6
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


def _basis_at(points):
    """``B[k, b, i]``: the k-th s-derivative of basis function b at ``points[i]``, k = 0..3."""
    powers = points[:, None] ** np.arange(6)[None, :]  # (points, 6)
    table = []
    coefficients = _HERMITE.copy()
    for _ in range(4):
        table.append(coefficients @ powers.T)
        coefficients = np.concatenate(
            [coefficients[:, 1:] * np.arange(1, 6)[None, :], np.zeros((6, 1))], axis=1
        )
    return np.stack(table)


def _term_basis():
    """``T[t, r, i] @ (q0, v0, a0, q1, v1, a1)``: the term t of the checked row r at node i.

    The terms of ``q^(k) = h^(-k) (P + V h + A h^2)`` before normalising: P (t = 0, from the
    positions), V (t = 1, the velocities), A (t = 2, the accelerations). The rows: the position
    at the nodes and, to catch a range left between them, at the midpoints between nodes (the
    last repeated: the rows share one length); then velocity, acceleration and jerk at the
    nodes. Their powers of ``h`` are ``_ROW_POWERS``.
    """
    at_nodes = _basis_at(_NODES)
    between = _basis_at(np.append((_NODES[:-1] + _NODES[1:]) / 2, _NODES[-2:].mean()))
    rows = np.concatenate([at_nodes[:1], between[:1], at_nodes[1:]])  # (5, 6, nodes)
    table = np.zeros((3,) + rows.shape[:1] + rows.shape[2:] + (6,))
    for term in range(3):
        for end in (term, term + 3):
            table[term, :, :, end] = rows[:, end]
    return table


_POSITION_ROWS = 2
# The term basis with the position rows (ranges) and without, contiguous.
_TERM_BASES = {True: _term_basis(), False: np.ascontiguousarray(_term_basis()[:, _POSITION_ROWS:])}
# h^(-k) of each row: the two position rows, then k = 1..3
_ROW_POWERS = np.array([0, 0, -1, -2, -3], dtype=np.float32)


class Bounds:
    """What an interval must respect, per item: arrays broadcasting with the interval batch.

    Attributes
    ----------
    lower, upper : ndarray
        Position range (rad); -inf / inf without ranges.
    derivative : list of ndarray
        Velocity, acceleration and jerk limits (inf where unlimited).
    centre : ndarray
        The ranges' middles (0 without ranges).
    inverse_scale : ndarray, shape (5, ...)
        What :class:`_Terms` multiplies its rows by: ``1 / (half range + _RANGE_SLACK)`` for the
        two position rows (0 without ranges), then one over each derivative limit.
    """

    def __init__(self, limits, dof):
        orders = dict(limits.for_dof(dof))
        self.derivative = [orders.get(order, np.full(dof, np.inf)) for order in (1, 2, 3)]
        ranges = limits.ranges_for_dof(dof)
        self.ranged = ranges is not None
        self.lower, self.upper = (
            (np.full(dof, -np.inf), np.full(dof, np.inf)) if ranges is None else ranges
        )
        half = np.full(dof, np.inf) if ranges is None else (self.upper - self.lower) / 2
        self.centre = np.zeros(dof) if ranges is None else (self.upper + self.lower) / 2
        self.inverse_scale = 1.0 / np.stack([half + _RANGE_SLACK] * 2 + self.derivative)

    def for_joints(self, joints):
        """The bounds of the listed joints, shape (P, 1): for items of (joint, candidate) pairs."""
        view = Bounds.__new__(Bounds)
        view.ranged = self.ranged
        view.lower, view.upper = self.lower[joints, None], self.upper[joints, None]
        view.derivative = [b[joints, None] for b in self.derivative]
        view.centre = self.centre[joints, None]
        view.inverse_scale = self.inverse_scale[:, joints, None]
        return view


class _Terms:
    """The interval's values at the nodes as functions of its duration h, for a batch of items.

    ``q^(k) = h^(-k) (P + V h + A h^2)`` at every node, for the derivatives k = 1..3 and, with
    ranges, the position (k = 0, also between the nodes), normalised (derivatives divided by
    their limits, positions centred on the range and divided by its half width), so feasible
    means ``|value| <= 1`` everywhere: one fused test. Stored as (rows, nodes, items), the rows
    of :func:`_term_basis` and the items flattened, so every operation runs along the long,
    contiguous item axis; the factor ``h^(-k)`` is applied once the largest
    ``|P + V h + A h^2|`` over the nodes is known. Float32: the search needs durations to 1e-4,
    and the planner checks the result exactly in float64.
    """

    def __init__(self, q0, v0, a0, q1, v1, a1, bounds):
        self.shape = shape = q0.shape
        first = 0 if bounds.ranged else _POSITION_ROWS
        states = np.empty((6,) + shape)
        # Centred positions: the position rows' basis sums to one over q0 and q1, the
        # derivatives' to zero, so this centres the positions alone.
        for index, state in enumerate((q0 - bounds.centre, v0, a0, q1 - bounds.centre, v1, a1)):
            states[index] = state
        basis = _TERM_BASES[bounds.ranged]
        # A stack of small products: one large one would start BLAS threads.
        terms = basis @ states.reshape(6, -1)  # (3, rows, nodes, items): P, V, A
        # Each row's scale per item, flat like the items (rows, 1, items).
        scale = bounds.inverse_scale[first:]
        aligned = scale.reshape(
            scale.shape[:1] + (1,) * (len(shape) + 1 - scale.ndim) + scale.shape[1:]
        )
        terms *= _filled(aligned, scale.shape[:1] + shape).reshape(scale.shape[0], 1, -1)
        terms = terms.astype(np.float32)
        self.fixed, self.velocity, self.acceleration = terms
        self.powers = _ROW_POWERS[first:, None]

    def feasible(self, h):
        """Whether each item meets its bounds at every node for duration ``h`` (shape (...))."""
        hh = _filled(h, self.shape, np.float32).reshape(-1)
        value = self.acceleration * hh
        value += self.velocity
        value *= hh
        value += self.fixed
        np.abs(value, out=value)
        peak = value.max(axis=1)  # (rows, items)
        peak *= hh**self.powers
        return peak.max(axis=0).reshape(self.shape) <= 1.0


# rad added to each half range, so a waypoint on a range end counts as inside in float32
_RANGE_SLACK = 1e-6


def shortest_durations(q0, v0, a0, q1, v1, a1, bounds, hint=None):
    """Shortest duration of each quintic with the given end states that meets ``bounds``.

    Parameters
    ----------
    q0, v0, a0, q1, v1, a1 : ndarray, shape (..., dof)
        End states (rad, rad/s, rad/s^2).
    bounds : Bounds
    hint : ndarray, shape (..., dof), optional
        A duration near the answer (the search's current one): the bisection then starts on
        ``[hint / _HINT_BRACKET, hint * _HINT_BRACKET]`` instead of around the rest-to-rest one.

    Returns
    -------
    ndarray, shape (..., dof)
        Seconds, per joint (sampled at the nodes, to the bisection's resolution); inf where no
        duration up to ``prod(_GROWTH)`` times the first guess is feasible.
    """
    return _shortest_durations(_Terms(q0, v0, a0, q1, v1, a1, bounds), q0, q1, bounds, hint)


def _shortest_durations(terms, q0, q1, bounds, hint, growth=_GROWTH, lowering=_LOWERING_STEPS):
    """:func:`shortest_durations` with the interval's :class:`_Terms` already made.

    inf where no duration up to ``prod(growth)`` times the first guess is feasible. Without
    ``lowering`` steps an item feasible below the bracket gets (about) its low end.
    """
    if hint is not None and np.all(np.isfinite(hint)):
        guess, bracket, steps = hint * _HINT_BRACKET, _HINT_BRACKET**2, _HINT_BISECTION_STEPS
    else:
        guess, bracket, steps = rest_to_rest_durations(q0, q1, bounds), _BRACKET, _BISECTION_STEPS
    high = guess
    feasible = terms.feasible(high)
    for factor in growth:
        if feasible.all():
            break
        high = np.where(feasible, high, high * factor)
        feasible = terms.feasible(high)
    # The bracket moves down where its low end is feasible already (a shorter feasible duration
    # only makes the result better).
    low = np.maximum(guess / bracket, _SHORTEST)
    for _ in range(lowering):
        below = terms.feasible(low) & (low > _SHORTEST)
        if not below.any():
            break
        high = np.where(below, low, high)
        low = np.where(below, np.maximum(low / bracket, _SHORTEST), low)
    for _ in range(steps):
        middle = np.sqrt(low * high)
        ok = terms.feasible(middle)
        high, low = np.where(ok, middle, high), np.where(ok, low, middle)
    return np.where(feasible, high, np.inf)


def rest_to_rest_durations(q0, q1, bounds):
    """Exact shortest duration of each rest-to-rest quintic, ``q0`` to ``q1`` (shape (..., dof)).

    The largest of ``(peak D / limit)^(1/k)`` over the orders k (``_REST_TO_REST_PEAKS``), at
    least ``_SHORTEST``. The quintic is monotone, so it stays between its ends, and every longer
    duration meets the limits too.
    """
    distance = np.abs(q1 - q0)
    durations = np.full(distance.shape, _SHORTEST)
    for order, peak in enumerate(_REST_TO_REST_PEAKS):
        durations = np.maximum(
            durations, (peak * distance / bounds.derivative[order]) ** (1.0 / (order + 1))
        )
    return durations


def common_durations(q0, v0, a0, q1, v1, a1, bounds, hint=None):
    """Shortest duration at which every joint of each interval meets ``bounds`` at once.

    Parameters as :func:`shortest_durations` (``hint`` per joint). A joint with nonzero end
    states need not stay feasible when its interval lasts longer than its own shortest duration
    (it overshoots further), so the largest of the joints' shortest durations is checked for all
    of them and grown in small steps where one fails.

    Returns
    -------
    durations : ndarray, shape (...)
        Seconds; inf where no duration was found.
    joint_durations : ndarray, shape (..., dof)
        :func:`shortest_durations`.
    """
    terms = _Terms(q0, v0, a0, q1, v1, a1, bounds)
    joint_durations = _shortest_durations(terms, q0, q1, bounds, hint)
    durations = _grown_until_feasible(terms, joint_durations.max(axis=-1))
    return durations, joint_durations


def _grown_until_feasible(terms, durations):
    """``durations`` (shape (...)), each grown in small steps until all its joints are feasible.

    inf where none of the steps is.
    """

    def feasible(h):
        finite = np.isfinite(h)
        return finite & terms.feasible(np.where(finite, h, 1.0)[..., None]).all(axis=-1)

    ok = feasible(durations)
    for _ in range(_COMMON_GROWTH_STEPS):
        if ok.all():
            break
        durations = np.where(ok, durations, durations * _COMMON_GROWTH)
        ok = feasible(durations)
    return np.where(ok, durations, np.inf)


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
        then all of an interval's joints, if they still fail together. Only the intervals next
        to a changed state are fitted again. From rest every interval fits.
        """
        for attempt in range(_SHRINK_STEPS + self.positions.shape[0]):
            bad = ~np.isfinite(joint_durations)
            if not bad.any():
                bad = np.broadcast_to(~np.isfinite(candidate)[:, None], bad.shape)
            if not bad.any():
                break
            changed = np.zeros(v.shape, dtype=bool)
            changed[:-1] |= bad
            changed[1:] |= bad
            changed[[0, -1]] = False
            factor = 0.5 if attempt < _SHRINK_STEPS else 0.0
            v[changed] *= factor
            a[changed] *= factor
            waypoints = changed.any(axis=1)
            refit = np.flatnonzero(waypoints[:-1] | waypoints[1:])
            candidate[refit], joint_durations[refit] = self.interval_durations(
                v, a, intervals=refit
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
            return _filled(x[index, joints][:, None], velocity.shape)

        # Both intervals of every candidate in one batch: (2P, C). A candidate that needs far
        # longer than the current duration cannot win; it counts as infeasible. One that needs
        # less than the bracket gets its low end: the next sweep starts from there.
        start_q = np.concatenate([column(q, at - 1), column(q, at)])
        end_q = np.concatenate([column(q, at), column(q, at + 1)])
        bounds = self.bounds.for_joints(np.concatenate([joints, joints]))
        terms = _Terms(
            start_q,
            np.concatenate([column(v, at - 1), velocity]),
            np.concatenate([column(a, at - 1), acceleration]),
            end_q,
            np.concatenate([velocity, column(v, at + 1)]),
            np.concatenate([acceleration, column(a, at + 1)]),
            bounds,
        )
        both = _shortest_durations(
            terms,
            start_q,
            end_q,
            bounds,
            np.concatenate([column(durations, at - 1), column(durations, at)]),
            growth=_MOVE_GROWTH,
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
        new_intervals = _grown_until_feasible(
            _Terms(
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


def _filled(values, shape, dtype=float):
    """``values`` broadcast to a new array of ``shape`` (cheaper than ``np.broadcast_to``)."""
    array = np.empty(shape, dtype)
    array[...] = values
    return array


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
