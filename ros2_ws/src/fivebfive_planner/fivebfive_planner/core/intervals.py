"""Shortest durations of quintic intervals with given end states, per joint and in common.

With its two end states (position, velocity, acceleration) fixed, an interval of duration h is
the quintic Hermite piece of those states; this module finds the shortest h at which it meets
the limits, by bisection on a feasibility test at ``_NODES`` points of the interval (velocity,
acceleration, jerk and the ranges, the ranges also half-way between the nodes), where each
derivative is ``P h^-k + V h^(1-k) + A h^(2-k)`` with terms fixed by the states (the Hermite
basis, precomputed). Sampling may miss a peak between nodes by a little; the planner then makes
the result exact (:func:`~fivebfive_planner.core.planners.plan_5b5`). The time-optimal search
(:mod:`~fivebfive_planner.core.timing`) calls it for whole batches of intervals and candidates.
"""

import numpy as np

_NODES = np.linspace(0.0, 1.0, 11)
_BISECTION_STEPS = 12
_BRACKET = 8.0  # the bisection starts on [rest-to-rest / _BRACKET, feasible]
_HINT_BRACKET, _HINT_BISECTION_STEPS = 1.5, 8
_SHORTEST = 1e-3  # s: the shortest interval (repeated waypoints keep strictly increasing times)
# Growths of the first guess, in turn, before an interval counts as infeasible: small steps where
# the answer usually is, then large ones (a joint carried out of its range is infeasible at every
# duration, and each step costs a test of the whole batch).
_GROWTH = (1.5, 1.5, 4.0, 4.0, 4.0, 4.0)
_LOWERING_STEPS = 12  # moves of the bracket's low end by the bracket's ratio
_COMMON_GROWTH, _COMMON_GROWTH_STEPS = 1.05, 6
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
        What :class:`IntervalTerms` multiplies its rows by: one over the half range (plus
        ``_RANGE_SLACK``) for the two position rows (0 without ranges), then one over each
        derivative limit.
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


class IntervalTerms:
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
        terms *= filled(aligned, scale.shape[:1] + shape).reshape(scale.shape[0], 1, -1)
        terms = terms.astype(np.float32)
        self.fixed, self.velocity, self.acceleration = terms
        self.powers = _ROW_POWERS[first:, None]

    def feasible(self, h):
        """Whether each item meets its bounds at every node for duration ``h`` (shape (...))."""
        hh = filled(h, self.shape, np.float32).reshape(-1)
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
    return search_durations(IntervalTerms(q0, v0, a0, q1, v1, a1, bounds), q0, q1, bounds, hint)


def search_durations(terms, q0, q1, bounds, hint, growth=_GROWTH, lowering=_LOWERING_STEPS):
    """:func:`shortest_durations` with the interval's :class:`IntervalTerms` already made.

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
    terms = IntervalTerms(q0, v0, a0, q1, v1, a1, bounds)
    joint_durations = search_durations(terms, q0, q1, bounds, hint)
    durations = grown_until_feasible(terms, joint_durations.max(axis=-1))
    return durations, joint_durations


def grown_until_feasible(terms, durations):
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


def filled(values, shape, dtype=float):
    """``values`` broadcast to a new array of ``shape`` (cheaper than ``np.broadcast_to``)."""
    array = np.empty(shape, dtype)
    array[...] = values
    return array
