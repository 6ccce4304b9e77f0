"""quintic_segment: the six boundary conditions, the two typos of the paper's eq. 10, bad input."""

import numpy as np
import pytest
from fivebfive_planner.core import Trajectory, quintic_segment

DURATIONS = [1e-3, 0.05, 1.0, 7.5, 100.0]


def random_boundary(rng, dof):
    """q0, v0, a0, q1, v1, a1, each shape (dof,), of mixed signs and sizes."""
    return tuple(rng.normal(scale=scale, size=dof) for scale in (1.0, 2.0, 5.0, 1.0, 2.0, 5.0))


def derivative_scale(boundary, duration, nu):
    """The size of the nu-th derivative's terms.

    Positions / T^nu, velocities / T^(nu-1), accelerations T^(2-nu). Rounding errors scale with
    the largest term, not with the (possibly cancelling) result.
    """
    q0, v0, a0, q1, v1, a1 = (np.abs(b) for b in boundary)
    return (
        (q0 + q1) / duration**nu
        + (v0 + v1) / duration ** (nu - 1)
        + (a0 + a1) * duration ** (2 - nu)
    )


def assert_within(actual, expected, tolerance):
    """Per-joint absolute tolerance (an array), with the offending excess in the message."""
    excess = np.abs(actual - expected) / tolerance
    assert np.all(excess <= 1), (
        f"error up to {np.max(excess):.3g} x tolerance: {actual} vs {expected}"
    )


@pytest.mark.parametrize('duration', DURATIONS)
@pytest.mark.parametrize('dof', [1, 3, 7])
def test_six_boundary_conditions(rng, duration, dof):
    for _ in range(5):
        boundary = random_boundary(rng, dof)
        q0, v0, a0, q1, v1, a1 = boundary
        segment = quintic_segment(*boundary, duration)
        assert isinstance(segment, Trajectory)
        assert segment.start_time == 0.0 and segment.end_time == duration and segment.dof == dof
        for nu, (start, end) in enumerate([(q0, q1), (v0, v1), (a0, a1)]):
            tolerance = 1e-13 * derivative_scale(boundary, duration, nu)
            assert_within(segment(0.0, nu), start, tolerance)
            assert_within(segment(duration, nu), end, tolerance)


@pytest.mark.parametrize('duration', DURATIONS)
def test_it_is_one_quintic_piece(rng, duration):
    # Six conditions fix a quintic uniquely; being of degree <= 5 means its jerk is a quadratic,
    # whose third differences vanish.
    boundary = random_boundary(rng, 4)
    segment = quintic_segment(*boundary, duration)
    np.testing.assert_array_equal(segment.breakpoints, [0.0, duration])
    jerk = segment(np.linspace(0.0, duration, 4), 3)
    third_difference = jerk[3] - 3 * jerk[2] + 3 * jerk[1] - jerk[0]
    assert np.all(np.abs(third_difference) <= 1e-11 * derivative_scale(boundary, duration, 3))
    assert segment.info['method'] == 'quintic'
    assert not segment.is_rational


def test_scalar_and_broadcast_boundary_values():
    segment = quintic_segment(0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0)
    assert segment.dof == 1
    np.testing.assert_allclose(segment(1.0), [1.0], atol=1e-15)  # rest to rest is symmetric
    mixed = quintic_segment([0.0, 1.0, 2.0], 0.5, 0.0, [1.0, 1.0, 1.0], 0.0, [1.0, 2.0, 3.0], 1.5)
    assert mixed.dof == 3
    np.testing.assert_allclose(mixed(0.0, 1), [0.5, 0.5, 0.5], atol=1e-14)
    np.testing.assert_allclose(mixed(1.5, 2), [1.0, 2.0, 3.0], atol=1e-12)


def test_rest_to_rest_is_the_textbook_polynomial(rng):
    # q0 + D (10 s^3 - 15 s^4 + 6 s^5), s = t / T.
    q0, q1, duration = rng.normal(size=3), rng.normal(size=3), 1.7
    t = np.linspace(0.0, duration, 29)
    s = (t / duration)[:, None]
    expected = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    zeros = np.zeros(3)
    np.testing.assert_allclose(
        quintic_segment(q0, zeros, zeros, q1, zeros, zeros, duration)(t),
        expected,
        rtol=0,
        atol=1e-14,
    )


# -- the paper's eq. 10 as printed ----------------------------------------------------------------
def eq10_coefficients(q0, v0, a0, q1, v1, a1, T, t2_typo, t4_typo):
    """Coefficients c0..c5 of eq. 10, with or without each of its two printed typos."""
    c0, c1 = q0, v0
    c2 = v0 / 2 if t2_typo else a0 / 2
    c3 = (20 * q1 - 20 * q0 - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T**2) / (2 * T**3)
    velocity_term = -(14 * v1 + 16 * v0) * T if t4_typo else (14 * v1 + 16 * v0) * T
    c4 = (30 * q0 - 30 * q1 + velocity_term + (3 * a0 - 2 * a1) * T**2) / (2 * T**4)
    c5 = (12 * q1 - 12 * q0 - (6 * v1 + 6 * v0) * T - (a0 - a1) * T**2) / (2 * T**5)
    return np.array([c0, c1, c2, c3, c4, c5])


def eq10_boundary(coefficients, T):
    """(q, v, a) at t = 0 and t = T of the power series sum_k c_k t^k."""
    series = np.polynomial.Polynomial(coefficients)
    return [(series.deriv(nu)(0.0), series.deriv(nu)(T)) for nu in range(3)]


def test_corrected_eq10_meets_all_six_conditions_and_is_what_the_core_computes(rng):
    for _ in range(20):
        q0, v0, a0, q1, v1, a1 = rng.normal(size=6)
        T = rng.uniform(0.3, 3.0)
        coefficients = eq10_coefficients(q0, v0, a0, q1, v1, a1, T, t2_typo=False, t4_typo=False)
        targets = [(q0, q1), (v0, v1), (a0, a1)]
        for (start, end), (want_start, want_end) in zip(eq10_boundary(coefficients, T), targets):
            assert start == pytest.approx(want_start, abs=1e-11)
            assert end == pytest.approx(want_end, abs=1e-11)
        t = np.linspace(0.0, T, 13)
        np.testing.assert_allclose(
            quintic_segment(q0, v0, a0, q1, v1, a1, T)(t)[:, 0],
            np.polynomial.Polynomial(coefficients)(t),
            rtol=0,
            atol=1e-12,
        )


def test_printed_t2_coefficient_gives_the_wrong_start_acceleration(rng):
    # As printed, q''(0) = 2 * (theta_dot_0 / 2) = v0: a velocity where the acceleration belongs.
    q0, v0, a0, q1, v1, a1 = rng.normal(size=6)
    coefficients = eq10_coefficients(q0, v0, a0, q1, v1, a1, 1.3, t2_typo=True, t4_typo=False)
    (_, _), (_, _), (start_acceleration, _) = eq10_boundary(coefficients, 1.3)
    assert start_acceleration == pytest.approx(v0, abs=1e-12)
    assert abs(start_acceleration - a0) > 1e-3


def test_printed_t4_sign_breaks_the_end_conditions(rng):
    # Only the t^4 velocity sign as printed (t^2 already corrected): q(T) misses q1 by
    # -(14 v1 + 16 v0) T.
    q0, v0, a0, q1, v1, a1 = rng.normal(size=6)
    T = 1.3
    coefficients = eq10_coefficients(q0, v0, a0, q1, v1, a1, T, t2_typo=False, t4_typo=True)
    (_, end_position), (_, end_velocity), (_, end_acceleration) = eq10_boundary(coefficients, T)
    assert end_position - q1 == pytest.approx(-(14 * v1 + 16 * v0) * T, rel=1e-10)
    assert abs(end_position - q1) > 1e-3
    assert abs(end_velocity - v1) > 1e-3 and abs(end_acceleration - a1) > 1e-3


def test_printed_eq10_is_right_only_from_rest_to_rest(rng):
    # Why the typos hide in the paper's own examples: with v0 = v1 = a0 = a1 = 0 both misprints
    # vanish. 5-B-5's quintics start or end at a NURBS junction, where the velocity is not zero.
    q0, q1, T = rng.normal(), rng.normal(), 2.0
    printed = eq10_coefficients(q0, 0.0, 0.0, q1, 0.0, 0.0, T, t2_typo=True, t4_typo=True)
    corrected = eq10_coefficients(q0, 0.0, 0.0, q1, 0.0, 0.0, T, t2_typo=False, t4_typo=False)
    np.testing.assert_allclose(printed, corrected, rtol=1e-15, atol=0)


# -- bad input ------------------------------------------------------------------------------------
@pytest.mark.parametrize('duration', [0.0, -1.0, np.nan, np.inf, -np.inf])
def test_rejects_bad_duration(duration):
    with pytest.raises(ValueError, match='duration must be a positive number of seconds'):
        quintic_segment(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, duration)


@pytest.mark.parametrize('index, name', list(enumerate(['q0', 'v0', 'a0', 'q1', 'v1', 'a1'])))
@pytest.mark.parametrize('bad', [np.nan, np.inf])
def test_rejects_non_finite_boundary_values(index, name, bad):
    values = [np.zeros(3) for _ in range(6)]
    values[index] = np.array([0.0, bad, 0.0])
    with pytest.raises(ValueError, match=rf'{name} must be finite, got {bad} at index \(1,\)'):
        quintic_segment(*values, 1.0)


def test_rejects_boundary_values_of_different_lengths():
    with pytest.raises(
        ValueError,
        match=r'boundary values must share one shape \(dof,\), got q0 \(2,\), v0 \(3,\)',
    ):
        quintic_segment(np.zeros(2), np.zeros(3), 0.0, np.ones(2), 0.0, 0.0, 1.0)


def test_rejects_matrix_boundary_values():
    with pytest.raises(
        ValueError, match=r'boundary values must be scalars or shape \(dof,\), got shape \(2, 2\)'
    ):
        quintic_segment(np.zeros((2, 2)), 0.0, 0.0, 1.0, 0.0, 0.0, 1.0)
