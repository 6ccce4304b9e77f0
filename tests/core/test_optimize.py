"""plan_5b5(optimize='jerk').

Still 5-B-5, never worse than the default, at the bound for degree 5.
"""

import numpy as np
import pytest
from fivebfive_planner.core import Limits, metrics, plan_5b5, plan_minjerk
from fivebfive_planner.core.fivebfive import build_5b5
from fivebfive_planner.core.optimize import (
    WEIGHT_BOUNDS,
    WEIGHT_SEARCH_MAX_WAYPOINTS,
    JerkProblem,
    optimize_jerk,
)


def random_problem(rng, n, dof=5):
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 2.0, n - 1))])
    return times, rng.uniform(-1.5, 1.5, (n, dof))


def jerk_cost(trajectory):
    return metrics(trajectory).jerk_squared_integral


@pytest.mark.parametrize('degree', [3, 5])
def test_cost_gradient_matches_central_differences(rng, degree):
    times, positions = random_problem(rng, 8)
    problem = JerkProblem(times, positions, degree)
    weights = rng.uniform(0.5, 2.0, problem.weight_count)
    _, _, gradient = problem.solve(weights, gradient=True)
    step = 1e-6
    finite = np.array(
        [
            (problem.solve(weights + step * e)[0] - problem.solve(weights - step * e)[0])
            / (2 * step)
            for e in np.eye(problem.weight_count)
        ]
    )
    np.testing.assert_allclose(gradient, finite, rtol=1e-5, atol=1e-6 * np.abs(finite).max())


@pytest.mark.parametrize('degree', [3, 5])
@pytest.mark.parametrize('n', [3, 4, 7, 12])
def test_predicted_cost_is_the_cost_of_the_returned_trajectory(rng, degree, n):
    times, positions = random_problem(rng, n)
    trajectory = plan_5b5(times, positions, degree=degree, optimize='jerk')
    report = trajectory.info['optimization']
    # The optimiser integrates the rational piece with 8 Gauss nodes per knot interval; metrics
    # adapts.
    assert jerk_cost(trajectory) == pytest.approx(report["jerk_integral"], rel=1e-3)
    assert report['jerk_integral'] <= report['initial_jerk_integral'] * (1 + 1e-12)


@pytest.mark.parametrize('degree', [3, 5])
@pytest.mark.parametrize('n', [3, 4, 6, 10, 15])
def test_optimised_is_still_5b5(rng, degree, n):
    times, positions = random_problem(rng, n)
    trajectory = plan_5b5(times, positions, degree=degree, optimize='jerk')
    m = metrics(trajectory, (times, positions))
    assert m.waypoint_error < 1e-10
    assert np.max(m.boundary_velocity) < 1e-9 and np.max(m.boundary_acceleration) < 1e-8
    interior = trajectory.breakpoints[1:-1]
    for nu in range(3):
        left = trajectory.one_sided(interior, nu, 'left')
        right = trajectory.one_sided(interior, nu, 'right')
        np.testing.assert_allclose(left, right, atol=1e-8 * max(1.0, np.abs(right).max()))
    if n >= 4:
        weights = trajectory.info['weights']
        assert trajectory.info['nurbs'] is not None
        assert trajectory.is_rational == bool(np.ptp(weights) > 0)
        assert weights.shape == (n - 3 + degree,)
        assert np.all(weights >= WEIGHT_BOUNDS[0] * (1 - 1e-12)) and np.all(
            weights <= WEIGHT_BOUNDS[1] * (1 + 1e-12)
        )
    # The first and last segments are quintics from and to rest, so they start at waypoints 0
    # and 1.
    segment_times = trajectory.info['segment_times']
    assert (
        segment_times[0] == times[0]
        and segment_times[1] == times[1]
        and segment_times[-1] == times[-1]
    )


@pytest.mark.parametrize('n', [5, 9, 16])
def test_never_worse_than_default_and_never_below_the_bound(rng, n):
    times, positions = random_problem(rng, n)
    bound = jerk_cost(plan_minjerk(times, positions))
    for degree in (3, 5):
        default = jerk_cost(plan_5b5(times, positions, degree=degree))
        optimised = jerk_cost(plan_5b5(times, positions, degree=degree, optimize='jerk'))
        assert optimised <= default * (1 + 1e-12)
        assert optimised >= bound * (1 - 1e-9)


@pytest.mark.parametrize('n', [4, 7, 13, 20])
def test_degree_5_reaches_the_min_jerk_interpolant(rng, n):
    times, positions = random_problem(rng, n)
    optimised = plan_5b5(times, positions, degree=5, optimize='jerk')
    minjerk = plan_minjerk(times, positions)
    assert jerk_cost(optimised) == pytest.approx(jerk_cost(minjerk), rel=1e-7)
    grid = np.linspace(times[0], times[-1], 2001)
    np.testing.assert_allclose(optimised(grid), minjerk(grid), atol=1e-7)
    np.testing.assert_allclose(optimised(grid, 2), minjerk(grid, 2), atol=1e-5)


def test_junction_states_are_the_least_squares_optimum(rng):
    times, positions = random_problem(rng, 8)
    weights, (velocities, accelerations), report = optimize_jerk(times, positions, 5)
    best = jerk_cost(build_5b5(times, positions, 5, weights, (velocities, accelerations)))
    for _ in range(5):
        nudged = (
            velocities + 1e-3 * rng.standard_normal(velocities.shape),
            accelerations + 1e-3 * rng.standard_normal(accelerations.shape),
        )
        assert jerk_cost(build_5b5(times, positions, 5, weights, nudged)) > best


def test_degree_3_weights_beat_unit_weights(rng):
    """The weight search does real work for degree 3.

    Better than the best junctions at unit weights.
    """
    times, positions = random_problem(rng, 10)
    _, _, report = optimize_jerk(times, positions, 3)
    assert report['jerk_integral'] < 0.99 * report['initial_jerk_integral']


def test_optimised_plan_respects_limits(rng):
    times, positions = random_problem(rng, 9)
    limits = Limits(max_velocity=0.6, max_acceleration=1.5, max_jerk=8.0)
    trajectory = plan_5b5(times / 3, positions, optimize='jerk', limits=limits)
    usage = limits.usage(trajectory)
    assert max(np.max(usage.velocity), np.max(usage.acceleration), np.max(usage.jerk)) <= 1 + 1e-8
    assert max(np.max(usage.velocity), np.max(usage.acceleration), np.max(usage.jerk)) > 0.999
    assert trajectory.info['time_scale'] > 1


def test_two_waypoints_need_no_optimisation():
    trajectory = plan_5b5([0.0, 2.0], [[0.0, 1.0], [1.0, -1.0]], optimize='jerk')
    assert trajectory.info['nurbs'] is None and 'optimization' not in trajectory.info


def test_unknown_optimize_mode_is_rejected():
    with pytest.raises(ValueError, match=r"optimize must be one of .* got 'time'"):
        plan_5b5([0.0, 1.0, 2.0], np.zeros((3, 2)), optimize='time')


@pytest.mark.parametrize('degree', [3, 5])
def test_fixed_weight_path_agrees_with_the_search_path(rng, degree):
    """The O(n) junction solve (trajectory + quadrature) and the dense one agree on the optimum."""
    times, positions = random_problem(rng, 9)
    problem = JerkProblem(times, positions, degree)
    weights = rng.uniform(0.5, 2.0, problem.weight_count)
    fixed_cost, fixed_parameters = problem.solve_fixed(weights)
    dense_cost, dense_parameters = problem.solve(weights)
    assert fixed_cost == pytest.approx(dense_cost, rel=1e-9)
    np.testing.assert_allclose(fixed_parameters, dense_parameters, rtol=1e-7, atol=1e-9)


def test_weight_search_runs_where_it_pays_and_is_skipped_where_it_cannot(rng):
    times, positions = random_problem(rng, 10)
    searched = plan_5b5(times, positions, degree=3, optimize='jerk').info['optimization']
    assert searched['weight_search'] == 'done' and searched['iterations'] > 0
    quintic = plan_5b5(times, positions, degree=5, optimize='jerk').info['optimization']
    assert quintic['weight_search'].startswith('skipped: not needed')


def test_large_problems_still_get_the_best_junction_states(rng):
    """Beyond WEIGHT_SEARCH_MAX_WAYPOINTS only the junctions are optimised, in O(n).

    Still optimal for the given weights, so never worse than the Bessel default.
    """
    n = WEIGHT_SEARCH_MAX_WAYPOINTS + 30
    times, positions = random_problem(rng, n)
    trajectory = plan_5b5(times, positions, degree=3, optimize='jerk')
    report = trajectory.info['optimization']
    assert report['weight_search'].startswith('skipped: too large')
    assert np.all(trajectory.info['weights'] == 1.0)
    assert jerk_cost(trajectory) <= jerk_cost(plan_5b5(times, positions, degree=3)) * (1 + 1e-12)
    velocities = trajectory.info['junction_velocities']
    nudged = (
        velocities + 1e-3 * rng.standard_normal(velocities.shape),
        trajectory.info['junction_accelerations'],
    )
    assert jerk_cost(build_5b5(times, positions, 3, None, nudged)) > jerk_cost(trajectory)
