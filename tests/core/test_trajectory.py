"""Trajectory.

Immutability, evaluation (shapes, derivatives, outside the range), sampling, factories.
"""

from math import factorial

import numpy as np
import pytest
from fivebfive_planner.core import Trajectory, quintic_segment
from fivebfive_planner.core.trajectory import rational_derivatives, spline_to_ppoly
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial
from scipy.interpolate import PPoly, make_interp_spline


def random_ppoly(rng, breakpoints, dof, order=6):
    """A random piecewise polynomial (not continuous) with values shape (dof,)."""
    return PPoly(
        rng.normal(size=(order, len(breakpoints) - 1, dof)), np.asarray(breakpoints, float)
    )


def positive_denominator(rng, breakpoints):
    """A weight PPoly that is > 0 on every piece.

    Positive coefficients in the local variable t - x_i >= 0.
    """
    return PPoly(
        rng.uniform(0.2, 1.5, size=(3, len(breakpoints) - 1)), np.asarray(breakpoints, float)
    )


@pytest.fixture
def polynomial(rng):
    return Trajectory.from_ppoly(
        random_ppoly(rng, [0.5, 1.0, 1.7, 3.0], dof=3), info={'method': 'test'}
    )


@pytest.fixture
def rational(rng):
    x = [0.5, 1.0, 1.7, 3.0]
    return Trajectory.from_ppoly(random_ppoly(rng, x, dof=3), positive_denominator(rng, x))


def away_from(points, breakpoints, distance):
    return points[np.min(np.abs(points[:, None] - breakpoints[None, :]), axis=1) > distance]


# -- immutability --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    'name', ['start_time', 'end_time', 'duration', 'dof', 'breakpoints', 'info', 'is_rational']
)
def test_properties_have_no_setters(polynomial, name):
    with pytest.raises(AttributeError):
        setattr(polynomial, name, getattr(polynomial, name))


def test_breakpoints_are_read_only(polynomial):
    with pytest.raises(ValueError, match='read-only'):
        polynomial.breakpoints[0] = -1.0
    assert polynomial.start_time == 0.5


def test_info_is_read_only_and_a_copy(rng):
    info = {'method': 'test', 'weights': [1.0]}
    trajectory = Trajectory.from_ppoly(random_ppoly(rng, [0.0, 1.0], dof=2), info=info)
    with pytest.raises(TypeError):
        trajectory.info['method'] = 'other'
    info['method'] = 'changed later'
    assert trajectory.info['method'] == 'test'


def test_info_arrays_are_read_only_copies(rng):
    states = np.ones((2, 3))
    trajectory = Trajectory.from_ppoly(
        random_ppoly(rng, [0.0, 1.0], dof=3), info={'junction_velocities': states}
    )
    with pytest.raises(ValueError, match='read-only'):
        trajectory.info['junction_velocities'][0, 0] = 5.0
    states[0, 0] = 7.0  # the caller's array stays the caller's
    assert trajectory.info['junction_velocities'][0, 0] == 1.0
    tagged = trajectory.with_info(extra=np.zeros(2))
    assert (
        not tagged.info['extra'].flags.writeable
        and not tagged.info['junction_velocities'].flags.writeable
    )


def test_changing_the_source_ppoly_does_not_change_the_trajectory(rng):
    ppoly = random_ppoly(rng, [0.0, 1.0, 2.0], dof=2)
    trajectory = Trajectory.from_ppoly(ppoly)
    before = trajectory(np.linspace(0, 2, 7))
    ppoly.c[:] = 0.0
    ppoly.x[:] = [5.0, 6.0, 7.0]
    np.testing.assert_array_equal(trajectory(np.linspace(0, 2, 7)), before)
    assert trajectory.start_time == 0.0


def test_with_info_and_shifted_leave_the_original_alone(polynomial):
    t = np.linspace(polynomial.start_time, polynomial.end_time, 11)
    tagged = polynomial.with_info(method='other', extra=3)
    assert tagged.info['method'] == 'other' and tagged.info['extra'] == 3
    assert polynomial.info == {'method': 'test'}
    later = polynomial.shifted(2.25)
    assert later.start_time == polynomial.start_time + 2.25
    assert later.end_time == polynomial.end_time + 2.25
    for nu in range(4):
        np.testing.assert_allclose(later(t + 2.25, nu), polynomial(t, nu), rtol=1e-12, atol=1e-12)
    assert polynomial.start_time == 0.5


# -- properties -----------------------------------------------------------------------------------
def test_time_properties(polynomial):
    assert polynomial.start_time == 0.5
    assert polynomial.end_time == 3.0
    assert polynomial.duration == 2.5
    assert polynomial.dof == 3
    assert not polynomial.is_rational
    np.testing.assert_array_equal(polynomial.breakpoints, [0.5, 1.0, 1.7, 3.0])
    assert isinstance(polynomial.start_time, float) and isinstance(polynomial.dof, int)


def test_rational_trajectory_knows_it(rational):
    assert rational.is_rational and rational.dof == 3


def test_coefficients_are_the_read_only_ppoly_layout(rng, polynomial, rational):
    assert polynomial.coefficients.shape == (6, 3, 3)
    t = np.linspace(0.5, 3.0, 41)
    np.testing.assert_allclose(
        PPoly(polynomial.coefficients, polynomial.breakpoints)(t), polynomial(t), rtol=1e-14
    )
    # A rational trajectory carries its weight last.
    assert rational.coefficients.shape == (6, 3, 4)
    homogeneous = PPoly(rational.coefficients, rational.breakpoints)(t)
    np.testing.assert_allclose(homogeneous[:, :3] / homogeneous[:, 3:], rational(t), rtol=1e-13)
    with pytest.raises(ValueError, match='read-only'):
        polynomial.coefficients[0, 0, 0] = 1.0


def test_scalar_valued_ppoly_has_one_joint(rng):
    trajectory = Trajectory.from_ppoly(PPoly(rng.normal(size=(4, 2)), [0.0, 1.0, 2.0]))
    assert trajectory.dof == 1
    assert trajectory(0.5).shape == (1,)


def test_zero_length_pieces_are_dropped():
    c = np.arange(12.0).reshape(2, 3, 2)
    trajectory = Trajectory.from_ppoly(PPoly.construct_fast(c, np.array([0.0, 1.0, 1.0, 2.0])))
    np.testing.assert_array_equal(trajectory.breakpoints, [0.0, 1.0, 2.0])
    # the kept pieces are the first and the last: c[:, 0] on [0, 1], c[:, 2] on [1, 2]
    np.testing.assert_allclose(trajectory(0.5), c[0, 0] * 0.5 + c[1, 0])
    np.testing.assert_allclose(trajectory(1.5), c[0, 2] * 0.5 + c[1, 2])


# -- evaluation -----------------------------------------------------------------------------------
@pytest.mark.parametrize('nu', [0, 1, 2, 3])
def test_call_shapes(rational, nu):
    assert rational(1.2, nu).shape == (3,)
    assert rational(np.float64(1.2), nu).shape == (3,)
    assert rational([1.2], nu).shape == (1, 3)
    grid = np.linspace(0.0, 3.5, 12).reshape(3, 4)
    values = rational(grid, nu)
    assert values.shape == (3, 4, 3)
    np.testing.assert_array_equal(values[1, 2], rational(grid[1, 2], nu))
    assert rational(np.empty((0,)), nu).shape == (0, 3)


@pytest.mark.parametrize('nu', [1, 2, 3])
def test_polynomial_derivatives_are_the_ppoly_derivatives(rng, nu):
    ppoly = random_ppoly(rng, [0.0, 0.4, 1.1, 2.0], dof=4)
    trajectory = Trajectory.from_ppoly(ppoly)
    t = np.linspace(0.0, 2.0, 57)
    np.testing.assert_allclose(trajectory(t, nu), ppoly.derivative(nu)(t), rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize('nu', [1, 2, 3])
@pytest.mark.parametrize('kind', ['polynomial', 'rational'])
def test_derivatives_match_central_differences(request, kind, nu):
    trajectory = request.getfixturevalue(kind)
    h = 1e-5
    t = away_from(np.linspace(0.55, 2.95, 61), trajectory.breakpoints, 3 * h)
    estimate = (trajectory(t + h, nu - 1) - trajectory(t - h, nu - 1)) / (2 * h)
    exact = trajectory(t, nu)
    scale = max(1.0, np.max(np.abs(exact)), np.max(np.abs(trajectory(t, nu - 1))))
    np.testing.assert_allclose(exact, estimate, rtol=0, atol=1e-6 * scale)


def test_rational_values_are_numerator_over_denominator(rng):
    x = [0.0, 0.7, 2.0]
    numerator, denominator = random_ppoly(rng, x, dof=2), positive_denominator(rng, x)
    trajectory = Trajectory.from_ppoly(numerator, denominator)
    t = np.linspace(0.0, 2.0, 31)
    np.testing.assert_allclose(trajectory(t), numerator(t) / denominator(t)[:, None], rtol=1e-13)


@pytest.mark.parametrize('kind', ['polynomial', 'rational'])
def test_outside_the_range_holds_the_end_state(request, kind):
    trajectory = request.getfixturevalue(kind)
    before = np.array([-10.0, 0.0, 0.5 - 1e-9])
    after = np.array([3.0 + 1e-9, 4.0, 1e6])
    np.testing.assert_array_equal(trajectory(before), np.tile(trajectory(0.5), (3, 1)))
    np.testing.assert_array_equal(trajectory(after), np.tile(trajectory(3.0), (3, 1)))
    for nu in (1, 2, 3):
        assert np.all(trajectory(np.concatenate([before, after]), nu) == 0.0)
        # ... while at the ends themselves the derivatives are the motion's own (not zeroed)
        assert np.all(trajectory(np.array([0.5, 3.0]), nu) != 0.0)


@pytest.mark.parametrize('nu', [-1, 4, 1.5, 'v'])
def test_bad_derivative_order(polynomial, nu):
    with pytest.raises(ValueError, match='nu must be one of 0..3'):
        polynomial(1.0, nu)


# -- sampling -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    'start, duration, period',
    [(0.0, 1.0, 0.3), (0.5, 2.5, 0.01), (1.7, 0.3, 0.07), (0.0, 0.05, 0.2), (12.3, 7.77, 0.004)],
)
def test_sample_ends_exactly_at_end_time(rng, start, duration, period):
    trajectory = Trajectory.from_ppoly(random_ppoly(rng, [start, start + duration], dof=2))
    samples = trajectory.sample(period)
    assert samples.times[0] == trajectory.start_time
    assert samples.times[-1] == trajectory.end_time
    steps = np.diff(samples.times)
    np.testing.assert_allclose(steps[:-1], period, rtol=1e-9)
    assert 0 < steps[-1] <= period * (1 + 1e-9)
    assert len(samples.times) == int(np.ceil(duration / period - 1e-9)) + 1


@pytest.mark.parametrize(
    'start, duration, period',
    [(0.0, 2.0, 0.5), (0.0, 1.0, 0.1), (1.7, 0.3, 0.1), (0.0, 3.0, 0.001), (5.0, 1.0, 1.0)],
)
def test_sample_on_an_exact_multiple_has_no_duplicate_end(rng, start, duration, period):
    trajectory = Trajectory.from_ppoly(random_ppoly(rng, [start, start + duration], dof=1))
    times = trajectory.sample(period).times
    assert len(times) == round(duration / period) + 1
    assert times[-1] == trajectory.end_time
    np.testing.assert_allclose(np.diff(times), period, rtol=1e-9)


def test_sample_values_are_the_trajectory(rational):
    samples = rational.sample(0.01)
    assert (
        samples.positions.shape
        == samples.velocities.shape
        == samples.accelerations.shape
        == (len(samples.times), 3)
    )
    for nu, values in enumerate(samples[1:]):
        np.testing.assert_allclose(values, rational(samples.times, nu), rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(rational.sample_times(0.01), samples.times)


@pytest.mark.parametrize('period', [0.0, -0.1, np.nan, np.inf])
def test_sample_rejects_bad_period(polynomial, period):
    with pytest.raises(ValueError, match='period must be a positive number of seconds'):
        polynomial.sample(period)


# -- one-sided limits -----------------------------------------------------------------------------
def test_one_sided_limits_at_a_jump():
    # [0, 1]: q = t + t^3 ; [1, 2]: q = 5 + 2 (t - 1) - (t - 1)^2: both q and its derivatives jump
    # at 1.
    c = np.array([[1.0, 0.0], [0.0, -1.0], [1.0, 2.0], [0.0, 5.0]])[:, :, None]
    trajectory = Trajectory.from_ppoly(PPoly(c, [0.0, 1.0, 2.0]))
    left = [trajectory.one_sided([1.0], nu, 'left')[0, 0] for nu in range(4)]
    right = [trajectory.one_sided([1.0], nu, 'right')[0, 0] for nu in range(4)]
    assert left == pytest.approx([2.0, 4.0, 6.0, 6.0], abs=1e-14)
    assert right == pytest.approx([5.0, 2.0, -2.0, 0.0], abs=1e-14)


def test_on_pieces_gives_each_pieces_own_end_at_a_jump():
    c = np.array([[1.0, 0.0], [0.0, -1.0], [1.0, 2.0], [0.0, 5.0]])[:, :, None]
    trajectory = Trajectory.from_ppoly(PPoly(c, [0.0, 1.0, 2.0]))
    # The end of piece 0 and the start of piece 1 are both at t = 1: q jumps from 2 to 5.
    values = trajectory.on_pieces(np.array([0, 1, 1]), np.array([1.0, 0.0, 0.5]), 0)[:, 0]
    assert values == pytest.approx([2.0, 5.0, 5.75], abs=1e-14)


@pytest.mark.parametrize('kind', ['polynomial', 'rational'])
@pytest.mark.parametrize('nu', [0, 1, 2, 3])
def test_one_sided_limits_agree_with_call_between_breakpoints(request, kind, nu):
    trajectory = request.getfixturevalue(kind)
    t = away_from(np.linspace(0.5, 3.0, 41), trajectory.breakpoints, 1e-9)
    expected = trajectory(t, nu)
    scale = max(1.0, np.max(np.abs(expected)))
    for side in ('left', 'right'):
        np.testing.assert_allclose(
            trajectory.one_sided(t, nu, side), expected, rtol=0, atol=1e-12 * scale
        )


@pytest.mark.parametrize('kind', ['polynomial', 'rational'])
@pytest.mark.parametrize('nu', [0, 1, 2, 3])
def test_one_sided_limits_are_limits(request, kind, nu):
    trajectory = request.getfixturevalue(kind)
    inner = trajectory.breakpoints[1:-1]
    h = 1e-7
    scale = max(1.0, np.max(np.abs(trajectory(np.linspace(0.5, 3.0, 101), nu))))
    np.testing.assert_allclose(
        trajectory.one_sided(inner, nu, 'left'),
        trajectory(inner - h, nu),
        rtol=0,
        atol=1e-4 * scale,
    )
    np.testing.assert_allclose(
        trajectory.one_sided(inner, nu, 'right'),
        trajectory(inner + h, nu),
        rtol=0,
        atol=1e-4 * scale,
    )
    # The pieces are independent random polynomials, so the two limits really differ.
    assert np.all(
        np.abs(trajectory.one_sided(inner, nu, 'left') - trajectory.one_sided(inner, nu, 'right'))
        > 1e-3
    )
    # At the ends the only side there is is used.
    ends = np.array([trajectory.start_time, trajectory.end_time])
    for side in ('left', 'right'):
        np.testing.assert_allclose(
            trajectory.one_sided(ends, nu, side),
            trajectory(ends, nu),
            rtol=1e-12,
            atol=1e-12 * scale,
        )


def test_one_sided_rejects_bad_side(polynomial):
    with pytest.raises(ValueError, match="side must be 'left' or 'right', got 'up'"):
        polynomial.one_sided([1.0], 0, 'up')


# -- factories ------------------------------------------------------------------------------------
def test_concatenate_joins_pieces_and_keeps_their_values(rng):
    first = quintic_segment([0.0, 1.0], [0.5, 0.0], 0.0, [1.0, -1.0], 0.0, [0.2, 0.3], 1.5)
    x = [1.5, 2.0, 3.2]
    middle = Trajectory.from_ppoly(random_ppoly(rng, x, dof=2), positive_denominator(rng, x))
    last = quintic_segment([2.0, 2.0], 0.0, 0.0, [0.0, 0.0], 0.0, 0.0, 0.8).shifted(3.2)
    joined = Trajectory.concatenate([first, middle, last], info={'method': 'joined'})
    assert joined.is_rational and joined.dof == 2 and joined.info['method'] == 'joined'
    np.testing.assert_allclose(joined.breakpoints, [0.0, 1.5, 2.0, 3.2, 4.0])
    for piece in (first, middle, last):
        t = np.linspace(piece.start_time, piece.end_time, 23)[1:-1]
        for nu in range(4):
            expected = piece(t, nu)
            np.testing.assert_allclose(
                joined(t, nu),
                expected,
                rtol=1e-12,
                atol=1e-12 * max(1.0, np.max(np.abs(expected))),
            )


def test_concatenate_polynomial_pieces_stays_polynomial():
    first = quintic_segment(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0)
    joined = Trajectory.concatenate([first, first.shifted(1.0)])
    assert not joined.is_rational
    assert joined.duration == 2.0


def test_concatenate_rejects_no_pieces():
    with pytest.raises(ValueError, match='pieces must hold at least one trajectory'):
        Trajectory.concatenate([])


def test_concatenate_rejects_different_dof():
    one = quintic_segment(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0)
    two = quintic_segment([0.0, 0.0], 0.0, 0.0, [1.0, 1.0], 0.0, 0.0, 1.0).shifted(1.0)
    with pytest.raises(ValueError, match=r'pieces\[0\] has dof 1 but pieces\[1\] has 2'):
        Trajectory.concatenate([one, two])


def test_concatenate_rejects_a_gap():
    one = quintic_segment(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match=r'pieces\[1\] ends at 2.0 but pieces\[2\] starts at 2.5'):
        Trajectory.concatenate([one, one.shifted(1.0), one.shifted(2.5)])


def test_from_ppoly_rejects_non_finite_coefficients(rng):
    ppoly = random_ppoly(rng, [0.0, 1.0], dof=2)
    ppoly.c[2, 0, 1] = np.nan
    with pytest.raises(
        ValueError, match=r'ppoly coefficients must be finite, got nan at index \(2, 0, 1\)'
    ):
        Trajectory.from_ppoly(ppoly)


def test_from_ppoly_rejects_matrix_values(rng):
    with pytest.raises(
        ValueError, match=r'ppoly coefficients must have shape \(k, m, dof\), got \(3, 1, 2, 2\)'
    ):
        Trajectory.from_ppoly(PPoly(rng.normal(size=(3, 1, 2, 2)), [0.0, 1.0]))


def test_from_ppoly_rejects_non_finite_breakpoints(rng):
    with pytest.raises(ValueError, match='ppoly breakpoints must be finite'):
        Trajectory.from_ppoly(
            PPoly.construct_fast(rng.normal(size=(3, 1, 1)), np.array([0.0, np.inf]))
        )


@pytest.mark.parametrize('x', [[2.0, 1.0, 0.0], [0.0, 2.0, 1.0], [1.0, 1.0]])
def test_from_ppoly_rejects_bad_breakpoints(rng, x):
    ppoly = PPoly.construct_fast(rng.normal(size=(3, len(x) - 1, 1)), np.array(x))
    with pytest.raises(
        ValueError, match='ppoly breakpoints must be non-decreasing over a positive span'
    ):
        Trajectory.from_ppoly(ppoly)


def test_from_ppoly_rejects_denominator_of_wrong_shape(rng):
    x = [0.0, 1.0, 2.0]
    denominator = PPoly(rng.uniform(0.5, 1.0, size=(2, 2, 1)), x)
    with pytest.raises(
        ValueError, match=r'denominator coefficients must have shape \(k, 2\), got \(2, 2, 1\)'
    ):
        Trajectory.from_ppoly(random_ppoly(rng, x, dof=2), denominator)


def test_from_ppoly_rejects_denominator_on_other_breakpoints(rng):
    with pytest.raises(ValueError, match='denominator and numerator must share their breakpoints'):
        Trajectory.from_ppoly(
            random_ppoly(rng, [0.0, 1.0, 2.0], dof=2), positive_denominator(rng, [0.0, 1.5, 2.0])
        )


def test_from_ppoly_rejects_non_finite_denominator(rng):
    x = [0.0, 1.0]
    denominator = positive_denominator(rng, x)
    denominator.c[0, 0] = np.inf
    with pytest.raises(ValueError, match='denominator coefficients must be finite'):
        Trajectory.from_ppoly(random_ppoly(rng, x, dof=2), denominator)


def test_from_spline_matches_the_spline(rng):
    t = np.sort(rng.uniform(0.0, 4.0, 9))
    spline = make_interp_spline(t, rng.normal(size=(9, 3)), k=5)
    trajectory = Trajectory.from_spline(spline, info={'method': 'spline'})
    np.testing.assert_allclose(trajectory.breakpoints, np.unique(spline.t[5:-5]))
    grid = np.linspace(t[0], t[-1], 301)
    for nu in range(4):
        expected = spline(grid, nu)
        np.testing.assert_allclose(
            trajectory(grid, nu), expected, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(expected)))
        )


# -- helpers --------------------------------------------------------------------------------------
def test_spline_to_ppoly_handles_any_value_shape(rng):
    knots = np.concatenate([[0.0] * 4, [0.5, 0.5, 1.2], [2.0] * 4])  # a double interior knot
    spline = make_interp_spline(np.linspace(0, 2, 7), rng.normal(size=(7, 2, 3)), k=3, t=knots)
    ppoly = spline_to_ppoly(spline)
    np.testing.assert_array_equal(ppoly.x, [0.0, 0.5, 1.2, 2.0])
    assert ppoly.c.shape == (4, 3, 2, 3)
    grid = np.linspace(0.0, 2.0, 77)
    for nu in range(4):
        np.testing.assert_allclose(ppoly(grid, nu), spline(grid, nu), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize('nu', [0, 1, 2, 3])
def test_rational_derivatives_recover_a_known_quotient(rng, nu):
    # Choose C and w, form A = C w: the quotient rule must give back C's derivatives exactly.
    curve = [Polynomial(rng.normal(size=5)) for _ in range(2)]
    weight = Polynomial([1.0, 0.3, 0.4])
    t = np.linspace(-0.5, 1.5, 9)
    homogeneous = [
        np.column_stack([(c * weight).deriv(k)(t) for c in curve] + [weight.deriv(k)(t)])
        for k in range(nu + 1)
    ]
    result = rational_derivatives(homogeneous, nu)
    assert len(result) == nu + 1
    for k in range(nu + 1):
        np.testing.assert_allclose(
            result[k],
            np.column_stack([c.deriv(k)(t) for c in curve]),
            rtol=1e-12,
            atol=1e-12 * factorial(k) * 10,
        )


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    order=st.integers(1, 8),
    pieces=st.integers(1, 6),
    period=st.sampled_from([0.001, 0.0123, 0.05, 0.4]),
    rational=st.booleans(),
)
def test_sampling_piece_by_piece_equals_evaluation(seed, order, pieces, period, rational):
    """Dense grids go piece by piece through matrix products; sparse ones through PPoly: the same.

    Breakpoints fall on and between samples; the grid's samples at a breakpoint belong to the
    piece that starts there, as in ``PPoly``.
    """
    rng = np.random.default_rng(seed)
    widths = rng.choice([0.1, 0.25, 0.37, 1.0], pieces)
    breakpoints = np.concatenate([[0.2], 0.2 + np.cumsum(widths)])
    ppoly = random_ppoly(rng, breakpoints, dof=4, order=order)
    trajectory = Trajectory.from_ppoly(
        ppoly, positive_denominator(rng, breakpoints) if rational else None
    )
    samples = trajectory.sample(period)
    for nu, values in enumerate(samples[1:]):
        expected = trajectory(samples.times, nu)
        scale = 1 + np.abs(expected).max()
        np.testing.assert_allclose(values, expected, rtol=0, atol=1e-12 * scale)
