"""NURBS core: evaluation against scipy and finite differences, weight factor, interpolation."""

import pickle

import numpy as np
import pytest
from fivebfive_planner.core.errors import PlanningError
from fivebfive_planner.core.nurbs import NurbsCurve
from fivebfive_planner.core.nurbs_interpolation import make_interp_nurbs
from scipy.interpolate import BSpline, make_interp_spline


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


# -- evaluation -----------------------------------------------------------------------------------
@pytest.mark.parametrize('degree', [1, 2, 3, 4, 5])
@pytest.mark.parametrize('nu', [0, 1, 2, 3])
def test_unit_weights_agree_with_scipy_bspline(rng, degree, nu):
    n = degree + 7
    knots = random_clamped_knots(rng, degree, n)
    knots[degree + 3] = knots[degree + 2]  # one repeated interior knot too
    control_points = rng.normal(size=(n, 2))
    curve = NurbsCurve(degree, knots, control_points, np.ones(n))
    spline = BSpline(knots, control_points, degree)
    u = np.concatenate([np.linspace(0.0, 2.0, 101), knots[degree : n + 1]])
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
    points[0] = 100.0  # the caller's array stays the caller's
    assert curve.control_points[0, 0] != 100.0
    for array in (curve.knots, curve.control_points, curve.weights):
        with pytest.raises(ValueError, match='read-only'):
            array[0] = 1.0
    assert (curve.degree, curve.dim, curve.domain) == (3, 2, (0.0, 2.0))


def test_a_pickled_curve_is_equal_and_still_read_only(rng):
    curve = random_curve(rng, 3)
    copy = pickle.loads(pickle.dumps(curve))
    u = np.linspace(*curve.domain, 11)
    np.testing.assert_array_equal(copy(u, 2), curve(u, 2))
    assert not copy.weights.flags.writeable


@pytest.mark.parametrize('degree', [1, 2, 3, 5])
def test_to_trajectory_equals_the_curve(rng, degree):
    n = degree + 6
    knots = random_clamped_knots(rng, degree, n, start=0.5, end=3.0)
    knots[degree + 2] = knots[degree + 1]  # repeated knot: no zero-length piece
    curve = NurbsCurve(degree, knots, rng.normal(size=(n, 3)), rng.uniform(0.2, 5.0, n))
    trajectory = curve.to_trajectory(info={'method': 'nurbs'})
    assert trajectory.is_rational and trajectory.dof == 3 and trajectory.info['method'] == 'nurbs'
    assert (trajectory.start_time, trajectory.end_time) == curve.domain
    assert np.all(np.diff(trajectory.breakpoints) > 0)
    np.testing.assert_array_equal(trajectory.breakpoints, np.unique(knots))
    u = np.concatenate([np.linspace(0.5, 3.0, 201), knots[degree : n + 1]])
    for nu in range(4):
        expected = curve(u, nu)
        scale = derivative_scale([curve(u, k) for k in range(nu + 1)])
        np.testing.assert_allclose(trajectory(u, nu), expected, rtol=0, atol=1e-10 * scale)


# -- interpolation --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    'degree, orders',
    [(1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (3, 1), (5, 2), (5, 1), (2, 1), (3, 2), (4, 1)],
)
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
        np.testing.assert_allclose(
            curve(u[[0, -1]], k), end_derivatives[:, k - 1], rtol=0, atol=1e-9
        )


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
        np.testing.assert_allclose(
            curve(u[[0, -1]], k), end_derivatives[:, k - 1], rtol=0, atol=1e-9
        )
    weighted = make_interp_nurbs(
        u, points, degree, rng.uniform(0.2, 5.0, m + 2 * orders), end_derivatives
    )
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


# -- the weight factor (paper eq. 5-7, Fig. 1) ----------------------------------------------------
def point_without(curve, u, j):
    """R = C(u; w_j = 0), computed independently of NurbsCurve with scipy."""
    weights = curve.weights.copy()
    weights[j] = 0.0
    numerator = BSpline(curve.knots, curve.control_points * weights[:, None], curve.degree)(u)
    return numerator / BSpline(curve.knots, weights, curve.degree)(u)


def inside_support(curve, j, fraction):
    """A parameter strictly inside the support [t_j, t_{j+p+1}] of N_j."""
    return curve.knots[j] + fraction * (curve.knots[j + curve.degree + 1] - curve.knots[j])


@pytest.mark.parametrize('degree', [2, 3, 5])
@pytest.mark.parametrize('share', [0.3, 0.9, -0.3, -0.9])
def test_weight_change_moves_the_point_by_the_requested_distance(rng, degree, share):
    curve = random_curve(rng, degree, n=10)
    j = 5
    u = inside_support(curve, j, rng.uniform(0.3, 0.7))
    before, target = curve(u), curve.control_points[j]
    to_target = np.linalg.norm(target - before)
    to_r = np.linalg.norm(point_without(curve, u, j) - before)
    # Pull by a share of |P_j P| (< 1: never past P_j), push by a share of |R P| (never past R).
    distance = share * (to_target if share > 0 else to_r)
    moved = curve.pulled_toward(u, j, distance)
    after = moved(u)
    step = after - before
    direction = (target - before) / to_target
    assert abs(np.linalg.norm(step) - abs(distance)) < 1e-10
    assert abs(step @ direction - distance) < 1e-10  # toward P_j when distance > 0
    assert np.linalg.norm(step - (step @ direction) * direction) < 1e-10  # stays on the line R P_j
    changed = np.flatnonzero(moved.weights != curve.weights)
    np.testing.assert_array_equal(changed, [j])
    assert moved.weights[j] == curve.weight_for_displacement(u, j, distance)
    assert (moved.weights[j] > curve.weights[j]) == (distance > 0)


def test_cross_ratio_of_the_weight_factor(rng):
    # Paper eq. 6: w_j = (|P_j M| / |R M|) / (|P_j P| / |R P|), M = C(u; w_j = 1), P = C(u; w_j).
    curve = random_curve(rng, 3, n=8)
    j = 4
    u = inside_support(curve, j, 0.45)
    r = point_without(curve, u, j)
    m = curve.with_weight(j, 1.0)(u)
    p = curve(u)
    target = curve.control_points[j]
    ratio = (np.linalg.norm(target - m) / np.linalg.norm(r - m)) / (
        np.linalg.norm(target - p) / np.linalg.norm(r - p)
    )
    assert ratio == pytest.approx(curve.weights[j], rel=1e-10)


@pytest.mark.parametrize('factor', [2.0, 10.0, 0.5])
def test_a_larger_weight_pulls_the_local_curve_toward_its_control_point(rng, factor):
    # Paper Fig. 1: raising w_j pulls every point of C on (t_j, t_{j+p+1}) toward P_j, lowering it
    # pushes them away; the curve outside that support does not move.
    degree, j = 3, 4
    curve = random_curve(rng, degree, n=9)
    changed = curve.with_weight(j, factor * curve.weights[j])
    start, end = curve.knots[j], curve.knots[j + degree + 1]
    u = np.linspace(*curve.domain, 401)
    inside = (u > start) & (u < end)
    outside = (u < start) | (u > end)
    target = curve.control_points[j]
    distance_before = np.linalg.norm(curve(u[inside]) - target, axis=1)
    distance_after = np.linalg.norm(changed(u[inside]) - target, axis=1)
    if factor > 1:
        assert np.all(distance_after < distance_before)
    else:
        assert np.all(distance_after > distance_before)
    np.testing.assert_allclose(changed(u[outside]), curve(u[outside]), rtol=0, atol=1e-14)


def test_with_weight_leaves_the_original_curve_alone(rng):
    curve = random_curve(rng, 3)
    original = curve.weights.copy()
    changed = curve.with_weight(2, 7.5)
    np.testing.assert_array_equal(curve.weights, original)
    assert changed.weights[2] == 7.5
    assert changed.knots is curve.knots and changed.control_points is curve.control_points


@pytest.fixture
def cubic(rng):
    """A cubic with 8 control points on [0, 2].

    Its knots give control point 6 the support [t_6, 2].
    """
    knots = np.array([0, 0, 0, 0, 0.4, 0.8, 1.2, 1.6, 2, 2, 2, 2.0])
    return NurbsCurve(3, knots, rng.normal(size=(8, 2)), rng.uniform(0.5, 2.0, 8))


def test_weight_for_displacement_outside_the_support_is_rejected(cubic):
    with pytest.raises(ValueError, match=r'outside the support .* j=6: N_j\(u\)=0'):
        cubic.weight_for_displacement(0.3, 6, 0.01)


def test_weight_for_displacement_at_the_control_point_is_rejected(cubic):
    # A clamped curve starts at P_0: no line through C(0) and P_0 to move along.
    with pytest.raises(ValueError, match='coincides with control point j=0'):
        cubic.weight_for_displacement(0.0, 0, 0.01)


def test_pulling_to_or_past_the_control_point_is_rejected(cubic):
    gap = np.linalg.norm(cubic.control_points[3] - cubic(1.0))
    with pytest.raises(ValueError, match='pulls C\\(u\\) to or past P_3'):
        cubic.weight_for_displacement(1.0, 3, gap)


def test_pushing_to_or_past_r_is_rejected(cubic):
    gap = np.linalg.norm(point_without(cubic, 1.0, 3) - cubic(1.0))
    with pytest.raises(ValueError, match='pushes C\\(u\\) to or past R'):
        cubic.weight_for_displacement(1.0, 3, -gap * (1 + 1e-9))


@pytest.mark.parametrize('j', [-1, 8, 2.0, True])
def test_weight_index_must_be_a_control_point(cubic, j):
    with pytest.raises(ValueError, match=r'j must be a control point index in 0\.\.7'):
        cubic.with_weight(j, 1.0)


@pytest.mark.parametrize('weight', [0.0, -1.0, np.inf, np.nan])
def test_new_weight_must_be_positive_and_finite(cubic, weight):
    with pytest.raises(ValueError, match='weight must be finite and > 0'):
        cubic.with_weight(3, weight)


def test_displacement_distance_must_be_finite(cubic):
    with pytest.raises(ValueError, match='distance must be finite'):
        cubic.weight_for_displacement(1.0, 3, np.nan)


def test_displacement_parameter_must_be_a_scalar_in_the_domain(cubic):
    with pytest.raises(ValueError, match='u must be a scalar'):
        cubic.weight_for_displacement([1.0], 3, 0.01)
    with pytest.raises(ValueError, match=r'u must lie in the domain \[0.0, 2.0\], got u=2.5'):
        cubic.weight_for_displacement(2.5, 3, 0.01)


# -- bad input ------------------------------------------------------------------------------------
GOOD_CURVE = dict(
    degree=2,
    knots=[0, 0, 0, 1, 2, 2, 2.0],
    control_points=[[0, 0], [1, 2], [2, 0], [3, 1]],
    weights=[1, 2, 1, 1.0],
)

CURVE_RULES = [
    (dict(degree=0), 'degree must be an integer >= 1, got 0'),
    (dict(degree=2.0), 'degree must be an integer >= 1, got 2.0'),
    (dict(degree=True), 'degree must be an integer >= 1, got True'),
    (
        dict(knots=[[0, 0, 0, 1, 2, 2, 2.0]]),
        r'knots must have 1 dimension\(s\), got shape \(1, 7\)',
    ),
    (dict(knots=[0, 0, 0, np.nan, 2, 2, 2]), 'knots must be finite, got nan at index \\(3,\\)'),
    (
        dict(knots=[0, 0, 0, 1.5, 1, 2, 2]),
        r'knots must be non-decreasing, got knots\[3\]=1.5 > knots\[4\]=1',
    ),
    (
        dict(knots=[0, 0, 0, 1, 2, 2]),
        'knots must have n \\+ degree \\+ 1 = 7 entries for n=4 control points, got 6',
    ),
    (
        dict(knots=[0, 0, 0, 0, 0, 0, 0]),
        r'knots must give a non-empty domain, got knots\[2\]=0.0 == knots\[4\]=0.0',
    ),
    (
        dict(control_points=[0, 1, 2, 3.0]),
        r'control_points must have 2 dimension\(s\), got shape \(4,\)',
    ),
    (
        dict(control_points=[[0, 0], [1, np.inf], [2, 0], [3, 1]]),
        r'control_points must be finite, got inf at index \(1, 1\)',
    ),
    (
        dict(control_points=np.zeros((4, 0))),
        r'control_points must have at least one coordinate, got shape \(4, 0\)',
    ),
    (
        dict(
            knots=[0, 0, 0, 2, 2, 2.0],
            control_points=[[0, 0], [1, 2], [2, 0]],
            weights=[1, 1, 1.0],
            degree=3,
        ),
        'degree 3 needs at least 4 control points, got n=3',
    ),
    (
        dict(weights=[1, 2, 1.0]),
        r'weights must have shape \(4,\) like the control points, got \(3,\)',
    ),
    (dict(weights=[1, np.nan, 1, 1]), r'weights must be finite, got nan at index \(1,\)'),
    (dict(weights=[1, 2, 0, 1.0]), r'weights must be > 0, got weights\[2\]=0.0'),
]


@pytest.mark.parametrize('change, message', CURVE_RULES, ids=[m[:30] for _, m in CURVE_RULES])
def test_curve_rejects_bad_input(change, message):
    NurbsCurve(**GOOD_CURVE)  # the base case is valid
    with pytest.raises(ValueError, match=message):
        NurbsCurve(**{**GOOD_CURVE, **change})


@pytest.mark.parametrize('nu', [-1, 4, 1.0, True])
def test_curve_derivative_order_must_be_0_to_3(nu):
    with pytest.raises(ValueError, match='nu must be one of 0..3'):
        NurbsCurve(**GOOD_CURVE)(1.0, nu)


@pytest.mark.parametrize(
    'u, message',
    [
        (2.0 + 1e-12, r'u must lie in the domain \[0.0, 2.0\], got u=2.000000000001'),
        ([0.5, -0.1, 3.0], r'got u\[1\]=-0.1'),
        ([0.5, np.nan], r'got u\[1\]=nan'),
    ],
)
def test_curve_rejects_parameters_outside_its_domain(u, message):
    with pytest.raises(ValueError, match=message):
        NurbsCurve(**GOOD_CURVE)(u)


GOOD_INTERPOLATION = dict(
    u=[0, 1, 2.5, 3, 4.0],
    points=[[0, 0], [1, 2], [2, 0], [3, 1], [4, 4]],
    degree=3,
    weights=None,
    end_derivatives=None,
)

INTERPOLATION_RULES = [
    (dict(degree=-3), 'degree must be an integer >= 1, got -3'),
    (dict(u=[[0, 1, 2.5, 3, 4.0]]), r'u must have 1 dimension\(s\), got shape \(1, 5\)'),
    (dict(u=[0, 1, np.inf, 3, 4]), r'u must be finite, got inf at index \(2,\)'),
    (dict(u=[0, 1, 2.5, 2.5, 4]), r'u must be strictly increasing, got u\[2\]=2.5 and u\[3\]=2.5'),
    (dict(points=[0, 1, 2, 3, 4.0]), r'points must have 2 dimension\(s\), got shape \(5,\)'),
    (
        dict(points=[[0, 0], [1, 2], [2, np.nan], [3, 1], [4, 4]]),
        r'points must be finite, got nan at index \(2, 1\)',
    ),
    (
        dict(points=np.zeros((5, 0))),
        r'points must have at least one coordinate, got shape \(5, 0\)',
    ),
    (dict(u=[0, 1, 2.5, 3]), r'u \(4,\) and points \(5, 2\) disagree on the number of points'),
    (dict(u=[0.0], points=[[1, 1.0]]), 'need at least 2 points, got m=1'),
    (
        dict(u=[0, 1, 2.0], points=[[0, 0], [1, 2], [2, 0]]),
        'degree 3 needs at least 4 control points, '
        'but m=3 points with r=0 end derivatives give n=3',
    ),
    (
        dict(weights=[1, 1, 1, 1.0]),
        r'weights must have shape \(5,\): one per control point, '
        r'n = m \+ 2r = 5 \+ 2\*0, got \(4,\)',
    ),
    (dict(weights=[1, 1, -1, 1, 1.0]), r'weights must be > 0, got weights\[2\]=-1.0'),
    (dict(weights=[1, 1, np.nan, 1, 1.0]), r'weights must be finite, got nan at index \(2,\)'),
    (
        dict(end_derivatives=np.zeros((2, 2))),
        r'end_derivatives must have 3 dimension\(s\), got shape \(2, 2\)',
    ),
    (
        dict(end_derivatives=[[[0, np.nan]], [[0, 0]]]),
        r'end_derivatives must be finite, got nan at index \(0, 0, 1\)',
    ),
    (
        dict(end_derivatives=np.zeros((1, 1, 2))),
        r'end_derivatives must have shape \(2, r, 2\) for points of dim 2, got \(1, 1, 2\)',
    ),
    (
        dict(end_derivatives=np.zeros((2, 1, 3))),
        r'end_derivatives must have shape \(2, r, 2\) for points of dim 2, got \(2, 1, 3\)',
    ),
    (
        dict(end_derivatives=np.zeros((2, 3, 2))),
        r'end_derivatives must prescribe r = 1..degree-1 = 1..2 orders for degree 3, got r=3',
    ),
    (
        dict(end_derivatives=np.zeros((2, 0, 2))),
        r'end_derivatives must prescribe r = 1..degree-1 = 1..2 orders for degree 3, got r=0',
    ),
]


@pytest.mark.parametrize(
    'change, message', INTERPOLATION_RULES, ids=[m[:30] for _, m in INTERPOLATION_RULES]
)
def test_interpolation_rejects_bad_input(change, message):
    make_interp_nurbs(**GOOD_INTERPOLATION)  # the base case is valid
    with pytest.raises(ValueError, match=message):
        make_interp_nurbs(**{**GOOD_INTERPOLATION, **change})


@pytest.mark.filterwarnings('ignore:overflow encountered')
def test_interpolation_overflow_is_a_planning_error():
    # Valid input whose right-hand side Q_k w(u_k) overflows to inf.
    points = np.full((5, 2), 1e308)
    with pytest.raises(PlanningError, match='non-finite control points'):
        make_interp_nurbs([0, 1, 2, 3, 4.0], points, 3, weights=np.full(5, 4.0))


def test_singular_collocation_system_is_a_planning_error():
    # Two equal rows: what a violated Schoenberg-Whitney condition would produce.
    from fivebfive_planner.core.nurbs_interpolation import _solve_banded_rows

    coefficients = np.array([[1.0, 0.0], [0.5, 0.5], [0.5, 0.5]])
    with pytest.raises(PlanningError, match='singular matrix'):
        _solve_banded_rows(coefficients, np.array([0, 0, 0]), np.ones((3, 1)))
