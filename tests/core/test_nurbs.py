"""NURBS core: evaluation against scipy and finite differences, the weight factor, interpolation."""
import numpy as np
import pytest
from scipy.interpolate import BSpline, make_interp_spline

from fivebfive_planner.core.errors import PlanningError
from fivebfive_planner.core.nurbs import NurbsCurve, make_interp_nurbs


def random_clamped_knots(rng, degree, n, start=0.0, end=2.0):
    """A clamped knot vector for n control points with random interior knots in (start, end)."""
    interior = np.sort(rng.uniform(start, end, n - degree - 1))
    return np.concatenate([np.full(degree + 1, start), interior, np.full(degree + 1, end)])


def random_curve(rng, degree, n=9, dim=3, weight_range=(0.2, 5.0)):
    knots = random_clamped_knots(rng, degree, n)
    return NurbsCurve(degree, knots, rng.normal(size=(n, dim)), rng.uniform(*weight_range, n))


def derivative_scale(values):
    """A magnitude for relative comparisons of several derivative orders at once."""
    return max(1.0, max(float(np.max(np.abs(v))) for v in values))


# -- evaluation ------------------------------------------------------------------------------------
@pytest.mark.parametrize('degree', [1, 2, 3, 4, 5])
@pytest.mark.parametrize('nu', [0, 1, 2, 3])
def test_unit_weights_agree_with_scipy_bspline(rng, degree, nu):
    n = degree + 7
    knots = random_clamped_knots(rng, degree, n)
    knots[degree + 3] = knots[degree + 2]             # one repeated interior knot too
    control_points = rng.normal(size=(n, 2))
    curve = NurbsCurve(degree, knots, control_points, np.ones(n))
    spline = BSpline(knots, control_points, degree)
    u = np.concatenate([np.linspace(0.0, 2.0, 101), knots[degree:n + 1]])
    expected = spline(u, nu)
    scale = derivative_scale([spline(u, k) for k in range(nu + 1)])
    np.testing.assert_allclose(curve(u, nu), expected, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize('degree', [2, 3, 5])
@pytest.mark.parametrize('nu', [1, 2, 3])
def test_rational_derivatives_match_central_differences(rng, degree, nu):
    curve = random_curve(rng, degree)
    u = np.linspace(0.05, 1.95, 40)
    # Central difference of the (nu-1)-th derivative, step h: error O(h^2) away from knots.
    h = 1e-6
    u = u[np.min(np.abs(u[:, None] - curve.knots[None, :]), axis=1) > 10 * h]
    estimate = (curve(u + h, nu - 1) - curve(u - h, nu - 1)) / (2 * h)
    scale = derivative_scale([curve(u, nu)])
    np.testing.assert_allclose(curve(u, nu), estimate, rtol=0, atol=1e-5 * scale)


def test_scalar_and_array_shapes(rng):
    curve = random_curve(rng, 3, dim=4)
    assert curve(0.3).shape == (4,)
    assert curve(0.3, 2).shape == (4,)
    assert curve([0.3]).shape == (1, 4)
    assert curve(np.linspace(0, 2, 7)).shape == (7, 4)
    assert curve(np.full((2, 3), 0.5), 1).shape == (2, 3, 4)
    np.testing.assert_array_equal(curve(0.3, 1), curve(np.array([0.3]), 1)[0])


def test_clamped_curve_starts_and_ends_at_its_end_control_points(rng):
    curve = random_curve(rng, 3)
    np.testing.assert_allclose(curve(0.0), curve.control_points[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(curve(2.0), curve.control_points[-1], rtol=0, atol=1e-14)


def test_properties_are_read_only_copies(rng):
    knots = random_clamped_knots(rng, 3, 6)
    points = rng.normal(size=(6, 2))
    weights = np.ones(6)
    curve = NurbsCurve(3, knots, points, weights)
    points[0] = 100.0                                  # the caller's array stays the caller's
    assert curve.control_points[0, 0] != 100.0
    for array in (curve.knots, curve.control_points, curve.weights):
        with pytest.raises(ValueError, match='read-only'):
            array[0] = 1.0
    assert (curve.degree, curve.dim, curve.domain) == (3, 2, (0.0, 2.0))


@pytest.mark.parametrize('degree', [1, 2, 3, 5])
def test_to_trajectory_equals_the_curve(rng, degree):
    n = degree + 6
    knots = random_clamped_knots(rng, degree, n, start=0.5, end=3.0)
    knots[degree + 2] = knots[degree + 1]              # repeated knot: no zero-length piece
    curve = NurbsCurve(degree, knots, rng.normal(size=(n, 3)), rng.uniform(0.2, 5.0, n))
    trajectory = curve.to_trajectory(info={'method': 'nurbs'})
    assert trajectory.is_rational and trajectory.dof == 3 and trajectory.info['method'] == 'nurbs'
    assert (trajectory.start_time, trajectory.end_time) == curve.domain
    assert np.all(np.diff(trajectory.breakpoints) > 0)
    np.testing.assert_array_equal(trajectory.breakpoints, np.unique(knots))
    u = np.concatenate([np.linspace(0.5, 3.0, 201), knots[degree:n + 1]])
    for nu in range(4):
        expected = curve(u, nu)
        scale = derivative_scale([curve(u, k) for k in range(nu + 1)])
        np.testing.assert_allclose(trajectory(u, nu), expected, rtol=0, atol=1e-10 * scale)


# -- interpolation ---------------------------------------------------------------------------------
@pytest.mark.parametrize('degree, orders', [(1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (3, 1), (5, 2), (5, 1),
                                            (2, 1), (3, 2), (4, 1)])
def test_interpolation_passes_through_points_and_end_derivatives(rng, degree, orders):
    m, dim = 9, 3
    u = np.cumsum(rng.uniform(0.2, 1.5, m))
    points = rng.normal(size=(m, dim))
    end_derivatives = rng.normal(size=(2, orders, dim)) if orders else None
    weights = rng.uniform(0.2, 5.0, m + 2 * orders)
    curve = make_interp_nurbs(u, points, degree, weights, end_derivatives)
    assert curve.degree == degree and len(curve.control_points) == m + 2 * orders
    assert curve.domain == (u[0], u[-1])
    np.testing.assert_array_equal(curve.weights, weights)
    np.testing.assert_allclose(curve(u), points, rtol=0, atol=1e-10)
    for k in range(1, min(orders, 3) + 1):
        np.testing.assert_allclose(curve(u[[0, -1]], k), end_derivatives[:, k - 1], rtol=0, atol=1e-9)


@pytest.mark.parametrize('degree', [2, 3, 4, 5])
def test_interpolation_with_the_most_end_derivatives(rng, degree):
    # r = p - 1 fixes P_0..P_{p-1} from the start state alone, over a short first knot interval.
    # Unit weights: with weights varying strongly over that interval, A4.2 multiplies the error of
    # each derivative order by about k |w'/w| (up to 1e3 here), not a flaw of the interpolation.
    m, dim, orders = 9, 2, degree - 1
    u = np.cumsum(rng.uniform(0.2, 1.5, m))
    points = rng.normal(size=(m, dim))
    end_derivatives = rng.normal(size=(2, orders, dim))
    curve = make_interp_nurbs(u, points, degree, end_derivatives=end_derivatives)
    np.testing.assert_allclose(curve(u), points, rtol=0, atol=1e-10)
    for k in range(1, min(orders, 3) + 1):
        np.testing.assert_allclose(curve(u[[0, -1]], k), end_derivatives[:, k - 1], rtol=0, atol=1e-9)
    weighted = make_interp_nurbs(u, points, degree, rng.uniform(0.2, 5.0, m + 2 * orders), end_derivatives)
    np.testing.assert_allclose(weighted(u), points, rtol=0, atol=1e-10)


@pytest.mark.parametrize('degree, orders', [(3, 1), (5, 2)])
def test_unit_weights_equal_scipy_make_interp_spline(rng, degree, orders):
    m, dim = 12, 2
    u = np.cumsum(rng.uniform(0.2, 1.5, m))
    points = rng.normal(size=(m, dim))
    end_derivatives = rng.normal(size=(2, orders, dim))
    bc_type = tuple([(k + 1, end_derivatives[side, k]) for k in range(orders)] for side in (0, 1))
    spline = make_interp_spline(u, points, degree, bc_type=bc_type)
    curve = make_interp_nurbs(u, points, degree, end_derivatives=end_derivatives)
    np.testing.assert_array_equal(curve.knots, spline.t)
    scale = np.max(np.abs(spline.c))
    np.testing.assert_allclose(curve.control_points, spline.c, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize('degree, orders', [(3, 1), (5, 2), (4, 0)])
def test_interpolation_of_many_points_is_banded(rng, degree, orders):
    # A dense 20 000 x 20 000 system would need 3.2 GB; the banded one is a few MB.
    m, dim = 20_000, 2
    u = np.cumsum(rng.uniform(0.01, 0.1, m))
    points = np.column_stack([np.sin(u), np.cos(3 * u)]) + 0.01 * rng.normal(size=(m, dim))
    end_derivatives = rng.normal(size=(2, orders, dim)) if orders else None
    weights = rng.uniform(0.2, 5.0, m + 2 * orders)
    curve = make_interp_nurbs(u, points, degree, weights, end_derivatives)
    np.testing.assert_allclose(curve(u), points, rtol=0, atol=1e-10)
