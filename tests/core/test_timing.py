"""Time-optimal timing (times=None) and joint ranges kept everywhere.

References are independent of the core's own peak and root search: dense grids refined by
scipy's bounded scalar maximisation (``true_peaks`` of test_extremes).
"""

import numpy as np
import pytest
from fivebfive_planner.core import (
    Limits,
    PlanningError,
    make_interp_nurbs,
    plan,
    plan_5b5,
    plan_353,
    timing,
)
from fivebfive_planner.core.fivebfive import build_5b5
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.core.intervals import Bounds, rest_to_rest_durations, shortest_durations
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.core.limits import RANGE_TOLERANCE
from fivebfive_planner.core.timing import TIME_OPTIMAL_MAX_WAYPOINTS, HermiteTiming
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from test_extremes import EXACT, issue_problem, true_peaks
from waypoint_sets import random_waypoints, relative_jumps

LIMITS = YOUBOT.limits  # velocity, acceleration, jerk and the ranges
KINEMATIC = Limits(YOUBOT.max_velocity, YOUBOT.max_acceleration, YOUBOT.max_jerk)
RANGES = Limits(position_lower=YOUBOT.position_lower, position_upper=YOUBOT.position_upper)


def assert_inside(trajectory, limits, tolerance=RANGE_TOLERANCE):
    """Every limited derivative and the ranges hold everywhere (dense grid + local maxima)."""
    for order, limit in limits.for_dof(trajectory.dof):
        peaks = true_peaks(trajectory, order, samples=4001)
        assert np.all(peaks <= limit * (1 + EXACT)), (order, peaks / limit)
    if limits.has_ranges:
        grid = np.linspace(trajectory.start_time, trajectory.end_time, 40_001)
        q = trajectory(grid)
        assert np.all(q >= limits.position_lower - tolerance)
        assert np.all(q <= limits.position_upper + tolerance)
        assert limits.range_excess(trajectory) is None


def assert_rest_to_rest_c2_through(trajectory, positions):
    ends = np.array([trajectory.start_time, trajectory.end_time])
    for nu in (1, 2):
        np.testing.assert_allclose(trajectory(ends, nu), 0.0, atol=1e-9)
    assert relative_jumps(trajectory, 2) < 1e-9
    # The waypoints are passed in order, at the breakpoints.
    found = trajectory(trajectory.breakpoints)
    np.testing.assert_allclose(found, positions, atol=1e-9)


@pytest.mark.parametrize('problem', [0, 1, 5, 17])
def test_time_optimal_plans_keep_every_limit_and_range(problem):
    positions = issue_problem(problem)
    trajectory = plan_5b5(None, positions, limits=LIMITS)
    assert_inside(trajectory, LIMITS)
    assert_rest_to_rest_c2_through(trajectory, positions)
    timing = trajectory.info['timing']
    assert timing['method'].startswith('time-optimal')
    assert timing['duration'] == pytest.approx(trajectory.duration)
    assert timing['duration'] < timing['rest_at_every_waypoint_duration']
    # Some limit is reached: no uniform speed-up is left.
    usage = LIMITS.usage(trajectory)
    assert max(np.max(usage.velocity), np.max(usage.acceleration), np.max(usage.jerk)) > 1 - 1e-6


@pytest.mark.parametrize('problem', [0, 3])
def test_time_optimal_is_faster_than_uniform_scaling(problem):
    positions = issue_problem(problem)
    optimal = plan_5b5(None, positions, limits=KINEMATIC).duration
    assigned = KINEMATIC.assign_times(positions)
    uniform = assigned[-1] * KINEMATIC.scale_factor(plan_5b5(assigned, positions))
    assert optimal < 0.9 * uniform


def test_the_time_optimal_plan_is_the_quintic_nurbs_with_prescribed_states():
    positions = issue_problem(2)
    trajectory = plan_5b5(None, positions, limits=LIMITS)
    nurbs = trajectory.info['nurbs']
    assert nurbs.degree == 5
    times = trajectory.breakpoints
    # Knots of multiplicity 3 at every inner waypoint of the NURBS: C2, the quintic Hermite.
    inner = times[2:-2]
    assert all(np.count_nonzero(nurbs.knots == t) == 3 for t in inner)
    hermite = make_hermite(times, positions, trajectory(times, 1), trajectory(times, 2))
    grid = np.linspace(times[0], times[-1], 5001)
    for nu in range(4):
        scale = max(1.0, np.abs(hermite(grid, nu)).max())
        np.testing.assert_allclose(trajectory(grid, nu), hermite(grid, nu), atol=1e-9 * scale)


@pytest.mark.parametrize('method', ['353', 'bspline', 'minjerk'])
def test_other_planners_get_resized_times(method):
    positions = issue_problem(4)
    trajectory = plan(method, None, positions, limits=KINEMATIC)
    assert trajectory.info['timing']['method'].startswith('resized')
    assert_inside(trajectory, KINEMATIC)
    timing = trajectory.info['timing']
    assert timing['searched_duration'] <= timing['uniform_duration']


def test_degree_3_and_jerk_optimised_plans_get_resized_times():
    positions = issue_problem(4)
    for options in ({'degree': 3}, {'optimize': 'jerk'}):
        trajectory = plan_5b5(None, positions, limits=KINEMATIC, **options)
        assert trajectory.info['timing']['method'].startswith('resized')
        assert_inside(trajectory, KINEMATIC)


def test_a_moving_start_keeps_its_state_with_time_optimal_timing():
    positions = issue_problem(0)[:6]
    start = (np.array([0.3, -0.2, 0.1, 0.0, 0.4]), np.array([0.5, 0.0, -0.5, 0.2, 0.0]))
    trajectory = plan_5b5(None, positions, limits=LIMITS, start_state=start)
    np.testing.assert_allclose(trajectory(0.0, 1), start[0], atol=1e-12)
    np.testing.assert_allclose(trajectory(0.0, 2), start[1], atol=1e-12)
    np.testing.assert_allclose(trajectory(trajectory.end_time, 1), 0.0, atol=1e-9)
    assert_inside(trajectory, LIMITS)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 9),
    fractions=st.lists(st.floats(0.0, 1.0), min_size=45, max_size=45),
    on_bound=st.lists(st.sampled_from([None, 0.0, 1.0]), min_size=45, max_size=45),
)
def test_time_optimal_plans_stay_inside_for_any_waypoints_in_the_ranges(n, fractions, on_bound):
    """Waypoints anywhere in the ranges, some exactly on a bound: inside everywhere.

    A waypoint on a bound can only be passed at zero velocity of that joint.
    """
    chosen = np.array([f if b is None else b for f, b in zip(fractions, on_bound)])
    chosen = chosen[: n * 5].reshape(n, 5)
    lower, upper = YOUBOT.position_lower, YOUBOT.position_upper
    positions = lower + chosen * (upper - lower)
    trajectory = plan_5b5(None, positions, limits=LIMITS)
    assert_inside(trajectory, LIMITS)
    times = trajectory.breakpoints
    at_bound = (chosen == 0.0) | (chosen == 1.0)
    velocities = trajectory(times, 1)
    assert np.all(np.abs(velocities[at_bound]) <= 1e-6)


def test_given_times_that_overshoot_are_kept_inside_by_waypoint_states(rng):
    times, positions = random_waypoints(rng, 9)
    unranged = plan_5b5(times, positions)
    assert RANGES.range_excess(unranged) is not None  # the C4 spline overshoots here
    trajectory = plan_5b5(times, positions, limits=RANGES)
    assert_inside(trajectory, RANGES)
    assert_rest_to_rest_c2_through(trajectory, positions)
    np.testing.assert_array_equal(trajectory.breakpoints, times)
    assert trajectory.info['range_states'].size > 0
    # Inside the ranges and the kinematic limits at once: slowed uniformly, still inside.
    both = plan_5b5(times / 4, positions, limits=LIMITS)
    assert both.info['time_scale'] > 1
    assert_inside(both, LIMITS)


@pytest.mark.parametrize(
    'call, method',
    [
        (lambda t, q: plan_353(t, q, limits=RANGES), '353'),
        (lambda t, q: plan('bspline', t, q, limits=RANGES), 'bspline'),
        (lambda t, q: plan('minjerk', t, q, limits=RANGES), 'minjerk'),
        (lambda t, q: plan_5b5(t, q, degree=3, limits=RANGES), '5b5 degree 3'),
    ],
)
def test_plans_without_shape_controls_that_leave_the_ranges_say_why(rng, call, method):
    times, positions = random_waypoints(rng, 9)
    with pytest.raises(
        PlanningError,
        match=rf"{method}: the plan leaves the range of joint \d at t = .* beyond position_",
    ):
        call(times, positions)


def test_stopping_at_every_waypoint_never_overshoots(rng):
    times, positions = random_waypoints(rng, 8)
    zeros = np.zeros((2, 5))
    inner = np.arange(2, 6)
    trajectory = build_5b5(
        times,
        positions,
        5,
        junction_states=(zeros, zeros),
        waypoint_states=(inner, np.zeros((4, 5)), np.zeros((4, 5))),
    )
    grid = np.linspace(times[0], times[-1], 20_001)
    q = trajectory(grid)
    for i in range(7):
        inside = (grid >= times[i]) & (grid <= times[i + 1])
        low = np.minimum(positions[i], positions[i + 1])
        high = np.maximum(positions[i], positions[i + 1])
        assert np.all(q[inside] >= low - 1e-12) and np.all(q[inside] <= high + 1e-12)


def test_interior_derivatives_everywhere_give_the_quintic_hermite(rng):
    m = 7
    u = np.cumsum(rng.uniform(0.5, 2.0, m))
    q, v, a = (rng.normal(size=(m, 3)) for _ in range(3))
    ends = np.stack([np.stack([v[0], a[0]]), np.stack([v[-1], a[-1]])])
    inner = np.arange(1, m - 1)
    curve = make_interp_nurbs(
        u, q, 5, end_derivatives=ends, point_derivatives=(inner, np.stack([v, a], 1)[inner])
    )
    hermite = make_hermite(u, q, v, a)
    grid = np.linspace(u[0], u[-1], 2001)
    for nu in range(4):
        np.testing.assert_allclose(curve(grid, nu), hermite(grid, nu), atol=1e-9)


def test_interior_derivatives_at_some_points_keep_the_curve_c2(rng):
    m = 8
    u = np.cumsum(rng.uniform(0.5, 2.0, m))
    q, v, a = (rng.normal(size=(m, 2)) for _ in range(3))
    ends = np.stack([np.stack([v[0], a[0]]), np.stack([v[-1], a[-1]])])
    chosen = np.array([5, 2])
    weights = rng.uniform(0.5, 2.0, m + 4 + 2 * chosen.size)
    curve = make_interp_nurbs(
        u,
        q,
        5,
        weights=weights,
        end_derivatives=ends,
        point_derivatives=(chosen, np.stack([v, a], 1)[chosen]),
    )
    np.testing.assert_allclose(curve(u), q, atol=1e-10)
    for k, x in ((1, v), (2, a)):
        np.testing.assert_allclose(curve(u[chosen], k), x[chosen], atol=1e-9)
    trajectory = curve.to_trajectory()
    assert relative_jumps(trajectory, 2) < 1e-9


@pytest.mark.parametrize(
    'indices, degree, orders, match',
    [
        ([0], 5, 2, r'distinct interior points 1\.\.5, got \[0\]'),
        ([2, 2], 5, 2, r'distinct interior points 1\.\.5, got \[2, 2\]'),
        ([3], 4, 1, r'need an odd degree and end derivatives of orders 1\.\.\(degree - 1\) / 2'),
        ([3], 5, 1, r'got degree 5 with r=1'),
    ],
)
def test_interior_derivatives_are_checked(indices, degree, orders, match):
    u = np.arange(7.0)
    ends = np.zeros((2, orders, 1))
    with pytest.raises(ValueError, match=match):
        make_interp_nurbs(
            u,
            np.zeros((7, 1)),
            degree,
            end_derivatives=ends,
            point_derivatives=(indices, np.zeros((len(indices), orders, 1))),
        )


def test_shortest_durations_are_the_rest_to_rest_quintic_times():
    # From rest to rest the quintic peaks at 15/8 D/T, 10/sqrt(3) D/T^2, 60 D/T^3: the
    # shortest duration is the largest of the three (to the nodes' sampling, from above).
    limits = Limits(max_velocity=1.0, max_acceleration=2.0, max_jerk=3.0)
    zero = np.zeros((1, 1))
    distance = np.array([[2.0]])
    found = shortest_durations(zero, zero, zero, distance, zero, zero, Bounds(limits, 1))
    expected = max(15 / 8 * 2.0, np.sqrt(10 / np.sqrt(3) * 2.0 / 2.0), np.cbrt(60 * 2.0 / 3.0))
    assert expected <= found[0, 0] <= expected * 1.01


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.01, 5.0),
    st.floats(0.1, 3.0),
    st.floats(0.1, 5.0),
    st.floats(1.0, 50.0),
)
def test_rest_to_rest_durations_are_exact(distance, velocity, acceleration, jerk):
    # At that duration the rest-to-rest quintic meets every limit and touches the tightest.
    limits = Limits(max_velocity=velocity, max_acceleration=acceleration, max_jerk=jerk)
    q0, q1 = np.zeros((1, 1)), np.full((1, 1), distance)
    duration = rest_to_rest_durations(q0, q1, Bounds(limits, 1))[0, 0]
    zero = np.zeros((2, 1))
    quintic = make_hermite([0.0, duration], [[0.0], [distance]], zero, zero)
    usage = [
        true_peaks(quintic, order, samples=4001)[0] / limit for order, limit in limits.for_dof(1)
    ]
    assert max(usage) == pytest.approx(1.0, rel=1e-6)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-0.95, 0.95), min_size=3, max_size=3),
    st.floats(-3.0, 3.0),
    st.floats(-6.0, 6.0),
)
def test_spline_states_are_clipped_and_turn_at_a_waypoint_near_a_range_end(
    fractions, velocity, acceleration
):
    limits = Limits(
        max_velocity=1.0,
        max_acceleration=2.0,
        max_jerk=10.0,
        position_lower=-1.0,
        position_upper=1.0,
    )
    positions = np.array(fractions)[:, None]
    search = HermiteTiming(positions, limits)
    v, a = search._within_reach(np.array([[velocity]]), np.array([[acceleration]]))
    assert abs(v[0, 0]) <= 1.0 and abs(a[0, 0]) <= 2.0
    before, after = np.diff(positions[:, 0])
    clipped_v, clipped_a = np.clip(velocity, -1.0, 1.0), np.clip(acceleration, -2.0, 2.0)
    room = 1.0 - positions[1, 0] if before > 0 else positions[1, 0] + 1.0
    reach = clipped_v**2 / (2 * max(abs(clipped_a), 2e-3))
    if before * after < 0 and reach >= room:
        # Turning back at the waypoint itself: at rest, accelerating back.
        assert v[0, 0] == 0.0 and a[0, 0] * before <= 0.0
    else:
        assert (v[0, 0], a[0, 0]) == (clipped_v, clipped_a)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.1, 2.0), min_size=3, max_size=6))
def test_the_spline_pass_is_no_longer_than_turning_at_every_waypoint(steps):
    # A zigzag: the joint turns back at every interior waypoint.
    positions = np.cumsum([0.0] + [step * (-1) ** i for i, step in enumerate(steps)])[:, None]
    limits = Limits(max_velocity=1.0, max_acceleration=2.0, max_jerk=10.0)
    search = HermiteTiming(positions, limits)
    intervals, durations = search._resting_durations()
    searched, _ = search._spline_states(intervals, durations)
    v, a = np.zeros_like(positions), np.zeros_like(positions)
    a[1:-1, 0] = [(-1) ** (i + 1) * 2.0 * timing._TURN for i in range(len(steps) - 1)]
    turning, _ = HermiteTiming(positions, limits).interval_durations(v, a)
    # To the hinted bisection's resolution (0.3 %).
    assert searched.sum() <= turning.sum() * (1 + 5e-3)
    assert searched.sum() <= intervals.sum()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
@example(134059)  # a shrunk state made the next interval fail
def test_states_that_fit_no_duration_are_shrunk_only_where_they_fail(seed):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(LIMITS.position_lower, LIMITS.position_upper, (6, 5))
    search = HermiteTiming(positions, LIMITS)
    v = rng.uniform(-1, 1, positions.shape) * YOUBOT.max_velocity
    a = rng.uniform(-1, 1, positions.shape) * YOUBOT.max_acceleration
    v[[0, -1]] = a[[0, -1]] = 0.0
    # Every (interval, joint) that did not fit at some point of the search: shrinking one state
    # can make the next interval's joints fail together where they fitted before (seed 134059).
    fits = np.ones((positions.shape[0] - 1, positions.shape[1]), dtype=bool)
    fitting = search.interval_durations

    def recorded(v, a, intervals=slice(None), hint=None):
        found = fitting(v, a, intervals=intervals, hint=hint)
        fits[intervals] &= np.isfinite(found[1]) & np.isfinite(found[0])[:, None]
        return found

    search.interval_durations = recorded
    intervals, durations = search.interval_durations(v, a)
    original = v.copy(), a.copy()
    intervals, durations = search._fitted(v, a, intervals, durations)
    assert np.all(np.isfinite(intervals))
    # A state changes only at a waypoint next to an interval that did not fit, by halving or to
    # rest.
    untouched = np.ones(positions.shape, dtype=bool)
    untouched[:-1] &= fits
    untouched[1:] &= fits
    for found, before in zip((v, a), original):
        assert np.array_equal(found[untouched], before[untouched])
        ratio = np.divide(found, before, out=np.ones_like(found), where=before != 0)
        halvings = np.log2(np.where(ratio > 0, ratio, 1.0))
        assert np.all((ratio == 0) | (np.abs(halvings - np.round(halvings)) < 1e-12))


def test_ranges_are_checked():
    with pytest.raises(ValueError, match=r'limits.position_lower needs limits.position_upper'):
        Limits(position_lower=[0.0, 0.0])
    with pytest.raises(ValueError, match=r'must be below position_upper, got 1.0 >= 1.0 for'):
        Limits(position_lower=[0.0, 1.0], position_upper=[1.0, 1.0])
    with pytest.raises(ValueError, match=r'must have the same number of joints'):
        Limits(position_lower=[0.0, 0.0], position_upper=[1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r'of joint 0 must both be finite or be -inf and inf'):
        Limits(position_lower=[0.0], position_upper=[np.inf])
    no_range = Limits(position_lower=[-np.inf, 0.0], position_upper=[np.inf, 1.0])
    assert no_range.position_upper[0] == np.inf


def test_youbot_limits_hold_every_limit_of_the_arm():
    limits = YOUBOT.limits
    for name in ('max_velocity', 'max_acceleration', 'max_jerk', 'position_lower'):
        np.testing.assert_array_equal(getattr(limits, name), getattr(YOUBOT, name))
    np.testing.assert_array_equal(limits.position_upper, YOUBOT.position_upper)


def test_range_violations_lists_every_piece_and_joint_outside(rng):
    times, positions = random_waypoints(rng, 9)
    trajectory = plan_5b5(times, positions)
    leaving, joints = RANGES.range_violations(trajectory)
    assert leaving.size > 0 and leaving.shape == joints.shape
    grid = np.linspace(times[0], times[-1], 40_001)
    q = trajectory(grid)
    outside = (q < RANGES.position_lower - RANGE_TOLERANCE) | (
        q > RANGES.position_upper + RANGE_TOLERANCE
    )
    piece = np.clip(np.searchsorted(times, grid, side='right') - 1, 0, 7)
    samples, sampled_joints = np.nonzero(outside)
    sampled = set(zip(piece[samples].tolist(), sampled_joints.tolist()))
    found = {
        (int(np.clip(np.searchsorted(times, t, side='right') - 1, 0, 7)), int(j))
        for t, j in zip(leaving, joints)
    }
    assert sampled <= found
    assert RANGES.range_violations(plan_5b5(times, positions, limits=RANGES))[0].size == 0


def test_many_waypoints_fall_back_to_resized_intervals(rng):
    _, positions = random_waypoints(rng, TIME_OPTIMAL_MAX_WAYPOINTS + 1)
    trajectory = plan_5b5(None, positions, limits=LIMITS)
    assert trajectory.info['timing']['method'].startswith('resized')
    assert LIMITS.range_excess(trajectory) is None
    usage = LIMITS.usage(trajectory)
    assert max(np.max(usage.velocity), np.max(usage.acceleration), np.max(usage.jerk)) <= 1 + 1e-9


def test_a_start_state_that_carries_a_joint_out_of_range_is_a_planning_error():
    positions = np.array(
        [YOUBOT.position_lower, (YOUBOT.position_lower + YOUBOT.position_upper) / 2]
    )
    outwards = (-0.5 * np.ones(5), np.zeros(5))  # moving below the lower ends already
    with pytest.raises(
        PlanningError, match=r"5b5: the plan leaves the range of joint \d .* start"
    ):
        plan_5b5(None, positions, limits=LIMITS, start_state=outwards)
