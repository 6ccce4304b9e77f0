"""Exact extremes of a trajectory's derivatives (polynomial or rational), cheap far from bounds.

On a piece, the ``nu``-th derivative of a polynomial takes its extremes at the piece's ends or at
real roots of the next derivative. A rational piece ``q = A / w`` has

    q^(k) = N_k / w^(k + 1),   N_0 = A,   N_(k+1) = N_k' w - (k + 1) N_k w',

so its extremes too lie at the ends or at real roots of the polynomial ``N_(nu+1)`` (degree
``p + (nu + 1)(p - 1)`` for pieces of degree p: 21 for the jerk of a quintic NURBS).

Root finding costs an eigenvalue problem per piece and joint (a closed form for degrees 1 and 2:
the accelerations and jerks of quintic pieces), so it runs only where it can change the answer.
In the piece's own variable ``s = (t - x_i) / h_i`` in [0, 1] the Bernstein coefficients of
``N_nu`` bound it (a polynomial lies between its smallest and largest one, and equals the first
and last at the ends), and those of ``w`` bound the denominator from below (they are positive:
convex combinations of positive NURBS weights). A piece is searched only when its bound passes
what is already known: the values at all breakpoints (for peaks), or the bounds asked about (for
:func:`extreme_times`). Several orders asked at once share one pass: their numerators zero-padded
to one degree, one root call for all.

References
----------
.. [1] R. T. Farouki, V. T. Rajan, "On the numerical condition of polynomials in Bernstein form",
       CAGD 4 (1987): the Bernstein hull property.
.. [2] L. Piegl, W. Tiller, *The NURBS Book*, 2nd ed., eq. 4.8 (derivatives of a rational curve).
"""

import math
from functools import lru_cache

import numpy as np

# Roots whose imaginary part is below this (in units of s, the piece's [0, 1] variable) count as
# real: a pair of nearly equal real roots comes out of the eigenvalue solver as a complex pair,
# and evaluating at a spurious candidate can only add a value the trajectory does take.
_IMAGINARY_TOLERANCE = 1e-5
# Leading coefficients this small against the largest one are dropped (the polynomial's degree is
# lower, or the root they add lies far outside [0, 1]).
_NEGLIGIBLE_COEFFICIENT = 1e-13


class _ScaledPieces:
    """Derivatives of several orders of every piece as ``N(s) / (w(s)^(nu+1) h^nu)``, s in [0, 1].

    Attributes
    ----------
    numerator : ndarray, shape (k + 1, o, m, dof)
        ``N_nu`` for each of the o orders in powers of s, lowest first, zero-padded to one length
        (for a polynomial piece: ``d^nu q / ds^nu``).
    slope : ndarray, shape (k' + 1, o, m, dof)
        ``N_(nu+1)``: its real roots in [0, 1] are where the ``nu``-th derivative is stationary.
    weight : ndarray, shape (kw + 1, m) or None
        ``w`` in powers of s, lowest first; None for a polynomial trajectory.
    lengths : ndarray, shape (m,)
        ``h_i`` (s).
    orders : ndarray of int, shape (o,)
        The ``nu`` of each order.

    Notes
    -----
    Zero-padding raises the stated degree of a lower order's numerator: its Bernstein hull at the
    higher degree is the degree-elevated one, which lies within the original hull (still a bound,
    never looser).
    """

    def __init__(self, trajectory, orders):
        self.lengths = np.diff(trajectory.breakpoints)
        self.orders = np.asarray(orders)
        coefficients = np.asarray(trajectory.coefficients)[::-1]  # lowest power first
        # Powers of h: the coefficient of tau^j becomes that of s^j.
        powers = self.lengths ** np.arange(coefficients.shape[0])[:, None]
        scaled = coefficients * powers[..., None]
        if trajectory.is_rational:
            numerator, self.weight = scaled[..., :-1], _trimmed(scaled[..., -1])
        else:
            numerator, self.weight = scaled, None
        chain = [numerator]
        for k in range(int(self.orders.max()) + 1):
            chain.append(self._next(chain[-1], k))
        self.numerator = _stacked([chain[nu] for nu in self.orders])
        self.slope = _stacked([chain[nu + 1] for nu in self.orders])

    def _next(self, numerator, k):
        """``N_(k+1)`` from ``N_k``: the derivative for a polynomial (module notes)."""
        if self.weight is None:
            return _derivative(numerator)
        return _subtract(
            _multiply(_derivative(numerator), self.weight[..., None]),
            (k + 1) * _multiply(numerator, _derivative(self.weight)[..., None]),
        )

    def _scales(self, weight_values=None):
        """``h^nu w^(nu+1)`` per order and piece, shape (o, m), for the weight's values (m,)."""
        scale = self.lengths ** self.orders[:, None]
        if self.weight is None:
            return scale
        return scale * weight_values ** (self.orders[:, None] + 1)

    def bounds(self):
        """Lower and upper bounds of each derivative on every piece, each shape (o, m, dof).

        The Bernstein hull of ``N`` over the smallest (largest) value of ``w^(nu+1) h^nu``: the
        largest denominator for a positive hull, the smallest for a negative one.
        """
        hull = _bernstein(self.numerator)
        top, bottom = hull.max(axis=0), hull.min(axis=0)
        if self.weight is None:
            scale = self._scales()[..., None]
            return bottom / scale, top / scale
        weight_hull = _bernstein(self.weight)
        smallest = self._scales(weight_hull.min(axis=0))[..., None]
        largest = self._scales(weight_hull.max(axis=0))[..., None]
        upper = np.where(top > 0, top / smallest, top / largest)
        lower = np.where(bottom < 0, bottom / smallest, bottom / largest)
        return lower, upper

    def stationary_points(self, orders, pieces, joints):
        """Real roots in [0, 1] of ``slope`` for the listed (order index, piece, joint).

        Returns
        -------
        s, owner : ndarray, shape (r,)
            Each root and the index into the lists it belongs to.
        """
        return _unit_roots(self.slope[:, orders, pieces, joints])


def peak_abs(trajectory, nu, per_piece=False):
    """The exact largest ``|q^(nu)(t)|`` per joint, over the trajectory or per piece.

    Parameters
    ----------
    trajectory : Trajectory
        Polynomial or rational.
    nu : int or sequence of int
        0 for positions, 1 for velocities, ...; several orders at once share the work.
    per_piece : bool
        False: one peak per joint. True: one per piece and joint.

    Returns
    -------
    ndarray, shape (dof,) or (m, dof)
        One-sided values at breakpoints count (acceleration and jerk may jump there). For a
        sequence ``nu``, one such array per order along a new first axis.

    Notes
    -----
    The values at all breakpoints are a lower bound ``L_j`` of joint j's peak; a piece whose
    Bernstein bound stays within ``L_j`` cannot hold a larger value, so only the other pieces are
    searched for the roots of the next derivative (module notes). The result is the largest value
    at a candidate, so it never exceeds the truth; a missed root would be the only way below it.
    """
    orders = np.atleast_1d(nu)
    pieces = _ScaledPieces(trajectory, orders)
    ends = _larger_end(trajectory, orders)
    lower, upper = pieces.bounds()
    reach = np.maximum(-lower, upper)
    peaks = ends if per_piece else ends.max(axis=1)
    order, piece, joint = np.nonzero(reach > (peaks if per_piece else peaks[:, None]))
    if order.size:
        s, owner = pieces.stationary_points(order, piece, joint)
        order, piece, joint = order[owner], piece[owner], joint[owner]
        local = s * pieces.lengths[piece]
        values = np.abs(_values(trajectory, orders, order, piece, joint, local))
        np.maximum.at(peaks, (order, piece, joint) if per_piece else (order, joint), values)
    return peaks if np.ndim(nu) else peaks[0]


def extreme_times(trajectory, nu, lower=None, upper=None):
    """Times at which the ``nu``-th derivative of a trajectory may take its extremes.

    Parameters
    ----------
    trajectory : Trajectory
        Polynomial or rational.
    nu : int or sequence of int
        0 for positions, 1 for velocities, ...; several orders at once share the work.
    lower, upper : ndarray, shape (dof,), optional
        Bounds of interest: roots are sought only on pieces whose bound (module notes) leaves
        ``[lower, upper]``. Default: every piece (the exact extremes everywhere). Shape
        (len(nu), dof) for a sequence ``nu``: one row per order.

    Returns
    -------
    ndarray, shape (k,)
        The breakpoints and the real roots of the ``nu + 1``-th derivative on the searched pieces
        (s), sorted. Evaluating the ``nu``-th derivative there (and one-sided at the breakpoints)
        gives its exact extremes within ``[lower, upper]``'s tests. For a sequence ``nu``, a list
        of such arrays, one per order.
    """
    orders = np.atleast_1d(nu)
    pieces = _ScaledPieces(trajectory, orders)
    if lower is None or upper is None:
        searched = np.ones(pieces.numerator.shape[1:], dtype=bool)
    else:
        low, high = pieces.bounds()
        shape = (orders.size, 1, -1)  # per order, broadcast over pieces
        searched = (high > np.reshape(upper, shape)) | (low < np.reshape(lower, shape))
    x = np.asarray(trajectory.breakpoints)
    order, piece, joint = np.nonzero(searched)
    times = [x] * orders.size
    if order.size:
        s, owner = pieces.stationary_points(order, piece, joint)
        order, piece = order[owner], piece[owner]
        found = x[piece] + s * pieces.lengths[piece]
        for k in np.unique(order):
            times[k] = np.unique(np.concatenate([x, found[order == k]]))
    return times if np.ndim(nu) else times[0]


# Values by the trajectory's own evaluation: the numerator chain cancels (a rational piece's jerk
# came out 2e-9 low in relative terms), so it only bounds and locates, never gives a value.
def _larger_end(trajectory, orders):
    """The larger ``|q^(nu)|`` of each piece's two ends: shape (o, m, dof)."""
    lengths = np.diff(trajectory.breakpoints)
    index = np.arange(lengths.size)
    return np.stack(
        [
            np.maximum(
                np.abs(trajectory.on_pieces(index, np.zeros_like(lengths), nu)),
                np.abs(trajectory.on_pieces(index, lengths, nu)),
            )
            for nu in orders
        ]
    )


def _values(trajectory, orders, order, piece, joint, local):
    """``q^(orders[order[i]])`` of joint ``joint[i]`` on piece ``piece[i]`` at ``local[i]`` (s)."""
    values = np.empty(piece.shape)
    for k, nu in enumerate(orders):
        mine = np.flatnonzero(order == k)
        if mine.size:
            on_piece = trajectory.on_pieces(piece[mine], local[mine], nu)
            values[mine] = on_piece[np.arange(mine.size), joint[mine]]
    return values


# -- polynomials in the power basis, lowest power first, along axis 0 ---------------------------
def _derivative(c):
    if c.shape[0] == 1:
        return np.zeros_like(c)
    return c[1:] * np.arange(1, c.shape[0]).reshape((-1,) + (1,) * (c.ndim - 1))


def _multiply(a, b):
    """Product of polynomials with broadcasting trailing axes."""
    shape = (a.shape[0] + b.shape[0] - 1,) + np.broadcast_shapes(a.shape[1:], b.shape[1:])
    product = np.zeros(shape)
    for j in range(b.shape[0]):
        product[j : j + a.shape[0]] += a * b[j]
    return product


def _subtract(a, b):
    size = max(a.shape[0], b.shape[0])
    result = np.zeros((size,) + np.broadcast_shapes(a.shape[1:], b.shape[1:]))
    result[: a.shape[0]] += a
    result[: b.shape[0]] -= b
    return result


def _stacked(polynomials):
    """Polynomials of several lengths (each (k_i + 1, ...)) zero-padded and stacked on axis 1."""
    rows = max(c.shape[0] for c in polynomials)
    stack = np.zeros((rows, len(polynomials)) + polynomials[0].shape[1:])
    for k, c in enumerate(polynomials):
        stack[: c.shape[0], k] = c
    return stack


def _bernstein(c):
    """Bernstein coefficients on [0, 1] of the polynomials ``c`` (power basis along axis 0)."""
    flat = c.reshape(c.shape[0], -1)
    return (_bernstein_matrix(c.shape[0] - 1) @ flat).reshape(c.shape)


def _trimmed(c):
    """Drop leading (highest-power) rows that are exactly zero everywhere, keeping one row."""
    nonzero = np.flatnonzero(np.any(c != 0, axis=tuple(range(1, c.ndim))))
    return c[: (nonzero[-1] + 1 if nonzero.size else 1)]


def _unit_roots(c):
    """Real roots in [0, 1] of each column of ``c`` (k + 1, K), with their column index.

    Lines and parabolas are solved in closed form (the parts of velocities, accelerations and jerks
    of quintic pieces whose extremes are sought); higher degrees by the eigenvalues of their
    companion matrices, all columns of one degree in one batched call.
    """
    scale = np.abs(c).max(axis=0)
    normalised = c / np.where(scale > 0, scale, 1.0)
    significant = np.abs(normalised) > _NEGLIGIBLE_COEFFICIENT
    significant[0] = True  # a column with nothing above its constant term has degree 0
    degrees = c.shape[0] - 1 - np.argmax(significant[::-1], axis=0)
    roots, owners = [], []
    for degree in range(max(int(degrees.min()), 1), int(degrees.max()) + 1):
        columns = np.flatnonzero(degrees == degree)
        if columns.size == 0:
            continue
        solve = _ROOT_SOLVERS.get(degree, _eigenvalue_roots)
        found, which = solve(normalised[: degree + 1, columns])
        keep = (found >= -_IMAGINARY_TOLERANCE) & (found <= 1 + _IMAGINARY_TOLERANCE)
        roots.append(np.clip(found[keep], 0.0, 1.0))
        owners.append(columns[which[keep]])
    if not roots:
        return np.zeros(0), np.zeros(0, dtype=np.intp)
    return np.concatenate(roots), np.concatenate(owners)


def _linear_roots(c):
    """The root of each column of ``c`` (2, K) (its leading coefficient non-zero)."""
    return -c[0] / c[1], np.arange(c.shape[1])


def _quadratic_roots(c):
    """The real roots of each column of ``c`` (3, K), with their column index.

    A complex pair whose imaginary part is within ``_IMAGINARY_TOLERANCE`` counts as its real part
    (a near-double root), as the eigenvalue solver's output would. Real roots by the cancellation-
    free form ``q = -(b + sign(b) sqrt(D)) / 2``: ``q / a`` and ``c / q``.
    """
    constant, linear, leading = c
    discriminant = linear * linear - 4.0 * leading * constant
    real = discriminant >= 0
    # sqrt(-D) / (2 |a|) is the imaginary part of a complex pair.
    near_double = ~real & (-discriminant <= (2.0 * _IMAGINARY_TOLERANCE * leading) ** 2)
    root = np.sqrt(np.where(real, discriminant, 0.0))
    q = -0.5 * (linear + np.copysign(root, linear))
    first = np.where(real, q / leading, -linear / (2.0 * leading))
    # q = 0 only for b = D = 0, hence a zero constant term: a double root at 0, as ``first``.
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        second = np.where(q != 0, constant / q, first)
    twice = np.flatnonzero(real)
    once = np.flatnonzero(real | near_double)
    return np.concatenate([first[once], second[twice]]), np.concatenate([once, twice])


def _eigenvalue_roots(c):
    """The real roots of each column of ``c`` (degree + 1, K) by companion eigenvalues."""
    degree, count = c.shape[0] - 1, c.shape[1]
    companion = np.zeros((count, degree, degree))
    companion[:, np.arange(1, degree), np.arange(degree - 1)] = 1.0
    companion[:, :, -1] = -(c[:degree] / c[degree]).T
    eigenvalues = np.linalg.eigvals(companion)  # (K, degree)
    which, index = np.nonzero(np.abs(eigenvalues.imag) <= _IMAGINARY_TOLERANCE)
    return eigenvalues.real[which, index], which


_ROOT_SOLVERS = {1: _linear_roots, 2: _quadratic_roots}


@lru_cache(maxsize=None)
def _bernstein_matrix(degree):
    """``B[i, j] = C(i, j) / C(degree, j)``: Bernstein coefficients from power ones on [0, 1].

    Row i is the i-th Bernstein coefficient, column j the power ``s^j``.
    """
    matrix = np.array(
        [
            [math.comb(i, j) / math.comb(degree, j) if j <= i else 0.0 for j in range(degree + 1)]
            for i in range(degree + 1)
        ]
    )
    matrix.setflags(write=False)
    return matrix
