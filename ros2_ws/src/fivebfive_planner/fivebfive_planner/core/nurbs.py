"""NURBS curves.

Exact rational derivatives and the paper's weight factor; the global interpolation through
data points is :mod:`.nurbs_interpolation`.

A NURBS curve of degree ``p`` with knots ``t``, control points ``P_i`` and weights ``w_i`` is

    C(u) = A(u) / w(u),   A(u) = sum_i N_{i,p}(u) w_i P_i,   w(u) = sum_i N_{i,p}(u) w_i,

the perspective image of the polynomial B-spline ``(A, w)`` in homogeneous coordinates (the paper's
eq. 1-4). Evaluation uses that B-spline (``scipy.interpolate.BSpline``, compiled) and Piegl &
Tiller's algorithm A4.2 for the derivatives of the quotient.

References
----------
.. [1] The 5-B-5 paper, ``shared/seed``: eq. 1-4 (NURBS), eq. 5-7 and Fig. 1 (weight factor),
       eq. 8-9 (interpolation through the data points).
.. [2] L. Piegl, W. Tiller, *The NURBS Book*, 2nd ed., Springer 1997: A2.2/A2.3 (basis functions
       and their derivatives), A4.2 (rational derivatives), section 4.5 (modification of weights),
       section 9.2 and eq. 9.8 (global interpolation, knot averaging).
"""

from functools import lru_cache

import numpy as np
from scipy.interpolate import BSpline

from .trajectory import MAX_DERIVATIVE, Trajectory, rational_derivatives, spline_to_ppoly
from .validation import finite_array

__all__ = ['NurbsCurve']


class NurbsCurve:
    """An immutable NURBS curve ``C(u)`` in ``dim`` dimensions.

    Parameters
    ----------
    degree : int
        Polynomial degree ``p`` >= 1.
    knots : array_like, shape (n + p + 1,)
        Non-decreasing, finite. The curve is defined on ``domain = (knots[p], knots[n])``.
    control_points : array_like, shape (n, dim)
        Finite, ``n >= p + 1``.
    weights : array_like, shape (n,)
        Finite and > 0.

    Notes
    -----
    All arrays are copied and read-only. The knots need not be clamped, but interpolation
    (:func:`make_interp_nurbs`) produces clamped curves, which start at ``P_0`` and end at
    ``P_{n-1}``.
    """

    __slots__ = ('_degree', '_knots', '_control_points', '_weights', '_homogeneous')

    def __init__(self, degree, knots, control_points, weights):
        degree = _checked_degree(degree)
        knots = finite_array('knots', knots, ndim=1)
        steps = np.diff(knots)
        if np.any(steps < 0):
            i = int(np.argmax(steps < 0))
            raise ValueError(
                f"knots must be non-decreasing, got knots[{i}]={knots[i]} "
                f"> knots[{i + 1}]={knots[i + 1]}"
            )
        control_points = finite_array('control_points', control_points, ndim=2)
        n, dim = control_points.shape
        if dim < 1:
            raise ValueError(
                f"control_points must have at least one coordinate, "
                f"got shape {control_points.shape}"
            )
        if n < degree + 1:
            raise ValueError(
                f"degree {degree} needs at least {degree + 1} control points, got n={n}"
            )
        if knots.shape[0] != n + degree + 1:
            raise ValueError(
                f"knots must have n + degree + 1 = {n + degree + 1} entries "
                f"for n={n} control points, got {knots.shape[0]}"
            )
        if not knots[degree] < knots[n]:
            raise ValueError(
                f"knots must give a non-empty domain, got knots[{degree}]={knots[degree]} "
                f"== knots[{n}]={knots[n]}"
            )
        weights = finite_array('weights', weights, ndim=1)
        if weights.shape != (n,):
            raise ValueError(
                f"weights must have shape ({n},) like the control points, got {weights.shape}"
            )
        _check_positive_weights(weights)
        self._set(degree, knots.copy(), control_points.copy(), weights.copy())

    @classmethod
    def _construct_fast(cls, degree, knots, control_points, weights):
        """A curve from already validated arrays it may own (no checks, no copies)."""
        curve = object.__new__(cls)
        curve._set(degree, knots, control_points, weights)
        return curve

    def _set(self, degree, knots, control_points, weights):
        for array in (knots, control_points, weights):
            array.setflags(write=False)
        self._degree = degree
        self._knots = knots
        self._control_points = control_points
        self._weights = weights
        homogeneous = np.empty((len(weights), control_points.shape[1] + 1))
        np.multiply(control_points, weights[:, None], out=homogeneous[:, :-1])
        homogeneous[:, -1] = weights
        self._homogeneous = BSpline.construct_fast(knots, homogeneous, degree, extrapolate=False)

    # -- properties ------------------------------------------------------------------------------
    @property
    def degree(self):
        """int: polynomial degree ``p``."""
        return self._degree

    @property
    def knots(self):
        """ndarray, shape (n + p + 1,): the knot vector, read-only."""
        return self._knots

    @property
    def control_points(self):
        """ndarray, shape (n, dim): the control points ``P_i``, read-only."""
        return self._control_points

    @property
    def weights(self):
        """ndarray, shape (n,): the weights ``w_i`` > 0, read-only."""
        return self._weights

    @property
    def dim(self):
        """int: number of coordinates of a curve point."""
        return self._control_points.shape[1]

    @property
    def domain(self):
        """Tuple of float: ``(knots[p], knots[n])``, the parameter range of the curve."""
        return float(self._knots[self._degree]), float(self._knots[-self._degree - 1])

    # -- evaluation ------------------------------------------------------------------------------
    def __call__(self, u, nu=0):
        """The ``nu``-th derivative ``d^nu C / du^nu``.

        Parameters
        ----------
        u : float or array_like, shape (...)
            Parameters within :attr:`domain` (no extrapolation).
        nu : int, 0..3

        Returns
        -------
        ndarray, shape u.shape + (dim,)
            (dim,) for a scalar ``u``, (len(u), dim) for a 1-D array.

        Notes
        -----
        With ``A^(k)`` and ``w^(k)`` the derivatives of the homogeneous B-spline
        (P&T A4.2, eq. 4.8): ``C^(k) = (A^(k) - sum_{i=1..k} binom(k, i) w^(i) C^(k-i)) / w``. Each
        order multiplies the rounding error of the previous ones by about ``k |w'/w|``: weights
        that change by a large factor over a short knot interval cost accuracy in the higher
        derivatives.
        """
        if (
            isinstance(nu, bool)
            or not isinstance(nu, (int, np.integer))
            or not 0 <= nu <= MAX_DERIVATIVE
        ):
            raise ValueError(f"nu must be one of 0..{MAX_DERIVATIVE}, got {nu!r}")
        u = np.asarray(u, dtype=float)
        flat = u.reshape(-1)
        self._check_in_domain(flat, scalar=u.ndim == 0)
        values = [self._homogeneous(flat, k) for k in range(nu + 1)]
        return rational_derivatives(values, nu)[nu].reshape(u.shape + (self.dim,))

    def to_trajectory(self, info=None):
        """The curve as a :class:`Trajectory` whose time is the parameter ``u`` (s).

        Parameters
        ----------
        info : mapping, optional
            Passed to the trajectory.

        Returns
        -------
        Trajectory
            On ``domain``; breakpoints are the distinct knots within it (repeated knots give no
            zero-length pieces). ``trajectory(u, nu) == curve(u, nu)`` on the domain. Rational
            unless all weights are equal (then the weights cancel and the pieces are polynomials).
        """
        ppoly = spline_to_ppoly(self._homogeneous)
        coefficients = ppoly.c
        if np.all(self._weights == self._weights[0]):
            # Equal weights cancel (the basis functions sum to one): the curve is polynomial, and a
            # polynomial trajectory evaluates faster.
            return Trajectory.assemble(
                coefficients[:, :, :-1] / self._weights[0], ppoly.x, info=info
            )
        return Trajectory.assemble(
            coefficients[:, :, :-1], ppoly.x, coefficients[:, :, -1], info=info
        )

    # -- the weight factor -----------------------------------------------------------------------
    def with_weight(self, j, weight):
        """The same curve with weight ``w_j`` replaced by ``weight``.

        Parameters
        ----------
        j : int
            Control point index, 0 <= j < n.
        weight : float
            New weight, finite and > 0.

        Returns
        -------
        NurbsCurve
        """
        j = self._checked_index(j)
        weight = float(weight)
        if not (np.isfinite(weight) and weight > 0):
            raise ValueError(f"weight must be finite and > 0, got {weight!r}")
        weights = self._weights.copy()
        weights[j] = weight
        return NurbsCurve._construct_fast(self._degree, self._knots, self._control_points, weights)

    def weight_for_displacement(self, u, j, distance):
        """The weight ``w_j`` that moves the point ``C(u)`` by ``distance``.

        The point moves along the line to ``P_j``.

        Parameters
        ----------
        u : float
            Parameter within :attr:`domain` and inside the support of ``N_j``.
        j : int
            Control point index, 0 <= j < n.
        distance : float
            How far ``C(u)`` moves, in the units of the control points: > 0 toward ``P_j``,
            < 0 away from it (toward ``R = C(u; w_j = 0)``).

        Returns
        -------
        float
            The new weight, > 0.

        Raises
        ------
        ValueError
            ``N_j(u) = 0`` (changing ``w_j`` cannot move ``C(u)``); ``C(u)`` coincides with
            ``P_j``; pulling by at least ``|P_j C(u)|`` (the point would pass ``P_j``); pushing by
            at least ``|R C(u)|`` (the weight would have to be <= 0).

        Notes
        -----
        ``C(u; w_j)`` moves on the line through ``R`` and ``P_j``: ``C = (1 - t) R + t P_j`` with
        ``t = R_j(u) = N_j w_j / sum_i N_i w_i`` (paper eq. 5). The cross ratio (eq. 6) fixes the
        new weight; written with ``a = |P_j C(u)|`` and ``d = |distance|`` the paper's eq. 7 is

            pull:  w_new = w_j [1 + d / (t (a - d))]
            push:  w_new = w_j [1 - d / (t (a + d))]

        (from ``w_new / w_j = (a / b) / (a' / b')`` with ``b = |R C(u)| = t a / (1 - t)`` and
        ``a' = a -+ d``, ``b' = b +- d``). P&T section 4.5.2 gives the same rule.
        """
        j = self._checked_index(j)
        distance = float(distance)
        if not np.isfinite(distance):
            raise ValueError(f"distance must be finite, got {distance!r}")
        u = np.asarray(u, dtype=float)
        if u.ndim != 0:
            raise ValueError(f"u must be a scalar parameter, got shape {u.shape}")
        self._check_in_domain(u.reshape(1), scalar=True)
        basis_j, weight_sum = self._basis_function_and_weight(float(u), j)
        if basis_j == 0:
            raise ValueError(
                f"u={float(u)!r} is outside the support "
                f"[{self._knots[j]}, {self._knots[j + self._degree + 1]}] "
                f"of control point j={j}: N_j(u)=0, so w_j cannot move C(u)"
            )
        ratio = basis_j * self._weights[j] / weight_sum
        point = self(float(u))
        offset = float(np.linalg.norm(self._control_points[j] - point))
        scale = max(1.0, float(np.max(np.abs(self._control_points))))
        if offset <= 1e-14 * scale:
            raise ValueError(
                f"C(u={float(u)!r}) coincides with control point j={j}, "
                f"so w_j cannot move it along a line"
            )
        old = float(self._weights[j])
        if distance >= 0:
            if distance >= offset:
                raise ValueError(
                    f"distance={distance!r} pulls C(u) to or past P_{j}, "
                    f"which is only {offset} away"
                )
            new = old * (1 + distance / (ratio * (offset - distance)))
        else:
            new = old * (1 - (-distance) / (ratio * (offset - distance)))
            if not new > 0:
                limit = offset * ratio / (1 - ratio)
                raise ValueError(
                    f"distance={distance!r} pushes C(u) to or past R = C(u; w_{j}=0), "
                    f"which is only {limit} away: the weight would be {new} <= 0"
                )
        if not np.isfinite(new):
            raise ValueError(f"distance={distance!r} needs a weight w_{j} that is not finite")
        return float(new)

    def pulled_toward(self, u, j, distance):
        """``with_weight(j, weight_for_displacement(u, j, distance))``.

        C(u) moved by ``distance``.
        """
        return self.with_weight(j, self.weight_for_displacement(u, j, distance))

    # -- internals -------------------------------------------------------------------------------
    def _check_in_domain(self, flat, scalar):
        start, end = self.domain
        outside = ~((flat >= start) & (flat <= end))  # NaN is outside too
        if np.any(outside):
            i = int(np.argmax(outside))
            where = 'u' if scalar else f'u[{i}]'
            raise ValueError(f"u must lie in the domain [{start}, {end}], got {where}={flat[i]}")

    def _checked_index(self, j):
        n = len(self._weights)
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < n:
            raise ValueError(f"j must be a control point index in 0..{n - 1}, got {j!r}")
        return int(j)

    def _basis_function_and_weight(self, u, j):
        """``N_j(u)`` and ``w(u) = sum_i N_i(u) w_i`` at one parameter."""
        span = _spans(self._knots, self._degree, np.array([u]))
        basis = _basis_functions(self._knots, self._degree, np.array([u]), span)[0][0]
        first = int(span[0]) - self._degree
        weight_sum = float(basis @ self._weights[first : first + self._degree + 1])
        local = j - first
        return (float(basis[local]) if 0 <= local <= self._degree else 0.0), weight_sum

    def __reduce__(self):
        # Rebuilt through the checked constructor, so an unpickled curve is read-only too.
        return NurbsCurve, (self._degree, self._knots, self._control_points, self._weights)

    def __repr__(self):
        start, end = self.domain
        return (
            f"NurbsCurve(degree={self._degree}, n={len(self._weights)}, dim={self.dim}, "
            f"domain=[{start:g}, {end:g}])"
        )


# -- helpers -------------------------------------------------------------------------------------
def _checked_degree(degree):
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or degree < 1:
        raise ValueError(f"degree must be an integer >= 1, got {degree!r}")
    return int(degree)


def _check_positive_weights(weights):
    if np.any(weights <= 0):
        i = int(np.argmax(weights <= 0))
        raise ValueError(f"weights must be > 0, got weights[{i}]={weights[i]}")


def _spans(knots, degree, u):
    """Index s of the non-empty knot interval [t_s, t_{s+1}) holding each u.

    The last one at the end.
    """
    n = len(knots) - degree - 1
    last = np.searchsorted(knots, knots[n], side='left') - 1
    return np.minimum(np.searchsorted(knots, u, side='right') - 1, last)


def _local(values, spans, degree):
    """``values[s - p .. s]`` for each span s: shape (len(spans), p + 1)."""
    return values[spans[:, None] - degree + np.arange(degree + 1)]


def _basis_functions(knots, degree, u, spans, order=0, rows=()):
    """The p + 1 basis functions ``N_{s-p..s, p}`` non-zero at each u.

    Also their derivatives at some of the u.

    Parameters
    ----------
    knots : ndarray, shape (n + p + 1,)
    degree : int
    u : ndarray, shape (m,)
    spans : ndarray of int, shape (m,)
        From :func:`_spans`.
    order : int, optional
        Highest derivative order wanted.
    rows : sequence of int, optional
        Indices into ``u`` where derivatives are wanted (the interpolation needs them at the ends
        only).

    Returns
    -------
    values : ndarray, shape (m, p + 1)
        ``values[k, b] = N_{s_k - p + b}(u_k)``.
    derivatives : ndarray, shape (len(rows), order, p + 1)
        ``derivatives[i, a - 1, b]``: the a-th derivative of ``N_{s - p + b}`` at ``u[rows[i]]``.

    Notes
    -----
    Cox-de Boor (P&T A2.2) vectorised over the points: stage q holds the degree-q functions. The
    a-th derivative of the degree-p functions follows from the degree-(p-a) ones by applying a
    times ``D N_{i,q+1} = (q+1) [N_{i,q} / (t_{i+q+1} - t_i) - N_{i+1,q} / (t_{i+q+2} - t_{i+1})]``
    (P&T eq. 2.9, the recursion A2.3 evaluates). The interval [t_s, t_{s+1}) is not empty, so no
    denominator vanishes.
    """
    p = degree
    m = len(u)
    # Points on the last axis keeps every slice below contiguous.
    offsets, left_ends, right_ends, stage_slices = _stage_indices(p)
    window = knots[spans + offsets]  # t_{s-p+1} .. t_{s+p}, (2p, m)
    above = u - window[:p]  # u - t_{s-p+1..s}
    below = window[p:] - u  # t_{s+1..s+p} - u
    # 1 / (t_{s+a+1} - t_{s-q+a}) for every stage q and a = 0..q at once: one division.
    inverse_lengths = 1.0 / (window[right_ends] - window[left_ends])
    stages = [np.ones((1, m))]
    for q in range(p):
        # Degree q -> q + 1: N_{s-q+a, q} lives on [t_{s-q+a}, t_{s+a+1}], a = 0..q.
        scaled = stages[q] * inverse_lengths[stage_slices[q]]
        raised = np.empty((q + 2, m))
        raised[0] = 0.0
        np.multiply(above[p - 1 - q :], scaled, out=raised[1:])
        raised[:-1] += below[: q + 1] * scaled
        stages.append(raised)
    rows = list(rows)
    derivatives = np.zeros((len(rows), order, p + 1))
    for a in range(1, min(order, p) + 1):
        derivative = stages[p - a][:, rows]
        for q in range(p - a, p):
            scaled = (q + 1) * derivative * inverse_lengths[stage_slices[q], rows]
            derivative = np.zeros((q + 2, len(rows)))
            derivative[1:] = scaled
            derivative[:-1] -= scaled
        derivatives[:, a - 1] = derivative.T
    return stages[p].T, derivatives


@lru_cache(maxsize=None)
def _stage_indices(degree):
    """Offsets of the knot window ``t_{s-p+1} .. t_{s+p}`` from the span, and stage bounds.

    For each Cox-de Boor stage q: the window rows bounding the supports of its functions
    (``t_{s-q+a}``, ``t_{s+a+1}``).
    """
    left, right, slices = [], [], []
    for q in range(degree):
        slices.append(slice(len(left), len(left) + q + 1))
        left.extend(degree - 1 - q + a for a in range(q + 1))  # t_{s-q+a}
        right.extend(degree + a for a in range(q + 1))  # t_{s+a+1}
    offsets = np.arange(-degree + 1, degree + 1)[:, None]
    return offsets, np.array(left, dtype=np.intp), np.array(right, dtype=np.intp), tuple(slices)
