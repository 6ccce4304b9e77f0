"""Quintic Hermite interpolation of sampled states (the bridge's command between samples)."""

import numpy as np
import pytest
from fivebfive_planner.core.extremes import extreme_times
from fivebfive_planner.core.hermite import (
    MIN_KNOT_GAP,
    hermite_within,
    knot_samples,
    make_hermite,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.interpolate import BPoly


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


def _bernstein_hulls(times, positions, velocities, accelerations):
    """Per joint, (lowest, highest) Bernstein coefficient of position, velocity, acceleration.

    Independently of hermite_within: scipy's BPoly from the same derivatives, per joint.
    """
    hulls = []
    for j in range(positions.shape[1]):
        poly = BPoly.from_derivatives(
            times, np.stack([positions[:, j], velocities[:, j], accelerations[:, j]], axis=1)
        )
        hulls.append(
            [(d.c.min(), d.c.max()) for d in (poly, poly.derivative(), poly.derivative(2))]
        )
    return np.array(hulls)  # (dof, 3, 2)


def _exact_extremes(trajectory, nu):
    """(min, max) per joint of the nu-th derivative, exactly (at the extreme times)."""
    values = trajectory(extreme_times(trajectory, nu), nu)
    return values.min(axis=0), values.max(axis=0)


states_of_pieces = st.integers(2, 9).flatmap(
    lambda m: st.tuples(
        arrays(float, m - 1, elements=st.floats(1e-3, 2.0)),
        *(arrays(float, (m, 2), elements=st.floats(-3.0, 3.0)) for _ in range(3)),
    )
)


def _hull_bounds(hulls, factor, slack):
    """Bounds at the hulls, moved out by ``factor`` (around the range's centre) and ``slack``."""
    centre = hulls[:, 0].mean(axis=1)
    return [
        centre - (centre - hulls[:, 0, 0]) * factor - slack[0],
        centre + (hulls[:, 0, 1] - centre) * factor + slack[0],
        np.abs(hulls[:, 1]).max(axis=1) * factor + slack[1],
        np.abs(hulls[:, 2]).max(axis=1) * factor + slack[2],
    ]


def _polynomial_samples(coefficients, step, count):
    """Samples (q, v, a) of one polynomial per joint: the smooth data of a plan."""
    times = np.arange(count) * step
    polys = [np.polynomial.Polynomial(c) for c in coefficients]
    return (
        np.full(count - 1, step),
        *(np.stack([p.deriv(nu)(times) for p in polys], axis=1) for nu in range(3)),
    )


# Samples of a smooth motion: tiny residuals, so the cheap bound from them decides.
smooth_pieces = st.builds(
    _polynomial_samples,
    arrays(float, (2, 8), elements=st.floats(-2.0, 2.0)),
    st.sampled_from([1e-3, 1e-2, 5e-2]),
    st.integers(2, 40),
)


@settings(max_examples=200, deadline=None)
@given(pieces=st.one_of(states_of_pieces, smooth_pieces))
def test_hermite_within_is_the_bernstein_hull(pieces):
    """True exactly when the bounds contain scipy's Bernstein coefficients (BPoly)."""
    steps, positions, velocities, accelerations = pieces
    times = np.concatenate([[0.0], np.cumsum(steps)])
    states = (times, positions, velocities, accelerations)
    hulls = _bernstein_hulls(*states)
    # BPoly differentiates its position coefficients: rounding of |q| / T per derivative.
    rounding = 1e-14 * (1 + np.abs(positions).max()) / steps.min() ** np.arange(3)
    relaxed = _hull_bounds(hulls, 1 + 1e-9, rounding)
    assert hermite_within(*states, *relaxed)
    # Each bound in turn pulled in by one part in a million: refused, where that is above rounding.
    tightened = _hull_bounds(hulls, 1 - 1e-6, -rounding)
    for k, order in enumerate([0, 0, 1, 2]):
        if np.all(np.abs(relaxed[k] - tightened[k]) > 100 * rounding[order]):
            bounds = relaxed[:k] + [tightened[k]] + relaxed[k + 1 :]
            assert not hermite_within(*states, *bounds), k


@settings(max_examples=200, deadline=None)
@given(pieces=states_of_pieces, scale=st.floats(0.3, 1.5))
def test_hermite_within_never_passes_a_command_that_leaves_its_bounds(pieces, scale):
    steps, positions, velocities, accelerations = pieces
    times = np.concatenate([[0.0], np.cumsum(steps)])
    command = make_hermite(times, positions, velocities, accelerations)
    extremes = [_exact_extremes(command, nu) for nu in range(3)]
    # Bounds around the exact extremes, scaled: some pass, some do not.
    middle = (extremes[0][0] + extremes[0][1]) / 2
    half = (extremes[0][1] - extremes[0][0]) / 2 * scale
    speed = np.maximum(-extremes[1][0], extremes[1][1]) * scale
    acceleration = np.maximum(-extremes[2][0], extremes[2][1]) * scale
    if hermite_within(
        times,
        positions,
        velocities,
        accelerations,
        middle - half,
        middle + half,
        speed,
        acceleration,
    ):
        tolerance = 1e-9 * (1 + np.abs(middle) + half)
        assert np.all(extremes[0][0] >= middle - half - tolerance)
        assert np.all(extremes[0][1] <= middle + half + tolerance)
        assert np.all(np.maximum(-extremes[1][0], extremes[1][1]) <= speed * (1 + 1e-9) + 1e-12)
        assert np.all(
            np.maximum(-extremes[2][0], extremes[2][1]) <= acceleration * (1 + 1e-9) + 1e-12
        )


@pytest.mark.parametrize('field', [1, 2, 3])
def test_hermite_within_refuses_nan(field):
    times = np.array([0.0, 1.0, 2.0])
    states = [np.zeros((3, 2)) for _ in range(3)]
    states[field - 1][1, 0] = np.nan
    bounds = ([-1.0, -1.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0])
    assert hermite_within(times, *[np.zeros((3, 2))] * 3, *bounds)
    assert not hermite_within(times, *states, *bounds)


def test_hermite_within_without_an_acceleration_bound():
    times = np.array([0.0, 1.0])
    positions = np.array([[0.0], [0.1]])
    accelerations = np.array([[5.0], [0.0]])
    args = (times, positions, np.zeros((2, 1)), accelerations, [-1.0], [1.0], [2.0])
    assert hermite_within(*args)
    assert not hermite_within(*args, [1.0])
