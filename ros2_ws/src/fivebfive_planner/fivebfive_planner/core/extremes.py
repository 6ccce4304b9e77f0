"""Where a polynomial trajectory's derivatives take their extremes: exact, and cheap near no bound.

A polynomial piece's extremes lie at its ends or at the real roots of its derivative. Root finding
costs an eigenvalue problem per piece and joint, so it runs only on the pieces whose Bernstein
coefficients (on a piece, a polynomial lies between its smallest and largest one) reach outside
the bounds asked about: O(pieces) work, and roots only where a limit is near.
"""

import math

import numpy as np
from scipy.interpolate import PPoly


def extreme_times(trajectory, nu, lower=None, upper=None):
    """Times at which the ``nu``-th derivative of a polynomial trajectory may take its extremes.

    Parameters
    ----------
    trajectory : Trajectory
        Polynomial (not rational).
    nu : int
        0 for positions, 1 for velocities, ...
    lower, upper : ndarray, shape (dof,), optional
        Bounds of interest: roots are sought only on pieces whose Bernstein hull leaves
        ``[lower, upper]``. Default: every piece (the exact extremes everywhere).

    Returns
    -------
    ndarray, shape (k,)
        The breakpoints and the real roots of the ``nu + 1``-th derivative on the searched pieces
        (s), sorted. Evaluating the ``nu``-th derivative there (and one-sided at the breakpoints)
        gives its exact extremes within ``[lower, upper]``'s tests.
    """
    if trajectory.is_rational:
        raise ValueError("extreme_times needs a polynomial trajectory, got a rational one")
    curve = PPoly.construct_fast(np.asarray(trajectory.coefficients), trajectory.breakpoints)
    if nu:
        curve = curve.derivative(nu)
    coefficients, x = curve.c, curve.x
    if lower is None or upper is None:
        suspect = np.arange(x.size - 1)
    else:
        suspect = _pieces_reaching_outside(coefficients, np.diff(x), lower, upper)
    if suspect.size == 0 or coefficients.shape[0] < 2:
        return np.asarray(x)
    # The suspect pieces side by side (coefficients are local to each piece, so only the
    # breakpoints move).
    lengths = np.diff(x)[suspect]
    packed_x = np.concatenate([[0.0], np.cumsum(lengths)])
    packed = PPoly.construct_fast(coefficients[:, suspect], packed_x)
    roots = np.concatenate(list(np.atleast_1d(packed.derivative().roots(extrapolate=False))))
    roots = roots[np.isfinite(roots)]
    piece = np.clip(np.searchsorted(packed_x, roots, side='right') - 1, 0, suspect.size - 1)
    return np.unique(np.concatenate([x, x[suspect[piece]] + roots - packed_x[piece]]))


def _pieces_reaching_outside(coefficients, lengths, lower, upper):
    """Indices of the pieces whose Bernstein coefficients leave ``[lower, upper]`` for a joint."""
    degree = coefficients.shape[0] - 1
    # Power-basis coefficients in s = (t - x_i) / h_i, lowest power first: (degree + 1, m, dof).
    scaled = coefficients[::-1] * lengths[None, :, None] ** np.arange(degree + 1)[:, None, None]
    bernstein = np.tensordot(_bernstein_matrix(degree), scaled, axes=1)
    outside = (bernstein.max(axis=0) > upper) | (bernstein.min(axis=0) < lower)
    return np.flatnonzero(outside.any(axis=1))


def _bernstein_matrix(degree):
    """``B[i, j] = C(i, j) / C(degree, j)``: power-basis coefficients on [0, 1] to Bernstein."""
    return np.array(
        [
            [math.comb(i, j) / math.comb(degree, j) if j <= i else 0.0 for j in range(degree + 1)]
            for i in range(degree + 1)
        ]
    )
