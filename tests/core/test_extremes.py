"""Exact extremes of polynomial and rational trajectories: roots where a bound is near.

The references here are independent of the root finder: dense grids, then a bounded scalar
maximisation (scipy's ``minimize_scalar``) of the trajectory's own evaluation around the best
grid point.
"""

import numpy as np
import pytest
from fivebfive_planner.core import Limits, plan, plan_5b5
from fivebfive_planner.core.extremes import (
    _IMAGINARY_TOLERANCE,
    _unit_roots,
    extreme_times,
    peak_abs,
)
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.core.kinematics import YOUBOT
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize, minimize_scalar
from waypoint_sets import random_waypoints, waypoint_sets

# The issue's reproduction: problem 1 of the peer problem set, times that put two near-equal
# velocity peaks of joint 5 where the old sampled search saw the smaller one.
ISSUE_SEED = 5055
ISSUE_TIMES = np.array(
    [
        0.0,
        3.1935145243271905,
        7.760619024579781,
        12.382028190184139,
        16.622397468312055,
        21.183884485951747,
        22.244870162187823,
    ]
)
# The youBot's velocity, acceleration and jerk limits (the ranges are tested on their own).
KINEMATIC_LIMITS = Limits(YOUBOT.max_velocity, YOUBOT.max_acceleration, YOUBOT.max_jerk)
EXACT = 1e-9  # relative: what "never beyond the limit" allows for rounding


def issue_problem(index):
    rng = np.random.default_rng(ISSUE_SEED)
    for _ in range(index + 1):
        n = rng.integers(5, 16)
        positions = rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, (n, 5))
    return positions


def true_peaks(trajectory, nu, samples=20_001):
    """Per joint: the largest |q^(nu)| by a grid, each joint's best point then maximised locally.

    Also both one-sided values at every breakpoint.
    """
    grid = np.linspace(trajectory.start_time, trajectory.end_time, samples)
    values = np.abs(trajectory(grid, nu))
    x = trajectory.breakpoints
    ends = np.abs(np.concatenate([trajectory(x, nu), trajectory.one_sided(x, nu, 'left')])).max(
        axis=0
    )
    step = grid[1] - grid[0]
    peaks = []
    for joint in range(trajectory.dof):
        best = grid[int(np.argmax(values[:, joint]))]
        found = minimize_scalar(
            lambda t, joint=joint: -abs(trajectory(t, nu)[joint]),
            bounds=(max(best - step, grid[0]), min(best + step, grid[-1])),
            method='bounded',
            options={'xatol': 1e-13},
        )
        peaks.append(max(values[:, joint].max(), -found.fun, ends[joint]))
    return np.array(peaks)


def rational_plan(rng, n, degree):
    times, positions = random_waypoints(rng, n)
    weights = rng.uniform(0.2, 5.0, n - 3 + degree)
    return plan_5b5(times, positions, degree=degree, weights=weights)


@pytest.mark.parametrize('margin', [0.0, 0.5])
def test_extreme_times_hold_every_peak_of_the_interpolant(rng, margin):
    # Random samples: the peaks lie between them. With bounds at (or inside) the samples' own
    # range, pieces are searched for roots; the dense grid must find nothing beyond the values at
    # the times.
    times = np.cumsum(rng.uniform(0.05, 0.5, 30))
    command = make_hermite(times, *(rng.normal(size=(30, 5)) for _ in range(3)))
    for nu in (0, 1):
        dense = command(np.linspace(times[0], times[-1], 200_001), nu)
        middle = (dense.max(axis=0) + dense.min(axis=0)) / 2
        half = (dense.max(axis=0) - dense.min(axis=0)) / 2 * (1 - margin)
        found = command(extreme_times(command, nu, middle - half, middle + half), nu)
        assert np.all(found.max(axis=0) >= dense.max(axis=0) - 1e-12)
        assert np.all(found.min(axis=0) <= dense.min(axis=0) + 1e-12)


def test_extreme_times_search_only_pieces_that_may_leave_the_bounds():
    times = np.linspace(0.0, 1.0, 11)
    positions, velocities = np.zeros((11, 1)), np.zeros((11, 1))
    positions[5], velocities[5] = (
        0.5,
        1.0,
    )  # still rising at t = 0.5: the peak is inside (0.5, 0.6)
    command = make_hermite(times, positions, velocities, np.zeros((11, 1)))
    dense = np.linspace(0.0, 1.0, 100_001)
    peak = command(dense).max()
    extra = np.setdiff1d(extreme_times(command, 0, np.array([-0.4]), np.array([0.4])), times)
    assert extra.size == 1 and 0.5 < extra[0] < 0.6
    # The root is the true peak: the 10 us grid can only come close from below.
    assert peak > 0.5 and peak <= command(extra)[0, 0] <= peak + 1e-8
    # Far enough above the peak, no piece's Bernstein hull reaches the bound: the breakpoints
    # suffice.
    np.testing.assert_array_equal(
        extreme_times(command, 0, np.array([-2 * peak]), np.array([2 * peak])), times
    )


@pytest.mark.parametrize('degree', [3, 5])
def test_extreme_times_of_a_rational_trajectory_hold_its_extremes(rng, degree):
    trajectory = rational_plan(rng, 8, degree)
    assert trajectory.is_rational
    for nu in range(4):
        dense = trajectory(np.linspace(trajectory.start_time, trajectory.end_time, 100_001), nu)
        found = trajectory(extreme_times(trajectory, nu), nu)
        scale = np.abs(dense).max()
        assert np.all(found.max(axis=0) >= dense.max(axis=0) - 1e-10 * scale)
        assert np.all(found.min(axis=0) <= dense.min(axis=0) + 1e-10 * scale)


def test_the_issues_near_equal_velocity_peaks_are_told_apart():
    """The issue's case: velocity of joint 5 at 1.0014x its limit with time_scale 1.0.

    Two near-equal peaks; the exact search finds the larger, so the plan is slowed.
    """
    limits = KINEMATIC_LIMITS
    positions = issue_problem(1)
    unlimited = plan_5b5(ISSUE_TIMES, positions, degree=3)
    usage = peak_abs(unlimited, 1) / limits.max_velocity
    assert usage[4] == pytest.approx(1.0014369, abs=1e-6)
    assert usage[4] == pytest.approx(true_peaks(unlimited, 1)[4] / limits.max_velocity, rel=EXACT)
    planned = plan_5b5(ISSUE_TIMES, positions, degree=3, limits=limits)
    assert planned.info['time_scale'] == pytest.approx(1.0014369, abs=1e-6)
    assert np.all(true_peaks(planned, 1) <= limits.max_velocity * (1 + EXACT))


@pytest.mark.parametrize('nu', [0, 1, 2, 3])
@pytest.mark.parametrize('kind', ['polynomial', 'rational degree 3', 'rational degree 5'])
def test_peak_abs_is_the_true_peak(rng, kind, nu):
    if kind == 'polynomial':
        times, positions = random_waypoints(rng, 9)
        trajectory = plan_5b5(times, positions)
    else:
        trajectory = rational_plan(rng, 9, int(kind[-1]))
    reference = true_peaks(trajectory, nu)
    found = peak_abs(trajectory, nu)
    np.testing.assert_allclose(found, reference, rtol=EXACT)
    per_piece = peak_abs(trajectory, nu, per_piece=True)
    assert per_piece.shape == (len(trajectory.breakpoints) - 1, trajectory.dof)
    np.testing.assert_array_equal(per_piece.max(axis=0), found)


def test_per_piece_peaks_are_each_pieces_own(rng):
    trajectory = rational_plan(rng, 6, 5)
    per_piece = peak_abs(trajectory, 1, per_piece=True)
    x = trajectory.breakpoints
    for i in range(len(x) - 1):
        grid = np.linspace(x[i], x[i + 1], 20_001)
        # A grid inside the piece can only come close from below.
        sampled = np.abs(trajectory(grid, 1)).max(axis=0)
        assert np.all(sampled <= per_piece[i] * (1 + EXACT))
        np.testing.assert_allclose(sampled, per_piece[i], rtol=1e-6)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    waypoints=waypoint_sets(min_points=4, max_points=9),
    degree=st.sampled_from([3, 5]),
    log_weights=st.lists(st.floats(-1.6, 1.6), min_size=12, max_size=12),
    nu=st.integers(0, 3),
)
@example(  # found in CI: a motionless joint, whose velocity is rounding noise of ~1e-15
    waypoints=(np.arange(4.0), np.full((4, 1), -2.94960644)),
    degree=3,
    log_weights=[0.0, 0.0, 0.0, 1.0] + [0.0] * 8,
    nu=1,
)
@example(  # found exploring: that joint's jerk, rounding noise of ~1e-11
    waypoints=(np.arange(4.0), np.full((4, 1), -2.94960644)),
    degree=3,
    log_weights=[0.0, 0.0, 0.0, 1.0] + [0.0] * 8,
    nu=3,
)
@example(  # found exploring: a jerk at a piece's end, 2e-9 low from the numerator chain
    waypoints=(
        np.array([0.0, 0.5, 1.5, 2.25]),
        np.deg2rad([[-169.0], [-169.0], [169.0], [-169.0]]),
    ),
    degree=5,
    log_weights=[0.0, 0.25, 0.0, 0.75, 0.0, -1.0] + [0.0] * 6,
    nu=3,
)
def test_peak_abs_never_misses_a_peak(waypoints, degree, log_weights, nu):
    times, positions = waypoints
    weights = np.exp(log_weights[: positions.shape[0] - 3 + degree])
    trajectory = plan_5b5(times, positions, degree=degree, weights=weights)
    # Two ways of evaluating round differently: a peak may exceed the other by their rounding,
    # about eps * |q| / T^nu, growing with the order (which only shows where the peak itself is
    # noise).
    rounding = 1e-12 * 10.0**nu * (1 + np.abs(positions).max()) / np.diff(times).min() ** nu
    assert np.all(
        true_peaks(trajectory, nu, samples=4001)
        <= peak_abs(trajectory, nu) * (1 + EXACT) + rounding
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    waypoints=waypoint_sets(min_points=4, max_points=8),
    degree=st.sampled_from([3, 5]),
    log_weights=st.lists(st.floats(-1.6, 1.6), min_size=10, max_size=10),
    orders=st.lists(st.integers(0, 3), min_size=1, max_size=4, unique=True),
    per_piece=st.booleans(),
)
def test_several_orders_at_once_are_each_order_alone(
    waypoints, degree, log_weights, orders, per_piece
):
    """One pass for several orders pads their numerators to one degree: the same answers.

    The padded Bernstein hull is tighter, so it may search fewer pieces, never find less. Peaks
    are compared to rounding: a piece one pass skips can hold a value equal to the known peak.
    """
    times, positions = waypoints
    weights = np.exp(log_weights[: positions.shape[0] - 3 + degree])
    for trajectory in (
        plan_5b5(times, positions),
        plan_5b5(times, positions, degree=degree, weights=weights),
    ):
        together = peak_abs(trajectory, orders, per_piece=per_piece)
        alone = np.array([peak_abs(trajectory, nu, per_piece=per_piece) for nu in orders])
        np.testing.assert_allclose(together, alone, rtol=1e-12, atol=0)
        # Bounds that some pieces leave: where they do, both searches reach the same extremes
        # (whether those are the true peaks is the tests' above).
        peaks = peak_abs(trajectory, orders)
        bound = 0.8 * peaks
        candidates = extreme_times(trajectory, orders, -bound, bound)
        for k, nu in enumerate(orders):
            each = extreme_times(trajectory, nu, -bound[k], bound[k])
            # A motionless joint's derivative is rounding noise (up to ~1e-7 for a rational
            # jerk), at whichever candidates one search has and the other has not.
            rounding = 1e-7 * (1 + np.abs(positions).max()) / np.diff(times).min() ** nu
            together, alone = (reach(trajectory, nu, found) for found in (candidates[k], each))
            left = peaks[k] > bound[k]
            np.testing.assert_allclose(together[left], alone[left], rtol=1e-12, atol=rounding)


def reach(trajectory, nu, times):
    """Largest ``|q^(nu)|`` per joint at ``times``, both sides (a derivative may jump there)."""
    values = [trajectory(times, nu), trajectory.one_sided(times, nu, 'left')]
    return np.abs(np.concatenate(values)).max(axis=0)


# A polynomial column of _unit_roots: its real roots, a complex pair (real part, imaginary part)
# or none, times a leading coefficient; degree 0 to 4, zero-padded to five coefficients. Roots lie
# on a grid 0.05 apart (equal ones: multiple roots), so how well each can be found is known.
grid_roots = st.integers(-10, 30).map(lambda k: k / 20)
polynomials = st.tuples(
    st.lists(grid_roots, max_size=4),
    st.one_of(
        st.none(),
        st.tuples(grid_roots, st.sampled_from([1e-9, 1e-7, 3e-6, 1e-3, 0.5])),
    ),
    st.floats(0.01, 100.0) | st.floats(-100.0, -0.01),
).filter(lambda p: len(p[0]) + 2 * (p[1] is not None) <= 4)
# By the number of roots at one point (a pair with imaginary part <= 1e-3 counts): a cluster of
# m is found to about eps^(1/m), relative to the others' distance (>= 0.05 here).
ACCURACY = {1: 1e-8, 2: 1e-5, 3: 2e-4, 4: 2e-3}
ROOT_TOLERANCE = _IMAGINARY_TOLERANCE  # real within it, and up to it outside [0, 1]


def coefficients(polynomial):
    real, pair, leading = polynomial
    c = np.array([leading])
    factors = [np.array([-r, 1.0]) for r in real]
    if pair is not None:
        factors.append(np.array([pair[0] ** 2 + pair[1] ** 2, -2 * pair[0], 1.0]))
    for factor in factors:
        c = np.convolve(c, factor)
    return np.concatenate([c, np.zeros(5 - c.size)])  # lowest power first


@settings(max_examples=300, deadline=None)
@given(st.lists(polynomials, min_size=1, max_size=12))
@example([([0.5, 0.5], None, 1.0)])  # a double root, solved in closed form
@example([([], (0.3, 1e-7), -2.0)])  # a near-double root: a complex pair as good as real
@example([([0.0, 1.0], None, 3.0), ([], None, 4.0), ([1.2], None, -1.0)])
@example([([-5e-6], None, 1.0), ([1 + 5e-6, 0.5], None, -2.0), ([-3e-5, 1 + 3e-5], None, 1.0)])
def test_unit_roots_finds_every_root_in_the_unit_interval(columns):
    """Closed forms (degree 1, 2) and companion eigenvalues (3, 4) against known roots.

    Every root where the polynomial changes sign (odd multiplicity: an extremum of what it is the
    derivative of) and every double root is found; every root found is one, or the real part of
    a near-double pair, within ``ROOT_TOLERANCE`` of [0, 1] (clipped into it).
    """
    c = np.stack([coefficients(column) for column in columns], axis=1)
    s, owner = _unit_roots(c)
    assert np.all((s >= 0) & (s <= 1))
    for k, (real, pair, _) in enumerate(columns):
        found = s[owner == k]
        points = np.array(real + ([] if pair is None or pair[1] > 1e-3 else [pair[0]] * 2))
        for r in np.unique(real):
            multiplicity = np.count_nonzero(points == r)
            # A cluster found less precisely than the tolerance may fall out at an end (which is
            # a candidate of its own in every caller).
            margin = ROOT_TOLERANCE - ACCURACY[multiplicity]
            if -margin <= r <= 1 + margin and (real.count(r) % 2 or multiplicity <= 2):
                near = np.abs(found - np.clip(r, 0, 1)) <= ACCURACY[multiplicity]
                assert np.any(near), (r, found)
        if pair is not None and pair[1] <= ROOT_TOLERANCE / 10 and 0 <= pair[0] <= 1:
            # Rounding makes a double root such a pair: alone, it counts as real.
            if np.count_nonzero(points == pair[0]) == 2:
                assert np.any(np.abs(found - pair[0]) <= ACCURACY[2]), (pair, found)
        for f in found:
            distance = np.abs(np.clip(points, 0, 1) - f)
            allowed = np.array([ACCURACY[np.count_nonzero(points == p)] for p in points])
            assert np.any(
                (distance <= allowed)
                & (points > -2 * allowed - ROOT_TOLERANCE)
                & (points < 1 + 2 * allowed + ROOT_TOLERANCE)
            ), (points, found)


def excess_over_limits(trajectory, limits):
    """Largest true peak over its limit, minus 1, over the limited derivatives."""
    return max(
        float(np.max(true_peaks(trajectory, order, samples=2001) / limit)) - 1
        for order, limit in limits.for_dof(trajectory.dof)
    )


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    problem=st.integers(0, 29),
    method=st.sampled_from(['5b5 degree 3', '5b5 degree 5', '353', 'minjerk']),
)
def test_adversarial_times_never_break_a_limit(problem, method):
    """An optimiser pushes the waypoint times to maximise the sampled excess after scaling.

    ``plan_within_limits`` scales onto the exact peaks, so no choice of times may leave a limit
    broken by more than rounding.
    """
    positions = issue_problem(problem)
    n = positions.shape[0]
    limits = KINEMATIC_LIMITS
    options = {'degree': int(method[-1])} if method.startswith('5b5') else {}
    name = method.split()[0]

    def excess(log_intervals):
        times = np.concatenate([[0.0], np.cumsum(np.exp(log_intervals))])
        trajectory = plan(name, times, positions, limits=limits, **options)
        return excess_over_limits(trajectory, limits)

    start = np.log(np.random.default_rng(problem).uniform(0.5, 3.0, n - 1))
    result = minimize(lambda x: -excess(x), start, method='Nelder-Mead', options={'maxfev': 30})
    assert -result.fun <= EXACT
    assert excess(start) <= EXACT


def test_limits_usage_uses_the_exact_peaks(rng):
    trajectory = rational_plan(rng, 7, 3)
    limits = Limits(max_velocity=2.0, max_acceleration=3.0, max_jerk=5.0)
    usage = limits.usage(trajectory)
    for nu, fraction, limit in zip((1, 2, 3), usage, (2.0, 3.0, 5.0)):
        np.testing.assert_array_equal(fraction, peak_abs(trajectory, nu) / limit)
