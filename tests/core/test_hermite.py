"""Quintic Hermite interpolation of sampled states (the bridge's command between samples)."""

import numpy as np
import pytest
from fivebfive_planner.core.hermite import MIN_KNOT_GAP, knot_samples, make_hermite


def test_hermite_matches_every_sample_from_both_sides(rng):
    times = np.cumsum(rng.uniform(0.05, 0.3, 8))
    samples = [rng.normal(size=(8, 3)) for _ in range(3)]
    trajectory = make_hermite(times, *samples)
    # From the right: each interval starts at its sample.
    for got, expected in zip(trajectory.state(times), samples):
        np.testing.assert_allclose(got, expected, atol=1e-12)
    # From the left: each interval's polynomial ends at the next sample.
    for nu, expected in enumerate(samples):
        np.testing.assert_allclose(
            trajectory.one_sided(times[1:], nu, 'left'), expected[1:], atol=1e-9
        )


def test_hermite_reproduces_a_quintic_exactly(rng):
    coefficients = rng.normal(size=(6, 2))
    poly = [np.polynomial.Polynomial(coefficients[:, j]) for j in range(2)]

    def derivative(t, nu):
        return np.stack([p.deriv(nu)(t) if nu else p(t) for p in poly], axis=-1)

    times = np.array([0.0, 0.4, 1.1, 1.5])
    trajectory = make_hermite(
        times, derivative(times, 0), derivative(times, 1), derivative(times, 2)
    )
    query = np.linspace(0, 1.5, 101)
    state = trajectory.state(query)
    for nu, values in enumerate(state):
        np.testing.assert_allclose(values, derivative(query, nu), atol=1e-9)


def test_hermite_velocity_and_acceleration_are_its_derivatives(rng):
    times = np.array([0.0, 0.3, 0.8])
    trajectory = make_hermite(times, *(rng.normal(size=(3, 2)) for _ in range(3)))
    t, h = np.linspace(0.01, 0.79, 40), 1e-6
    state = trajectory.state(t)
    np.testing.assert_allclose(
        (trajectory.state(t + h).positions - trajectory.state(t - h).positions) / (2 * h),
        state.velocities,
        atol=1e-5,
    )
    np.testing.assert_allclose(
        (trajectory.state(t + h).velocities - trajectory.state(t - h).velocities) / (2 * h),
        state.accelerations,
        atol=1e-4,
    )


def test_hermite_holds_the_final_position_at_rest():
    trajectory = make_hermite([0.0, 1.0], [[0.0], [2.0]], [[0.0], [0.5]], [[0.0], [1.0]])
    state = trajectory.state(5.0)
    assert state.positions.tolist() == [2.0] and state.velocities.tolist() == [0.0]
    assert state.accelerations.tolist() == [0.0]


@pytest.mark.parametrize(
    'times, match',
    [
        ([0.0], r'at least 2 samples, got 1'),
        ([0.0, 0.0], r'strictly increasing, got times\[0\]=0.0 and times\[1\]=0.0'),
        ([0.0, np.nan], r'times must be finite, got nan at index \(1,\)'),
    ],
)
def test_hermite_rejects_bad_times(times, match):
    values = np.zeros((len(times), 2))
    with pytest.raises(ValueError, match=match):
        make_hermite(times, values, values, values)


def test_hermite_rejects_mismatched_samples():
    with pytest.raises(ValueError, match=r'velocities has shape \(3, 2\), expected \(2, dof\)'):
        make_hermite([0, 1], np.zeros((2, 2)), np.zeros((3, 2)), np.zeros((2, 2)))


def random_hermite(rng, pieces=6, dof=3):
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.5, pieces))])
    return make_hermite(times, *(rng.normal(size=(pieces + 1, dof)) for _ in range(3)))


@pytest.mark.parametrize('start, stop', [(0.0, np.inf), (0.37, 1.2), (0.9, np.inf), (0.0, 0.3)])
def test_knot_samples_interpolate_the_trajectory_exactly_on_the_span(rng, start, stop):
    trajectory = random_hermite(rng)
    samples = knot_samples(trajectory, start, stop)
    assert samples.times[0] == start
    assert samples.times[-1] == min(stop, trajectory.end_time)
    rebuilt = make_hermite(*samples)
    t = np.linspace(start, samples.times[-1], 1001)
    for nu, tolerance in ((0, 1e-12), (1, 1e-10), (2, 1e-8), (3, 1e-6)):
        scale = 1 + np.abs(trajectory(t, nu)).max()
        np.testing.assert_allclose(rebuilt(t, nu), trajectory(t, nu), atol=tolerance * scale)


def test_knot_samples_after_the_end_are_one_held_sample(rng):
    trajectory = random_hermite(rng)
    (time,), (position,), (velocity,), (acceleration,) = knot_samples(trajectory, 10.0)
    assert time == 10.0
    np.testing.assert_array_equal(position, trajectory(trajectory.end_time))
    assert not velocity.any() and not acceleration.any()


def test_knot_samples_drop_a_breakpoint_next_to_the_cut(rng):
    trajectory = random_hermite(rng)
    knot = trajectory.breakpoints[2]
    samples = knot_samples(trajectory, knot - MIN_KNOT_GAP / 2)
    assert knot not in samples.times and np.all(np.diff(samples.times) > MIN_KNOT_GAP)
    rebuilt = make_hermite(*samples)
    t = np.linspace(knot, trajectory.end_time, 301)
    np.testing.assert_allclose(rebuilt(t), trajectory(t), atol=1e-6)


@pytest.mark.parametrize(
    'start, stop, match',
    [
        (np.nan, 1.0, 'start must be finite'),
        (1.0, 1.0, 'before stop'),
        (np.inf, np.inf, 'finite'),
        (-0.5, 1.0, r"start = -0.5 s is before the trajectory's start_time 0.0 s"),
    ],
)
def test_knot_samples_reject_a_bad_span(rng, start, stop, match):
    with pytest.raises(ValueError, match=match):
        knot_samples(random_hermite(rng), start, stop)
