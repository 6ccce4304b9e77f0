"""metrics: boundary states, peaks, jerk energy against analytic cases, jumps, waypoint error."""

import json

import numpy as np
import pytest
from fivebfive_planner.core import (
    Metrics,
    Trajectory,
    metrics,
    plan_5b5,
    plan_353,
    plan_bspline,
    plan_minjerk,
    quintic_segment,
)
from fivebfive_planner.core.metrics import jerk_squared_integral, peak_abs
from numpy.polynomial import Polynomial
from scipy.integrate import quad
from scipy.interpolate import PPoly
from waypoint_sets import random_waypoints

REST_TO_REST = Polynomial([0, 0, 0, 10, -15, 6])  # q = q0 + D p(t / T) from rest to rest


def polynomial_peak(polynomial, start, end):
    """Max |polynomial| on [start, end]: at an end or a real root of its derivative."""
    roots = polynomial.deriv().roots()
    inside = roots[(np.abs(roots.imag) < 1e-9) & (roots.real >= start) & (roots.real <= end)].real
    return float(np.max(np.abs(polynomial(np.concatenate([[start, end], inside])))))


def test_the_rest_to_rest_constants():
    # Derive 15/8, 10/sqrt(3), 60 and 720 rather than trust them.
    assert polynomial_peak(REST_TO_REST.deriv(1), 0, 1) == pytest.approx(15 / 8, rel=1e-14)
    assert polynomial_peak(REST_TO_REST.deriv(2), 0, 1) == pytest.approx(
        10 / np.sqrt(3), rel=1e-14
    )
    assert polynomial_peak(REST_TO_REST.deriv(3), 0, 1) == pytest.approx(60.0, rel=1e-14)
    energy = (REST_TO_REST.deriv(3) ** 2).integ()
    assert energy(1) - energy(0) == pytest.approx(720.0, rel=1e-14)


@pytest.mark.parametrize('duration', [0.01, 0.8, 3.0, 50.0])
def test_rest_to_rest_quintic_figures(duration):
    distance = np.array([1.0, -0.3, 2.5, 0.0])
    start = np.array([0.2, 1.0, -1.0, 0.5])
    zeros = np.zeros(4)
    figures = metrics(
        quintic_segment(start, zeros, zeros, start + distance, zeros, zeros, duration)
    )
    size = np.abs(distance)
    np.testing.assert_allclose(figures.peak_velocity, 15 / 8 * size / duration, rtol=1e-10)
    np.testing.assert_allclose(
        figures.peak_acceleration, 10 / np.sqrt(3) * size / duration**2, rtol=1e-10
    )
    np.testing.assert_allclose(figures.peak_jerk, 60 * size / duration**3, rtol=1e-10)
    assert figures.jerk_squared_integral == pytest.approx(
        720 * np.sum(distance**2) / duration**5, rel=1e-12
    )
    np.testing.assert_allclose(figures.boundary_velocity, 0.0, atol=1e-9 * size.max() / duration)
    np.testing.assert_allclose(
        figures.boundary_acceleration, 0.0, atol=1e-9 * size.max() / duration**2
    )
    assert figures.max_acceleration_jump == 0.0 and figures.max_jerk_jump == 0.0
    assert figures.waypoint_error is None
    assert figures.duration == duration


def test_peaks_of_a_general_quintic_per_joint(rng):
    # Each joint peaks at its own time, often not on a sample: compare with the exact extrema.
    duration = 1.3
    boundary = [rng.normal(scale=s, size=6) for s in (1.0, 2.0, 5.0, 1.0, 2.0, 5.0)]
    segment = quintic_segment(*boundary, duration)
    figures = metrics(segment)
    # The same quintic, solved independently in the monomial basis.
    powers = np.arange(6)
    rows = []
    for t in (0.0, duration):
        rows += [
            t**powers,
            np.r_[0, powers[1:] * t ** (powers[1:] - 1)],
            np.r_[0, 0, powers[2:] * (powers[2:] - 1) * t ** (powers[2:] - 2)],
        ]
    q0, v0, a0, q1, v1, a1 = boundary
    coefficients = np.linalg.solve(np.array(rows), np.array([q0, v0, a0, q1, v1, a1]))
    for joint in range(6):
        quintic = Polynomial(coefficients[:, joint])
        for nu, peak in (
            (1, figures.peak_velocity),
            (2, figures.peak_acceleration),
            (3, figures.peak_jerk),
        ):
            assert peak[joint] == pytest.approx(
                polynomial_peak(quintic.deriv(nu), 0, duration), rel=1e-9
            )
    np.testing.assert_allclose(figures.boundary_velocity, np.abs([v0, v1]), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        figures.boundary_acceleration, np.abs([a0, a1]), rtol=1e-9, atol=1e-9
    )


def test_a_peak_that_is_a_left_limit_counts():
    # [0, 1]: q = t^4 (jerk 24 t, largest just before 1); [1, 2]: q = 1 (jerk 0). __call__(1) sees
    # the right piece, so only the left limit shows the peak of 24.
    c = np.zeros((5, 2, 1))
    c[0, 0, 0] = 1.0
    c[4, 1, 0] = 1.0
    trajectory = Trajectory.from_ppoly(PPoly(c, [0.0, 1.0, 2.0]))
    assert peak_abs(trajectory, 3)[0] == pytest.approx(24.0, rel=1e-12)
    assert metrics(trajectory).max_jerk_jump == pytest.approx(24.0, rel=1e-12)


def test_jumps_at_a_breakpoint_are_the_differences_of_the_limits():
    # Two quintics meeting in position and velocity, with accelerations 2 and -1 (and 0.5, 0.5).
    first = quintic_segment(
        [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 2.0], [0.5, 0.5], [2.0, 0.5], 1.0
    )
    second = quintic_segment(
        [1.0, 2.0], [0.5, 0.5], [-1.0, 0.5], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], 2.0
    )
    joined = Trajectory.concatenate([first, second.shifted(1.0)])
    figures = metrics(joined)
    assert figures.max_acceleration_jump == pytest.approx(3.0, rel=1e-12)
    jerk_jump = np.max(np.abs(second(0.0, 3) - first(1.0, 3)))
    assert figures.max_jerk_jump == pytest.approx(jerk_jump, rel=1e-12)


def test_353_jerk_jumps_and_minjerk_does_not(rng):
    times, positions = random_waypoints(rng, 6)
    three_five_three, minimum = (
        metrics(plan_353(times, positions)),
        metrics(plan_minjerk(times, positions)),
    )
    assert three_five_three.max_jerk_jump > 1e-2 * np.max(three_five_three.peak_jerk)
    assert three_five_three.max_acceleration_jump <= 1e-9 * np.max(
        three_five_three.peak_acceleration
    )
    assert minimum.max_jerk_jump <= 1e-8 * np.max(minimum.peak_jerk)
    assert minimum.max_acceleration_jump <= 1e-9 * np.max(minimum.peak_acceleration)


def test_boundary_states_tell_rest_from_the_bspline_defect(rng):
    times, positions = random_waypoints(rng, 5)
    at_rest, bspline = metrics(plan_5b5(times, positions)), metrics(plan_bspline(times, positions))
    assert at_rest.boundary_velocity.shape == at_rest.boundary_acceleration.shape == (2, 5)
    assert (
        np.max(at_rest.boundary_velocity) <= 1e-10
        and np.max(at_rest.boundary_acceleration) <= 1e-9
    )
    end_velocities = np.abs(plan_bspline(times, positions)(times[[0, -1]], 1))
    np.testing.assert_allclose(bspline.boundary_velocity, end_velocities, rtol=1e-12)
    assert np.all(bspline.boundary_velocity.max(axis=1) > 1e-2)
    assert np.max(bspline.boundary_acceleration) <= 1e-9


def test_jerk_integral_of_a_rational_trajectory_matches_adaptive_quadrature(rng):
    times, positions = random_waypoints(rng, 6)
    trajectory = plan_5b5(times, positions, weights=rng.uniform(0.2, 5.0, 8))
    assert trajectory.is_rational
    x = trajectory.breakpoints
    reference = sum(
        quad(lambda t: float(np.sum(trajectory(t, 3) ** 2)), a, b, epsabs=0, epsrel=1e-12)[0]
        for a, b in zip(x[:-1], x[1:])
    )
    assert jerk_squared_integral(trajectory) == pytest.approx(reference, rel=1e-8)


def test_waypoint_error(rng):
    times, positions = random_waypoints(rng, 6)
    trajectory = plan_5b5(times, positions)
    assert metrics(trajectory, (times, positions)).waypoint_error <= 1e-10
    moved = positions.copy()
    moved[3, 2] += 0.01
    assert metrics(trajectory, (times, moved)).waypoint_error == pytest.approx(0.01, abs=1e-10)
    # Off the waypoint times the same positions are missed.
    late = times + np.r_[0.0, 0.1, 0.0, 0.0, 0.0, 0.0]
    expected = np.max(np.abs(trajectory(late[1]) - positions[1]))
    assert metrics(trajectory, (late, positions)).waypoint_error == pytest.approx(
        expected, rel=1e-12
    )


def test_waypoints_must_fit_the_trajectory(rng):
    times, positions = random_waypoints(rng, 4)
    trajectory = plan_5b5(times, positions)
    with pytest.raises(
        ValueError, match='waypoint positions have 3 joints but the trajectory has 5'
    ):
        metrics(trajectory, (times, positions[:, :3]))


def test_waypoints_are_checked_like_a_planner_input(rng):
    times, positions = random_waypoints(rng, 4)
    trajectory = plan_5b5(times, positions)
    with pytest.raises(ValueError, match=r'times must be strictly increasing, got times\[1\]'):
        metrics(trajectory, (times[[0, 2, 1, 3]], positions))


def test_metrics_as_dict_is_json(rng):
    times, positions = random_waypoints(rng, 4)
    figures = metrics(plan_minjerk(times, positions), (times, positions))
    assert isinstance(figures, Metrics)
    plain = json.loads(json.dumps(figures.as_dict()))
    assert set(plain) == {
        'boundary_velocity',
        'boundary_acceleration',
        'peak_velocity',
        'peak_acceleration',
        'peak_jerk',
        'jerk_squared_integral',
        'max_acceleration_jump',
        'max_jerk_jump',
        'waypoint_error',
        'duration',
    }
    np.testing.assert_array_equal(plain['peak_jerk'], figures.peak_jerk)
    assert plain['duration'] == figures.duration
