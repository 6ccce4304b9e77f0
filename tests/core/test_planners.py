"""The planners.

5-B-5 (structure, interpolation, rest, C2), 3-5-3, natural B-spline, min-jerk, a moving start;
bad input is tests/core/test_planner_input.py.
"""

import numpy as np
import pytest
from fivebfive_planner.core import (
    Limits,
    NurbsCurve,
    PlanningError,
    metrics,
    plan,
    plan_5b5,
    plan_353,
    plan_bspline,
    plan_minjerk,
    quintic_segment,
)
from fivebfive_planner.core.fivebfive import bessel_state
from fivebfive_planner.core.metrics import jerk_squared_integral
from hypothesis import given, settings
from scipy.interpolate import CubicSpline
from waypoint_sets import (
    derivative_scale,
    random_waypoints,
    relative_jumps,
    snap_jumps,
    waypoint_sets,
)

PLANNERS = {'5b5': plan_5b5, '353': plan_353, 'bspline': plan_bspline, 'minjerk': plan_minjerk}
INTERPOLATION = 1e-10  # rad, at the waypoint times
CONTINUITY = 1e-8  # relative to the derivative's scale over the motion


def assert_interpolates(trajectory, times, positions):
    error = np.max(np.abs(trajectory(times) - positions))
    assert error <= INTERPOLATION, f"misses a waypoint by {error:.3g} rad"


def assert_at_rest_at_both_ends(trajectory):
    ends = [trajectory.start_time, trajectory.end_time]
    for nu in (1, 2):
        residual = np.max(np.abs(trajectory(ends, nu)))
        assert residual <= 1e-10 * derivative_scale(trajectory, nu), (
            f"derivative {nu} is {residual:.3g} at an end"
        )


def assert_continuous(trajectory, orders, at=None):
    for nu in orders:
        jump = relative_jumps(trajectory, nu, at)
        assert jump <= CONTINUITY, f"derivative {nu} jumps by {jump:.3g} (relative)"


def assert_5b5_properties(trajectory, times, positions):
    assert trajectory.start_time == times[0] and trajectory.end_time == times[-1]
    assert_interpolates(trajectory, times, positions)
    assert_at_rest_at_both_ends(trajectory)
    assert_continuous(trajectory, (0, 1, 2))


# -- 5-B-5 ----------------------------------------------------------------------------------------
@pytest.mark.parametrize('degree', [3, 5])
@pytest.mark.parametrize('n', [2, 3, 4, 5, 8, 200])
def test_5b5_interpolates_rests_and_is_c2(rng, degree, n):
    times, positions = random_waypoints(rng, n, start=rng.uniform(-3, 3))
    trajectory = plan_5b5(times, positions, degree=degree)
    assert_5b5_properties(trajectory, times, positions)
    assert trajectory.dof == 5
    assert trajectory.info['method'] == '5b5' and trajectory.info['degree'] == degree
    np.testing.assert_array_equal(
        trajectory.info['segment_times'], np.unique(times[[0, 1, -2, -1]])
    )


@pytest.mark.parametrize('degree', [3, 5])
@pytest.mark.parametrize('n', [4, 6, 9])
def test_5b5_is_quintic_nurbs_quintic(rng, degree, n):
    times, positions = random_waypoints(rng, n)
    trajectory = plan_5b5(times, positions, degree=degree)
    nurbs = trajectory.info['nurbs']
    assert isinstance(nurbs, NurbsCurve) and nurbs.degree == degree
    assert nurbs.domain == (times[1], times[-2])
    # Every waypoint time is a breakpoint (the NURBS knots are the inner waypoint times).
    np.testing.assert_allclose(trajectory.breakpoints, times, rtol=0, atol=1e-12)
    # The middle is the NURBS ...
    middle = np.linspace(times[1], times[-2], 101)
    for nu in range(3):
        expected = nurbs(middle, nu)
        np.testing.assert_allclose(
            trajectory(middle, nu), expected, rtol=0, atol=1e-10 * derivative_scale(trajectory, nu)
        )
    # ... whose end derivatives follow the Bessel rule (degree 5: the parabola's acceleration
    # too) ...
    first, last = bessel_state(times[:3], positions[:3]), bessel_state(times[-3:], positions[-3:])
    np.testing.assert_allclose(nurbs(times[[1, -2]], 1), [first[0], last[0]], rtol=1e-9, atol=1e-9)
    if degree == 5:
        np.testing.assert_allclose(
            nurbs(times[[1, -2]], 2), [first[1], last[1]], rtol=1e-9, atol=1e-9
        )
    # ... and the quintics take the NURBS's state at the junctions.
    velocities, accelerations = (
        trajectory.info['junction_velocities'],
        trajectory.info['junction_accelerations'],
    )
    np.testing.assert_allclose(velocities, nurbs(times[[1, -2]], 1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(accelerations, nurbs(times[[1, -2]], 2), rtol=1e-12, atol=1e-12)
    zeros = np.zeros(5)
    quintics = [
        quintic_segment(
            positions[0],
            zeros,
            zeros,
            positions[1],
            velocities[0],
            accelerations[0],
            times[1] - times[0],
        ).shifted(times[0]),
        quintic_segment(
            positions[-2],
            velocities[1],
            accelerations[1],
            positions[-1],
            zeros,
            zeros,
            times[-1] - times[-2],
        ).shifted(times[-2]),
    ]
    for quintic in quintics:
        t = np.linspace(quintic.start_time, quintic.end_time, 41)
        for nu in range(4):
            np.testing.assert_allclose(
                trajectory(t[1:-1], nu),
                quintic(t[1:-1], nu),
                rtol=0,
                atol=1e-9 * derivative_scale(quintic, nu),
            )


def test_5b5_with_two_waypoints_is_one_rest_to_rest_quintic(rng):
    times, positions = random_waypoints(rng, 2, start=1.0)
    trajectory = plan_5b5(times, positions)
    zeros = np.zeros(5)
    expected = quintic_segment(
        positions[0], zeros, zeros, positions[1], zeros, zeros, times[1] - times[0]
    )
    np.testing.assert_array_equal(trajectory.breakpoints, times)
    t = np.linspace(times[0], times[1], 31)
    for nu in range(4):
        np.testing.assert_allclose(
            trajectory(t, nu), expected(t - times[0], nu), rtol=1e-12, atol=1e-12
        )
    assert trajectory.info['nurbs'] is None and trajectory.info['weights'] is None


@pytest.mark.parametrize('degree', [3, 5])
def test_5b5_with_three_waypoints_joins_two_quintics_in_the_bessel_state(rng, degree):
    times, positions = random_waypoints(rng, 3)
    trajectory = plan_5b5(times, positions, degree=degree)
    assert_5b5_properties(trajectory, times, positions)
    np.testing.assert_array_equal(trajectory.breakpoints, times)
    velocity, acceleration = bessel_state(times, positions)
    np.testing.assert_allclose(trajectory(times[1], 1), velocity, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(trajectory(times[1], 2), acceleration, rtol=1e-10, atol=1e-10)
    assert trajectory.info['nurbs'] is None
    assert not trajectory.is_rational


@pytest.mark.parametrize('degree', [3, 5])
@pytest.mark.parametrize('n', [4, 7, 30])
def test_5b5_with_non_unit_weights_still_interpolates_and_is_c2(rng, degree, n):
    times, positions = random_waypoints(rng, n)
    weights = rng.uniform(0.2, 5.0, n - 3 + degree)
    trajectory = plan_5b5(times, positions, degree=degree, weights=weights)
    assert_5b5_properties(trajectory, times, positions)
    assert trajectory.is_rational
    np.testing.assert_array_equal(trajectory.info['weights'], weights)
    # The weights really shape the middle segment.
    unweighted = plan_5b5(times, positions, degree=degree)
    middle = np.linspace(times[1], times[-2], 50)
    assert np.max(np.abs(trajectory(middle) - unweighted(middle))) > 1e-3


def test_bessel_state_is_exact_on_a_parabola(rng):
    times = np.array([0.3, 1.1, 2.9])
    coefficients = rng.normal(size=(3, 4))  # q = c0 + c1 t + c2 t^2 per joint
    positions = (
        coefficients[0] + coefficients[1] * times[:, None] + coefficients[2] * times[:, None] ** 2
    )
    velocity, acceleration = bessel_state(times, positions)
    np.testing.assert_allclose(
        velocity, coefficients[1] + 2 * coefficients[2] * times[1], rtol=1e-12
    )
    np.testing.assert_allclose(acceleration, 2 * coefficients[2], rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(waypoint_sets())
def test_5b5_cubic_properties_hold_on_random_waypoint_sets(waypoints):
    times, positions = waypoints
    assert_5b5_properties(plan_5b5(times, positions, degree=3), times, positions)


@settings(max_examples=40, deadline=None)
@given(waypoint_sets())
def test_5b5_quintic_properties_hold_on_random_waypoint_sets(waypoints):
    times, positions = waypoints
    assert_5b5_properties(plan_5b5(times, positions, degree=5), times, positions)


# -- all planners ---------------------------------------------------------------------------------
@pytest.mark.parametrize('name', list(PLANNERS))
def test_planners_are_invariant_under_affine_time_changes(rng, name):
    # plan_within_limits relies on it: planning at times c + s t is the same motion, s times
    # slower.
    times, positions = random_waypoints(rng, 6)
    offset, stretch = 4.2, 1.7
    base = PLANNERS[name](times, positions)
    moved = PLANNERS[name](offset + stretch * times, positions)
    t = np.linspace(times[0], times[-1], 301)
    for nu in range(4):
        np.testing.assert_allclose(
            moved(offset + stretch * t, nu) * stretch**nu,
            base(t, nu),
            rtol=0,
            atol=1e-9 * derivative_scale(base, nu),
        )


@pytest.mark.parametrize('name', list(PLANNERS))
def test_planners_never_return_a_trajectory_that_misses_its_waypoints(name):
    # Two waypoints 1e-15 s apart: numerically hopeless. The planner must say so (PlanningError)
    # rather than return a motion that does not pass its waypoints.
    times = np.array([0.0, 1.0, 1.0 + 1e-15, 2.0, 3.0])
    positions = np.array([[0.0], [1.0], [-1.0], [2.0], [0.5]])
    try:
        trajectory = PLANNERS[name](times, positions)
    except PlanningError:
        return
    assert_interpolates(trajectory, times, positions)


# -- 3-5-3 ----------------------------------------------------------------------------------------
@pytest.mark.parametrize('n', [4, 5, 8, 40])
def test_353_interpolates_rests_and_is_c2(rng, n):
    times, positions = random_waypoints(rng, n, start=0.7)
    trajectory = plan_353(times, positions)
    assert trajectory.info['method'] == '353'
    np.testing.assert_allclose(trajectory.breakpoints, times, rtol=0, atol=1e-12)
    assert_interpolates(trajectory, times, positions)
    assert_at_rest_at_both_ends(trajectory)
    assert_continuous(trajectory, (0, 1, 2))


@pytest.mark.parametrize('n', [4, 6])
def test_353_ends_are_the_rest_cubics(rng, n):
    times, positions = random_waypoints(rng, n)
    trajectory = plan_353(times, positions)
    for (a, b), (rest, far) in [((0, 1), (0, 1)), ((-2, -1), (-1, -2))]:
        t = np.linspace(times[a], times[b], 25)
        # q_rest + (q_far - q_rest) s^3, s the fraction of the way from the resting end.
        s = np.abs(t - times[rest]) / abs(times[far] - times[rest])
        expected = positions[rest] + (positions[far] - positions[rest]) * s[:, None] ** 3
        np.testing.assert_allclose(trajectory(t), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize('n', [5, 6, 9])
def test_353_quintic_part_is_c4_inside(rng, n):
    times, positions = random_waypoints(rng, n)
    trajectory = plan_353(times, positions)
    inner = times[2:-2]
    assert_continuous(trajectory, (3,), at=inner)
    assert snap_jumps(trajectory, inner) <= CONTINUITY
    # ... while the cubic-to-quintic junctions are only C2: the jerk jumps there.
    assert relative_jumps(trajectory, 3, at=times[[1, -2]]) > 1e-3


def test_353_needs_four_waypoints(rng):
    times, positions = random_waypoints(rng, 3)
    with pytest.raises(ValueError, match='need at least 4 waypoints, got n=3'):
        plan_353(times, positions)


# -- natural cubic B-spline -----------------------------------------------------------------------
@pytest.mark.parametrize('n', [3, 4, 7, 25])
def test_bspline_is_the_natural_cubic_spline(rng, n):
    times, positions = random_waypoints(rng, n)
    trajectory = plan_bspline(times, positions)
    assert trajectory.info['method'] == 'bspline'
    assert_interpolates(trajectory, times, positions)
    assert_continuous(trajectory, (0, 1, 2))
    ends = times[[0, -1]]
    assert np.max(np.abs(trajectory(ends, 2))) <= 1e-10 * derivative_scale(trajectory, 2)
    reference = CubicSpline(times, positions, bc_type='natural')
    t = np.linspace(times[0], times[-1], 301)
    for nu in range(4):
        np.testing.assert_allclose(
            trajectory(t, nu),
            reference(t, nu),
            rtol=0,
            atol=1e-10 * derivative_scale(trajectory, nu),
        )


def test_bspline_does_not_start_or_stop_at_rest(rng):
    # The defect the paper shows: natural ends leave a velocity at the start and the end.
    for _ in range(10):
        times, positions = random_waypoints(rng, int(rng.integers(3, 9)))
        end_speeds = np.abs(plan_bspline(times, positions)(times[[0, -1]], 1))
        assert np.all(end_speeds.max(axis=1) > 1e-2)


def test_bspline_through_two_waypoints_is_the_straight_line(rng):
    times, positions = random_waypoints(rng, 2)
    trajectory = plan_bspline(times, positions)
    slope = (positions[1] - positions[0]) / (times[1] - times[0])
    t = np.linspace(times[0], times[1], 11)
    np.testing.assert_allclose(trajectory(t, 1), np.tile(slope, (11, 1)), rtol=1e-12)
    np.testing.assert_allclose(trajectory(t, 2), 0.0, atol=1e-12)


# -- min-jerk -------------------------------------------------------------------------------------
@pytest.mark.parametrize('n', [2, 3, 4, 7, 30])
def test_minjerk_interpolates_rests_and_is_c4(rng, n):
    times, positions = random_waypoints(rng, n)
    trajectory = plan_minjerk(times, positions)
    assert trajectory.info['method'] == 'minjerk'
    np.testing.assert_allclose(trajectory.breakpoints, times, rtol=0, atol=1e-12)
    assert_interpolates(trajectory, times, positions)
    assert_at_rest_at_both_ends(trajectory)
    assert_continuous(trajectory, (0, 1, 2, 3))
    if n > 2:
        assert snap_jumps(trajectory, times[1:-1]) <= CONTINUITY


def test_minjerk_with_two_waypoints_is_the_rest_to_rest_quintic(rng):
    times, positions = random_waypoints(rng, 2)
    zeros = np.zeros(5)
    expected = quintic_segment(positions[0], zeros, zeros, positions[1], zeros, zeros, times[1])
    t = np.linspace(0.0, times[1], 31)
    for nu in range(4):
        np.testing.assert_allclose(
            plan_minjerk(times, positions)(t, nu),
            expected(t, nu),
            rtol=0,
            atol=1e-10 * derivative_scale(expected, nu),
        )


def assert_no_cheaper_than(bound, cost, name=''):
    # Relative slack for rounding, plus an absolute one for motions that barely move (cost ~ 0).
    assert bound <= cost * (1 + 1e-9) + 1e-20, f"{name}: {cost} below the min-jerk bound {bound}"


def rest_to_rest_rivals(rng, times, positions):
    """Every other rest-to-rest plan through the same waypoints at the same times."""
    n = len(times)
    rivals = {
        '5b5 degree 3': plan_5b5(times, positions, degree=3),
        '5b5 degree 5': plan_5b5(times, positions, degree=5),
    }
    if n >= 4:
        rivals['353'] = plan_353(times, positions)
        for degree in (3, 5):
            weights = rng.uniform(0.2, 5.0, n - 3 + degree)
            rivals[f'5b5 degree {degree}, weights {np.round(weights, 2)}'] = plan_5b5(
                times, positions, degree=degree, weights=weights
            )
    return rivals


def test_minjerk_has_the_least_jerk_of_every_rest_to_rest_method(rng):
    for _ in range(12):
        times, positions = random_waypoints(rng, int(rng.integers(2, 11)))
        bound = jerk_squared_integral(plan_minjerk(times, positions))
        for name, rival in rest_to_rest_rivals(rng, times, positions).items():
            assert_interpolates(rival, times, positions)
            assert_no_cheaper_than(bound, jerk_squared_integral(rival), name)


@settings(max_examples=25, deadline=None)
@given(waypoint_sets(min_points=4, max_points=9))
def test_minjerk_bound_holds_on_random_waypoint_sets(waypoints):
    times, positions = waypoints
    bound = jerk_squared_integral(plan_minjerk(times, positions))
    for degree in (3, 5):
        assert_no_cheaper_than(
            bound, jerk_squared_integral(plan_5b5(times, positions, degree=degree))
        )
    assert_no_cheaper_than(bound, jerk_squared_integral(plan_353(times, positions)))


def bump_cost_change(trajectory, times, rng):
    """How the jerk cost changes when one joint gets a bump.

    The bump keeps the waypoints, the rest and C2. It spans the two intervals around an interior
    waypoint t_i: ``eps * u^3 (u - 1)^3 (u - u_i) p(u)``, with u the fraction of
    [t_(i-1), t_(i+1)] and p a random quadratic. It vanishes at the three waypoints, with its first
    two derivatives at the outer two, and is zero outside. (A bump inside one interval would not
    do: on every planner's polynomial pieces the first variation vanishes there; only across a
    waypoint does it see the jumps of jerk and snap that min-jerk has not.)

    Returns
    -------
    change : callable
        ``change(eps)``: the cost of the bumped motion minus that of ``trajectory``, by quadrature.
    first_variation, bump_cost, scale : float
        ``change(eps) = 2 eps first_variation + eps^2 bump_cost``;
        ``scale = sqrt(J_local bump_cost)``.
    """
    i = int(rng.integers(1, len(times) - 1))
    joint = int(rng.integers(0, trajectory.dof))
    start, length = times[i - 1], times[i + 1] - times[i - 1]
    polynomial = np.polynomial.Polynomial
    bump = (
        polynomial([0, 0, 0, 1])
        * polynomial([-1, 1]) ** 3
        * polynomial([-(times[i] - start) / length, 1])
        * polynomial(rng.normal(size=3))
    )
    nodes, node_weights = np.polynomial.legendre.leggauss(16)
    # Gauss points on each of the two intervals (the trajectory is smooth only piecewise).
    edges = (times[i - 1 : i + 2] - start) / length
    u = np.concatenate([a + (b - a) * (nodes + 1) / 2 for a, b in zip(edges[:-1], edges[1:])])
    weights = np.concatenate(
        [node_weights * (b - a) * length / 2 for a, b in zip(edges[:-1], edges[1:])]
    )
    base_jerk = trajectory(start + length * u, 3)[:, joint]
    bump_jerk = bump.deriv(3)(u) / length**3

    def change(eps):
        return float(np.sum(weights * ((base_jerk + eps * bump_jerk) ** 2 - base_jerk**2)))

    first_variation = float(np.sum(weights * base_jerk * bump_jerk))
    bump_cost = float(np.sum(weights * bump_jerk**2))
    return (
        change,
        first_variation,
        bump_cost,
        float(np.sqrt(np.sum(weights * base_jerk**2) * bump_cost)),
    )


def test_minjerk_cost_grows_under_every_admissible_bump(rng):
    # At the minimum the first variation vanishes: any bump, of either sign, raises the cost.
    times, positions = random_waypoints(rng, 6)
    trajectory = plan_minjerk(times, positions)
    for _ in range(10):
        change, first_variation, bump_cost, scale = bump_cost_change(trajectory, times, rng)
        assert abs(first_variation) <= 1e-9 * scale
        for eps in (0.1, 1e-3, -1e-3, -0.1):
            assert change(eps) > 0
            assert change(eps) == pytest.approx(eps**2 * bump_cost, rel=1e-6)


@pytest.mark.parametrize('name', ['5b5', '353'])
def test_the_bump_lowers_the_cost_of_other_plans(rng, name):
    # The same bumps find a cheaper motion near 5-B-5 and 3-5-3 (neither is the minimum), so the
    # test above is not vacuous. 3-5-3 is C4 inside its quintic part: only bumps around t_1 and
    # t_(n-2) see it.
    times, positions = random_waypoints(rng, 6)
    trajectory = PLANNERS[name](times, positions)
    lowered = 0
    for _ in range(10):
        change, first_variation, bump_cost, scale = bump_cost_change(trajectory, times, rng)
        lowered += change(-first_variation / bump_cost) < -1e-6 * scale**2 / bump_cost
    assert lowered >= 3


# -- a start from a moving state (replanning) ---------------------------------------------------
MOVING_TIMES = np.array([0.0, 1.0, 2.2, 3.0, 4.5])
MOVING_POSITIONS = np.array(
    [[0.0, 0.2], [0.4, 0.5], [0.1, 0.9], [-0.3, 0.6], [0.0, 0.1]], dtype=float
)
START_STATE = (np.array([0.3, -0.2]), np.array([-0.5, 0.4]))


@pytest.mark.parametrize('method', ['5b5', 'minjerk'])
@pytest.mark.parametrize('n', [2, 3, 5])
def test_a_plan_from_a_moving_state_starts_there_and_ends_at_rest(method, n):
    times, positions = MOVING_TIMES[:n], MOVING_POSITIONS[:n]
    trajectory = plan(method, times, positions, start_state=START_STATE)
    np.testing.assert_allclose(trajectory(times), positions, atol=1e-9)
    for nu, expected in ((1, START_STATE[0]), (2, START_STATE[1])):
        np.testing.assert_allclose(trajectory.one_sided([times[0]], nu, 'right')[0], expected)
        np.testing.assert_allclose(
            trajectory.one_sided([times[-1]], nu, 'left')[0], 0.0, atol=1e-9
        )
    figures = metrics(trajectory)
    assert figures.max_acceleration_jump < 1e-7


@pytest.mark.parametrize('method', ['5b5', 'minjerk'])
def test_a_moving_start_keeps_its_state_when_the_times_are_stretched_for_the_limits(method):
    limits = Limits(max_velocity=0.6, max_acceleration=1.5, max_jerk=8.0)
    trajectory = plan(
        method, MOVING_TIMES * 0.3, MOVING_POSITIONS, start_state=START_STATE, limits=limits
    )
    assert trajectory.info['time_scale'] > 1
    usage = limits.usage(trajectory)
    assert max(float(np.max(fraction)) for fraction in usage) <= 1 + 1e-6
    np.testing.assert_allclose(trajectory(0.0, 1), START_STATE[0])
    np.testing.assert_allclose(trajectory(0.0, 2), START_STATE[1])


def test_a_start_state_that_breaks_a_limit_cannot_be_planned():
    with pytest.raises(PlanningError, match=r"the start state itself breaks them"):
        plan_5b5(
            MOVING_TIMES,
            MOVING_POSITIONS,
            start_state=START_STATE,
            limits=Limits(max_velocity=0.1),
        )


@pytest.mark.parametrize(
    'call, match',
    [
        (
            lambda: plan_5b5(
                MOVING_TIMES, MOVING_POSITIONS, start_state=START_STATE, optimize='jerk'
            ),
            r"optimize='jerk' plans from rest",
        ),
        (
            lambda: plan('353', MOVING_TIMES, MOVING_POSITIONS, start_state=START_STATE),
            r"method '353' has no option 'start_state'",
        ),
        (
            lambda: plan_5b5(MOVING_TIMES, MOVING_POSITIONS, start_state=(np.zeros(3), 0.0)),
            r"start_state velocity",
        ),
        (
            lambda: plan_5b5(MOVING_TIMES, MOVING_POSITIONS, start_state=(np.nan, 0.0)),
            r"start_state velocity must be finite, got nan",
        ),
        (
            lambda: plan_5b5(MOVING_TIMES, MOVING_POSITIONS, start_state=(1.0, 2.0, 3.0)),
            r"start_state must be \(velocity, acceleration\)",
        ),
    ],
)
def test_bad_start_states_are_rejected_naming_them(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_a_start_state_at_rest_is_the_plan_from_rest():
    from_rest = plan_5b5(MOVING_TIMES, MOVING_POSITIONS)
    at_rest = plan_5b5(MOVING_TIMES, MOVING_POSITIONS, start_state=(0.0, np.zeros(2)))
    np.testing.assert_array_equal(at_rest.coefficients, from_rest.coefficients)
