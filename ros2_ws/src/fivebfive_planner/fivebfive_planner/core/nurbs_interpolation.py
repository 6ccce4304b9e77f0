"""Global interpolation of a NURBS curve through data points, for given weights.

The paper's eq. 8-9 in general form: the control points of the curve of degree ``p`` through
``points`` at parameters ``u``, with end and interior derivatives prescribed, from one banded
linear system (Piegl & Tiller section 9.2, eq. 9.8 for the knots). The curve itself is
:class:`~fivebfive_planner.core.nurbs.NurbsCurve`.
"""

from math import comb

import numpy as np
from scipy.linalg.lapack import dgbsv

from .errors import PlanningError
from .nurbs import (
    NurbsCurve,
    _basis_functions,
    _check_positive_weights,
    _checked_degree,
    _local,
    _spans,
)
from .validation import finite_array, strictly_increasing


def make_interp_nurbs(
    u, points, degree=3, weights=None, end_derivatives=None, point_derivatives=None
):
    """The NURBS curve through ``points`` at parameters ``u`` for given weights.

    Global interpolation.

    Parameters
    ----------
    u : array_like, shape (m,)
        Strictly increasing, finite parameters (for a trajectory: times in s), m >= 2.
    points : array_like, shape (m, dim)
        The data points ``Q_k``; the curve satisfies ``C(u_k) = Q_k``.
    degree : int, optional
        Degree ``p`` >= 1 (default 3).
    weights : array_like, shape (n,), optional
        Weights of the ``n = m + 2 r`` control points, > 0; default all ones (a plain B-spline).
    end_derivatives : array_like, shape (2, r, dim), optional
        ``end_derivatives[0, k - 1]`` is ``d^k C / du^k`` at ``u[0]``,
        ``end_derivatives[1, k - 1]`` at ``u[-1]``, for the orders k = 1..r with 1 <= r <= p - 1.
        Default: none (r = 0).
    point_derivatives : (indices, derivatives), optional
        Derivatives prescribed at interior points (P&T section 9.2.4, "derivatives specified"):
        ``indices`` shape (k,), distinct, in 1..m-2; ``derivatives`` shape (k, r, dim), the orders
        1..r at each of them. Needs the end derivatives with the same r = (p - 1) / 2 (odd p), the
        case whose knots are the data parameters. Each such point becomes a knot of multiplicity
        r + 1: the basis stays C^r there, so the curve keeps r continuous derivatives and takes
        the prescribed ones from both sides. Prescribed everywhere, a quintic is the quintic
        Hermite interpolant.

    Returns
    -------
    NurbsCurve
        Clamped, degree ``p``, ``n = m + 2 r + k r`` control points, domain ``[u[0], u[-1]]``.

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, ``u`` not strictly increasing, bad degree, weights <= 0, too
        few points (``n < p + 1``), ``r`` outside 1..p-1, point derivatives at bad indices or
        without matching end derivatives.
    PlanningError
        The collocation system is singular or its solution is not finite.

    Notes
    -----
    **Equations** (the paper's eq. 8-9, for any degree and any weights). ``C(u_k) = Q_k`` is
    ``sum_i N_i(u_k) w_i P_i = w(u_k) Q_k`` and an end derivative of order k is
    ``A^(k) = sum_{i=0..k} binom(k, i) w^(i) C^(k-i)`` (from A4.2), e.g.
    ``sum_i N_i'(u_0) w_i P_i = w(u_0) D_1 + w'(u_0) Q_0``: every row is linear in the control
    points and touches at most p + 1 neighbouring ones. Rows are ordered as in
    ``scipy.interpolate.make_interp_spline`` -- first point, start derivatives of order 1..r,
    interior points, end derivatives of order r..1, last point -- which keeps the matrix banded; it
    is solved with LAPACK's banded gbsv (``scipy.linalg.lapack.dgbsv``, what ``solve_banded``
    calls; partial pivoting). Cost O(m p^2 dim).

    **Knot vector.** Clamped: ``p + 1`` copies of ``u[0]`` and of ``u[-1]``, with ``n - p - 1``
    interior knots:

    - odd p with r = (p - 1) / 2 (cubic with first derivatives, quintic with first and second): the
      interior data parameters ``u[1], ..., u[m - 2]`` -- the classical complete spline, the knots
      ``make_interp_spline(u, points, p, bc_type=...)`` uses for that case;
    - otherwise knot averaging (P&T eq. 9.8) on the parameters padded with r copies of each end
      parameter, ``v = (u_0 [r times], u_0..u_{m-1}, u_{m-1} [r times])``:
      ``knot_{j+p} = (v_j + ... + v_{j+p-1}) / p`` for j = 1..n-p-1 (Schoenberg-Whitney holds, so
      the system is non-singular).
    """
    degree = _checked_degree(degree)
    u = finite_array('u', u, ndim=1)
    points = finite_array('points', points, ndim=2)
    m, dim = points.shape
    if u.shape[0] != m:
        raise ValueError(f"u {u.shape} and points {points.shape} disagree on the number of points")
    if m < 2:
        raise ValueError(f"need at least 2 points, got m={m}")
    if dim < 1:
        raise ValueError(f"points must have at least one coordinate, got shape {points.shape}")
    strictly_increasing('u', u)
    if end_derivatives is None:
        orders = 0
    else:
        end_derivatives = finite_array('end_derivatives', end_derivatives, ndim=3)
        if end_derivatives.shape[0] != 2 or end_derivatives.shape[2] != dim:
            raise ValueError(
                f"end_derivatives must have shape (2, r, {dim}) for points of dim {dim}, "
                f"got {end_derivatives.shape}"
            )
        orders = end_derivatives.shape[1]
        if not 1 <= orders <= degree - 1:
            raise ValueError(
                f"end_derivatives must prescribe r = 1..degree-1 = 1..{degree - 1} orders "
                f"for degree {degree}, got r={orders}"
            )
    indices, interior = _checked_point_derivatives(point_derivatives, m, dim, degree, orders)
    n = m + 2 * orders + indices.size * orders
    if n < degree + 1:
        raise ValueError(
            f"degree {degree} needs at least {degree + 1} control points, "
            f"but m={m} points with r={orders} end derivatives give n={n}"
        )
    if weights is None:
        weights = np.ones(n)
    else:
        weights = finite_array('weights', weights, ndim=1)
        if weights.shape != (n,):
            raise ValueError(
                f"weights must have shape ({n},): one per control point, "
                f"n = m + 2r = {m} + 2*{orders}, got {weights.shape}"
            )
        _check_positive_weights(weights)
        weights = weights.copy()

    knots = _interpolation_knots(u, degree, orders)
    if indices.size:
        knots = np.sort(np.concatenate([knots, np.repeat(u[indices], orders)]))
    spans = _spans(knots, degree, u)
    ends = [0, m - 1]
    basis, derivatives_of_basis = _basis_functions(
        knots, degree, u, spans, orders, ends + indices.tolist()
    )
    end_derivatives_of_basis = derivatives_of_basis[:2]
    local_weights = _local(weights, spans, degree)
    weighted = basis * local_weights  # N_i(u_k) w_i, (m, p + 1)
    weight_values = weighted.sum(axis=1)  # w(u_k)
    # Row layout (as make_interp_spline): first point, start orders 1..r, interior points,
    # end orders r..1, last point. Row i holds the coefficients of P_{first[i]}..P_{first[i]+p}.
    # Interior points with derivatives take r rows after their own.
    extra = np.zeros(m, dtype=np.intp)
    extra[indices] = orders
    point_rows = np.arange(m) + orders + np.concatenate([[0], np.cumsum(extra)[:-1]])
    point_rows[[0, -1]] = 0, n - 1
    coefficients = np.empty((n, degree + 1))
    rhs = np.empty((n, dim))
    first = np.empty(n, dtype=np.intp)
    coefficients[point_rows] = weighted
    rhs[point_rows] = points * weight_values[:, None]
    first[point_rows] = spans - degree
    if orders:
        # A^(k) = sum_{i=0..k} binom(k, i) w^(i) C^(k-i) at both ends, with C^(0) = Q.
        weighted_derivatives = (
            end_derivatives_of_basis * local_weights[ends][:, None, :]
        )  # (2, r, p + 1)
        weight_derivatives = np.empty((2, orders + 1))  # w^(0..r) at both ends
        weight_derivatives[:, 0] = weight_values[ends]
        weight_derivatives[:, 1:] = weighted_derivatives.sum(axis=2)
        states = np.concatenate(
            [points[ends][:, None, :], end_derivatives], axis=1
        )  # (2, r + 1, dim)
        derivative_rhs = np.empty((2, orders, dim))
        for k in range(1, orders + 1):
            derivative_rhs[:, k - 1] = sum(
                comb(k, i) * weight_derivatives[:, i, None] * states[:, k - i]
                for i in range(k + 1)
            )
        start, end = slice(1, orders + 1), slice(n - 1 - orders, n - 1)
        coefficients[start], coefficients[end] = (
            weighted_derivatives[0],
            weighted_derivatives[1, ::-1],
        )
        rhs[start], rhs[end] = derivative_rhs[0], derivative_rhs[1, ::-1]
        first[start], first[end] = first[0], first[n - 1]
    if indices.size:
        weighted_derivatives = derivatives_of_basis[2:] * local_weights[indices][:, None, :]
        weight_derivatives = np.concatenate(
            [weight_values[indices][:, None], weighted_derivatives.sum(axis=2)], axis=1
        )  # (k, r + 1)
        states = np.concatenate([points[indices][:, None, :], interior], axis=1)
        for k in range(1, orders + 1):
            rows = point_rows[indices] + k
            coefficients[rows] = weighted_derivatives[:, k - 1]
            rhs[rows] = sum(
                comb(k, i) * weight_derivatives[:, i, None] * states[:, k - i]
                for i in range(k + 1)
            )
            first[rows] = first[point_rows[indices]]
    control_points = _solve_banded_rows(coefficients, first, rhs)
    return NurbsCurve._construct_fast(degree, knots, control_points, weights)


def _checked_point_derivatives(point_derivatives, m, dim, degree, orders):
    """``(indices, derivatives)`` of :func:`make_interp_nurbs`, checked; empty when None."""
    if point_derivatives is None:
        return np.zeros(0, dtype=np.intp), np.zeros((0, orders, dim))
    try:
        indices, derivatives = point_derivatives
    except (TypeError, ValueError):
        raise ValueError(
            f"point_derivatives must be (indices, derivatives), got {point_derivatives!r}"
        ) from None
    indices = np.asarray(indices)
    if indices.ndim != 1 or (indices.size and not np.issubdtype(indices.dtype, np.integer)):
        raise ValueError(f"point_derivatives indices must be integers, shape (k,), got {indices}")
    indices = indices.astype(np.intp)
    if np.any((indices < 1) | (indices > m - 2)) or np.unique(indices).size != indices.size:
        raise ValueError(
            f"point_derivatives indices must be distinct interior points 1..{m - 2}, "
            f"got {indices.tolist()}"
        )
    if degree % 2 == 0 or orders != (degree - 1) // 2:
        raise ValueError(
            f"point_derivatives need an odd degree and end derivatives of orders "
            f"1..(degree - 1) / 2, got degree {degree} with r={orders}"
        )
    derivatives = finite_array('point_derivatives derivatives', derivatives, ndim=3)
    if derivatives.shape != (indices.size, orders, dim):
        raise ValueError(
            f"point_derivatives derivatives must have shape ({indices.size}, {orders}, {dim}), "
            f"got {derivatives.shape}"
        )
    order = np.argsort(indices)
    return indices[order], derivatives[order]


def _interpolation_knots(u, degree, orders):
    """The clamped knot vector of :func:`make_interp_nurbs` (rule in its Notes)."""
    if degree % 2 == 1 and orders == (degree - 1) // 2:
        interior = u[1:-1]
    else:
        n = len(u) + 2 * orders
        padded = np.concatenate([np.full(orders, u[0]), u, np.full(orders, u[-1])])
        # Windows of p consecutive parameters; a sliding mean, not cumsum differences, keeps full
        # precision for long parameter lists.
        windows = np.lib.stride_tricks.sliding_window_view(padded, degree)[1 : n - degree]
        interior = windows.sum(axis=1) / degree
    return np.concatenate([np.full(degree + 1, u[0]), interior, np.full(degree + 1, u[-1])])


def _solve_banded_rows(coefficients, first, rhs):
    """Solve the square system whose row k is ``coefficients[k]`` at columns ``first[k] + 0..p``.

    Parameters
    ----------
    coefficients : ndarray, shape (n, p + 1)
    first : ndarray of int, shape (n,)
    rhs : ndarray, shape (n, dim)

    Returns
    -------
    ndarray, shape (n, dim)
    """
    n, width = coefficients.shape
    offsets = (first - np.arange(n))[:, None] + np.arange(width)  # column - row of every entry
    # The band is what the non-zeros need: rows at clamped ends (the first point touches P_0 only)
    # and data at knots carry structural zeros, which would otherwise double the bandwidth.
    nonzero_offsets = np.where(coefficients != 0, offsets, 0)
    lower, upper = -int(nonzero_offsets.min()), int(nonzero_offsets.max())
    # LAPACK band storage (A[i, j] at row lower + upper + i - j; the top ``lower`` rows are room
    # for pivoting fill-in), built transposed and padded so the structural zeros outside the band
    # have somewhere to go; then the band is a slice. dgbsv is what scipy.linalg.solve_banded
    # calls, without its per-call argument checking, which outweighs a small band solve.
    pad = int(offsets[:, -1].max()) - upper
    storage = np.zeros((n, pad + lower + upper - int(offsets[:, 0].min()) + 1))
    storage[first[:, None] + np.arange(width), pad + lower + upper - offsets] = coefficients
    banded = storage[:, pad : pad + 2 * lower + upper + 1].T
    _, _, solution, info = dgbsv(lower, upper, banded, rhs, overwrite_ab=True, overwrite_b=True)
    if info != 0:
        reason = (
            f"singular matrix (zero pivot {info})"
            if info > 0
            else f"gbsv argument {-info} invalid"
        )
        raise PlanningError(f"the interpolation system could not be solved: {reason}")
    if not np.all(np.isfinite(solution)):
        raise PlanningError("the interpolation system gave non-finite control points")
    return solution
