"""Exact extremes of a trajectory's derivatives (polynomial or rational), cheap far from bounds.

On a piece, the ``nu``-th derivative of a polynomial takes its extremes at the piece's ends or at
real roots of the next derivative. A rational piece ``q = A / w`` has

    q^(k) = N_k / w^(k + 1),   N_0 = A,   N_(k+1) = N_k' w - (k + 1) N_k w',

so its extremes too lie at the ends or at real roots of the polynomial ``N_(nu+1)`` (degree
``p + (nu + 1)(p - 1)`` for pieces of degree p: 21 for the jerk of a quintic NURBS).

Root finding costs an eigenvalue problem per piece and joint, so it runs only where it can change
the answer. In the piece's own variable ``s = (t - x_i) / h_i`` in [0, 1] the Bernstein
coefficients of ``N_nu`` bound it (a polynomial lies between its smallest and largest one, and
equals the first and last at the ends), and those of ``w`` bound the denominator from below (they
are positive: convex combinations of positive NURBS weights). A piece is searched only when its
bound passes what is already known: the values at all breakpoints (for peaks), or the bounds asked
about (for :func:`extreme_times`).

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
    """The ``nu``-th derivative of every piece as ``N(s) / (w(s)^(nu+1) h^nu)``, s in [0, 1].

    Attributes
    ----------
    numerator : ndarray, shape (k + 1, m, dof)
        ``N_nu`` in powers of s, lowest first (for a polynomial piece: ``d^nu q / ds^nu``).
    weight : ndarray, shape (kw + 1, m) or None
        ``w`` in powers of s, lowest first; None for a polynomial trajectory.
    lengths : ndarray, shape (m,)
        ``h_i`` (s).
    nu : int
    """

    def __init__(self, trajectory, nu):
        x = trajectory.breakpoints
        self.x = x
        self.lengths = np.diff(x)
        self.nu = nu
        coefficients = np.asarray(trajectory.coefficients)[::-1]  # lowest power first
        order = coefficients.shape[0]
        # Powers of h: the coefficient of tau^j becomes that of s^j.
        scaled = coefficients * (self.lengths[None, :] ** np.arange(order)[:, None])[..., None]
        if trajectory.is_rational:
            numerator, self.weight = scaled[..., :-1], _trimmed(scaled[..., -1])
            for k in range(nu):
                numerator = _subtract(
                    _multiply(_derivative(numerator), self.weight[..., None]),
                    (k + 1) * _multiply(numerator, _derivative(self.weight)[..., None]),
                )
            self.numerator = numerator
        else:
            self.weight = None
            numerator = scaled
            for _ in range(nu):
                numerator = _derivative(numerator)
            self.numerator = numerator

    def values(self, s, pieces, joints):
        """The derivative at ``s`` (in [0, 1]) of piece ``pieces[i]``, joint ``joints[i]``."""
        value = _horner(self.numerator[:, pieces, joints], s)
        scale = self.lengths[pieces] ** self.nu
        if self.weight is not None:
            scale = scale * _horner(self.weight[:, pieces], s) ** (self.nu + 1)
        return value / scale

    def end_values(self):
        """Values at both ends of every piece: shape (2, m, dof), exactly what the ends give."""
        at_start = self.numerator[0]
        at_end = self.numerator.sum(axis=0)
        scale = self.lengths**self.nu
        if self.weight is None:
            scales = (scale, scale)
        else:
            power = self.nu + 1
            scales = (scale * self.weight[0] ** power, scale * self.weight.sum(axis=0) ** power)
        return np.stack([at_start / scales[0][:, None], at_end / scales[1][:, None]])

    def bounds(self):
        """Lower and upper bounds of the derivative on every piece, each shape (m, dof).

        The Bernstein hull of ``N`` over the smallest (largest) value of ``w^(nu+1) h^nu``: the
        largest denominator for a positive hull, the smallest for a negative one.
        """
        hull = np.tensordot(_bernstein_matrix(self.numerator.shape[0] - 1), self.numerator, 1)
        top, bottom = hull.max(axis=0), hull.min(axis=0)
        scale = self.lengths**self.nu
        if self.weight is None:
            return bottom / scale[:, None], top / scale[:, None]
        weight_hull = np.tensordot(_bernstein_matrix(self.weight.shape[0] - 1), self.weight, 1)
        power = self.nu + 1
        smallest = (scale * weight_hull.min(axis=0) ** power)[:, None]
        largest = (scale * weight_hull.max(axis=0) ** power)[:, None]
        upper = np.where(top > 0, top / smallest, top / largest)
        lower = np.where(bottom < 0, bottom / smallest, bottom / largest)
        return lower, upper

    def stationary_points(self, pieces, joints):
        """Real roots in [0, 1] of the derivative's derivative, for the listed (piece, joint).

        Returns
        -------
        s, owner : ndarray, shape (r,)
            Each root and the index into ``pieces`` / ``joints`` it belongs to.
        """
        numerator = self.numerator[:, pieces, joints]  # (k + 1, K)
        if self.weight is None:
            slope = _derivative(numerator)
        else:
            weight = self.weight[:, pieces]
            slope = _subtract(
                _multiply(_derivative(numerator), weight),
                (self.nu + 1) * _multiply(numerator, _derivative(weight)),
            )
        return _unit_roots(slope)


def peak_abs(trajectory, nu, per_piece=False):
    """The exact largest ``|q^(nu)(t)|`` per joint, over the trajectory or per piece.

    Parameters
    ----------
    trajectory : Trajectory
        Polynomial or rational.
    nu : int
        0 for positions, 1 for velocities, ...
    per_piece : bool
        False: one peak per joint. True: one per piece and joint.

    Returns
    -------
    ndarray, shape (dof,) or (m, dof)
        One-sided values at breakpoints count (acceleration and jerk may jump there).

    Notes
    -----
    The values at all breakpoints are a lower bound ``L_j`` of joint j's peak; a piece whose
    Bernstein bound stays within ``L_j`` cannot hold a larger value, so only the other pieces are
    searched for the roots of the next derivative (module notes). The result is the largest value
    at a candidate, so it never exceeds the truth; a missed root would be the only way below it.
    """
    pieces = _ScaledPieces(trajectory, nu)
    ends = np.abs(pieces.end_values()).max(axis=0)  # (m, dof)
    lower, upper = pieces.bounds()
    reach = np.maximum(-lower, upper)
    known = ends if per_piece else np.broadcast_to(ends.max(axis=0), ends.shape)
    piece, joint = np.nonzero(reach > known)
    peaks = ends.copy() if per_piece else ends.max(axis=0)
    if piece.size:
        s, owner = pieces.stationary_points(piece, joint)
        values = np.abs(pieces.values(s, piece[owner], joint[owner]))
        if per_piece:
            np.maximum.at(peaks, (piece[owner], joint[owner]), values)
        else:
            np.maximum.at(peaks, joint[owner], values)
    return peaks


def extreme_times(trajectory, nu, lower=None, upper=None):
    """Times at which the ``nu``-th derivative of a trajectory may take its extremes.

    Parameters
    ----------
    trajectory : Trajectory
        Polynomial or rational.
    nu : int
        0 for positions, 1 for velocities, ...
    lower, upper : ndarray, shape (dof,), optional
        Bounds of interest: roots are sought only on pieces whose bound (module notes) leaves
        ``[lower, upper]``. Default: every piece (the exact extremes everywhere).

    Returns
    -------
    ndarray, shape (k,)
        The breakpoints and the real roots of the ``nu + 1``-th derivative on the searched pieces
        (s), sorted. Evaluating the ``nu``-th derivative there (and one-sided at the breakpoints)
        gives its exact extremes within ``[lower, upper]``'s tests.
    """
    pieces = _ScaledPieces(trajectory, nu)
    if lower is None or upper is None:
        piece, joint = np.nonzero(np.ones(pieces.numerator.shape[1:], dtype=bool))
    else:
        low, high = pieces.bounds()
        piece, joint = np.nonzero((high > upper) | (low < lower))
    x = np.asarray(trajectory.breakpoints)
    if piece.size == 0:
        return x
    s, owner = pieces.stationary_points(piece, joint)
    found = x[piece[owner]] + s * pieces.lengths[piece[owner]]
    return np.unique(np.concatenate([x, found]))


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


def _trimmed(c):
    """Drop leading (highest-power) rows that are exactly zero everywhere, keeping one row."""
    nonzero = np.flatnonzero(np.any(c != 0, axis=tuple(range(1, c.ndim))))
    return c[: (nonzero[-1] + 1 if nonzero.size else 1)]


def _horner(c, s):
    """``c`` (k + 1, K) at ``s`` (K,): one polynomial per column."""
    value = c[-1].copy()
    for row in c[-2::-1]:
        value = value * s + row
    return value


def _unit_roots(c):
    """Real roots in [0, 1] of each column of ``c`` (k + 1, K), with their column index.

    Companion matrices of all columns of one degree go to one batched eigenvalue call.
    """
    scale = np.abs(c).max(axis=0)
    live = scale > 0
    normalised = np.where(live, c / np.where(live, scale, 1.0), 0.0)
    significant = np.abs(normalised) > _NEGLIGIBLE_COEFFICIENT
    degrees = np.where(
        significant.any(axis=0), c.shape[0] - 1 - np.argmax(significant[::-1], axis=0), 0
    )
    roots, owners = [], []
    for degree in np.unique(degrees):
        if degree < 1:
            continue
        columns = np.flatnonzero(degrees == degree)
        monic = normalised[:degree, columns] / normalised[degree, columns]  # (degree, K)
        companion = np.zeros((columns.size, degree, degree))
        companion[:, np.arange(1, degree), np.arange(degree - 1)] = 1.0
        companion[:, :, -1] = -monic.T
        eigenvalues = np.linalg.eigvals(companion)  # (K, degree)
        real = eigenvalues.real
        keep = (
            (np.abs(eigenvalues.imag) <= _IMAGINARY_TOLERANCE)
            & (real >= -_IMAGINARY_TOLERANCE)
            & (real <= 1 + _IMAGINARY_TOLERANCE)
        )
        which, _ = np.nonzero(keep)
        roots.append(np.clip(real[keep], 0.0, 1.0))
        owners.append(columns[which])
    if not roots:
        return np.zeros(0), np.zeros(0, dtype=np.intp)
    return np.concatenate(roots), np.concatenate(owners)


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
