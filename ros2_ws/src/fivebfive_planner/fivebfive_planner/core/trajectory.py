"""The one trajectory type every planner returns.

Immutable, piecewise (rational) polynomial in time.
"""

from math import factorial
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from scipy.interpolate import PPoly

from .validation import finite_array

MAX_DERIVATIVE = 3


class Samples(NamedTuple):
    """A trajectory sampled on a time grid: ``times`` shape (m,), the rest shape (m, dof).

    Units s, rad, rad/s, rad/s^2. A received trajectory may leave ``velocities`` and
    ``accelerations`` None (not given).
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


class State(NamedTuple):
    """Position, velocity and acceleration (rad, rad/s, rad/s^2): each shape (dof,) or (m, dof)."""

    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


def rational_derivatives(values, nu):
    """Derivatives 0..nu of ``A / w`` from those of ``A`` and ``w`` (Piegl & Tiller, eq. 4.8).

    Parameters
    ----------
    values : list of ndarray
        ``values[k]`` has shape (..., dim + 1): the k-th derivative of the homogeneous point, the
        weighted coordinates ``A`` first and the weight ``w`` last, for k = 0..nu.
    nu : int

    Returns
    -------
    list of ndarray, each shape (..., dim)
        The k-th derivative of the rational function, k = 0..nu.

    Notes
    -----
    ``C^(k) = (A^(k) - sum_{i=1..k} binom(k, i) w^(i) C^(k-i)) / w`` (algorithm A4.2).
    """
    binomials = ((1,), (1, 1), (1, 2, 1), (1, 3, 3, 1))
    reciprocal = 1.0 / values[0][..., -1:]
    result = []
    for k in range(nu + 1):
        numerator = values[k][..., :-1]
        for i in range(1, k + 1):
            numerator = numerator - binomials[k][i] * values[i][..., -1:] * result[k - i]
        result.append(numerator * reciprocal)
    return result


class Trajectory:
    """An immutable joint trajectory ``q(t)`` on ``[start_time, end_time]``.

    Every planner of the core returns one. It is piecewise polynomial, or piecewise rational
    (a NURBS piece) in which case each piece is ``A(t) / w(t)`` with polynomial ``A`` and ``w``.

    Use the factories :meth:`from_ppoly`, :meth:`from_spline` and :meth:`concatenate`; the
    constructor takes an already checked :class:`scipy.interpolate.PPoly`.

    Parameters
    ----------
    ppoly : scipy.interpolate.PPoly
        Coefficients shape (k, m, dof), or (k, m, dof + 1) when ``rational`` (weight last).
    rational : bool
    info : mapping, optional
        Planner-specific read-only details (method name, NURBS weights, junction states, ...).

    Notes
    -----
    Outside ``[start_time, end_time]`` the trajectory holds its end state: the position at the
    nearer end, with every derivative zero (as ruckig does; a robot at rest before and after the
    motion).
    """

    def __init__(self, ppoly, rational=False, info=None):
        self._ppoly = ppoly
        self._rational = bool(rational)
        self._dof = ppoly.c.shape[2] - (1 if rational else 0)
        self._info = MappingProxyType(
            {key: _read_only(value) for key, value in (info or {}).items()}
        )
        self._breakpoints = ppoly.x.copy()
        self._breakpoints.setflags(write=False)

    # -- factories -------------------------------------------------------------------------------
    @classmethod
    def from_ppoly(cls, ppoly, denominator=None, info=None):
        """Wrap a polynomial ``PPoly`` (values shape (dof,)), optionally over a scalar denominator.

        Parameters
        ----------
        ppoly : scipy.interpolate.PPoly
            Coefficients shape (k, m, dof): the trajectory, or the weighted numerator ``A``.
        denominator : scipy.interpolate.PPoly, optional
            Coefficients shape (k2, m) on the same breakpoints: the weight ``w`` (must stay > 0).
        info : mapping, optional
        """
        coefficients = finite_array('ppoly coefficients', ppoly.c)
        if coefficients.ndim == 2:
            coefficients = coefficients[:, :, None]
        if coefficients.ndim != 3:
            raise ValueError(
                f"ppoly coefficients must have shape (k, m, dof), got {coefficients.shape}"
            )
        x = finite_array('ppoly breakpoints', ppoly.x, ndim=1)
        if np.any(np.diff(x) < 0) or x[-1] <= x[0]:
            raise ValueError(
                f"ppoly breakpoints must be non-decreasing over a positive span, got {x}"
            )
        weight = None
        if denominator is not None:
            weight = finite_array('denominator coefficients', denominator.c)
            if weight.ndim != 2 or weight.shape[1] != coefficients.shape[1]:
                raise ValueError(
                    f"denominator coefficients must have shape (k, {coefficients.shape[1]}), "
                    f"got {weight.shape}"
                )
            if not np.array_equal(np.asarray(denominator.x), x):
                raise ValueError("denominator and numerator must share their breakpoints")
            sign_changes = denominator.roots(extrapolate=False)
            if np.any(denominator(x) <= 0) or sign_changes.size:
                raise ValueError(
                    f"denominator must stay > 0, but it reaches 0 near t = {sign_changes[:3]} "
                    f"or is <= 0 at a breakpoint"
                )
        return cls.assemble(coefficients, x, weight, info)

    @classmethod
    def assemble(cls, coefficients, x, weight=None, info=None):
        """Build from PPoly-layout arrays without checks (the planners' fast path).

        Parameters
        ----------
        coefficients : ndarray, shape (k, m, dof)
            Highest power first, local to each interval (PPoly's layout).
        x : ndarray, shape (m + 1,)
            Non-decreasing breakpoints (s); zero-length intervals are dropped.
        weight : ndarray, shape (k2, m), optional
            Denominator coefficients for a rational trajectory.
        info : mapping, optional
        """
        # Repeated knots give zero-length intervals: they carry no motion, only confuse
        # breakpoints.
        keep = np.diff(x) > 0
        x = np.append(x[:-1][keep], x[-1])
        coefficients = coefficients[:, keep]
        if weight is None:
            return cls(PPoly.construct_fast(coefficients, x), info=info)
        order = max(coefficients.shape[0], weight.shape[0])
        stacked = np.concatenate(
            [_pad_order(coefficients, order), _pad_order(weight[:, keep, None], order)], axis=2
        )
        return cls(PPoly.construct_fast(stacked, x), rational=True, info=info)

    @classmethod
    def from_spline(cls, spline, info=None):
        """Wrap a ``scipy.interpolate.BSpline`` whose values have shape (dof,)."""
        return cls.from_ppoly(spline_to_ppoly(spline), info=info)

    @classmethod
    def concatenate(cls, pieces, info=None):
        """Join trajectories that meet end to start into one (no continuity is implied or checked).

        Parameters
        ----------
        pieces : sequence of Trajectory
            ``pieces[i].end_time == pieces[i + 1].start_time``; same ``dof``.
        info : mapping, optional
        """
        pieces = list(pieces)
        if not pieces:
            raise ValueError("pieces must hold at least one trajectory, got none")
        for i, (left, right) in enumerate(zip(pieces, pieces[1:])):
            if left.dof != right.dof:
                raise ValueError(
                    f"pieces[{i}] has dof {left.dof} but pieces[{i + 1}] has {right.dof}"
                )
            if abs(left.end_time - right.start_time) > 1e-12 * max(1.0, abs(left.end_time)):
                raise ValueError(
                    f"pieces[{i}] ends at {left.end_time} "
                    f"but pieces[{i + 1}] starts at {right.start_time}"
                )
        rational = any(p._rational for p in pieces)
        order = max(p._ppoly.c.shape[0] for p in pieces)
        blocks = [_pad_order(p._homogeneous() if rational else p._ppoly.c, order) for p in pieces]
        x = np.concatenate([pieces[0]._ppoly.x[:1]] + [p._ppoly.x[1:] for p in pieces])
        return cls(
            PPoly.construct_fast(np.concatenate(blocks, axis=1), x), rational=rational, info=info
        )

    def with_info(self, **info):
        """The same trajectory with ``info`` entries added or replaced."""
        return Trajectory(self._ppoly, self._rational, {**self._info, **info})

    def shifted(self, offset):
        """The same motion ``offset`` seconds later: ``q_new(t) = q(t - offset)``."""
        ppoly = PPoly.construct_fast(self._ppoly.c, self._ppoly.x + float(offset))
        return Trajectory(ppoly, self._rational, self._info)

    # -- properties ------------------------------------------------------------------------------
    @property
    def start_time(self):
        """float: first time of the motion (s)."""
        return float(self._breakpoints[0])

    @property
    def end_time(self):
        """float: last time of the motion (s)."""
        return float(self._breakpoints[-1])

    @property
    def duration(self):
        """float: ``end_time - start_time`` (s)."""
        return self.end_time - self.start_time

    @property
    def dof(self):
        """int: number of joints."""
        return self._dof

    @property
    def breakpoints(self):
        """ndarray, shape (m + 1,): segment and knot times (s), read-only."""
        return self._breakpoints

    @property
    def coefficients(self):
        """ndarray, shape (k, m, dof) or (k, m, dof + 1): PPoly-layout coefficients, read-only.

        Highest power first, local to each piece; a rational trajectory has its weight last.
        """
        view = self._ppoly.c.view()
        view.setflags(write=False)
        return view

    @property
    def is_rational(self):
        """bool: True when some piece has a non-constant denominator (a NURBS piece)."""
        return self._rational

    @property
    def info(self):
        """Mapping: planner-specific details, read-only."""
        return self._info

    # -- evaluation ------------------------------------------------------------------------------
    def __call__(self, t, nu=0):
        """Evaluate the ``nu``-th time derivative.

        Parameters
        ----------
        t : float or array_like, shape (...)
            Times (s). Outside the time range the end state is held (derivatives zero).
        nu : int, 0..3
            0 position (rad), 1 velocity (rad/s), 2 acceleration (rad/s^2), 3 jerk (rad/s^3).

        Returns
        -------
        ndarray, shape t.shape + (dof,)
        """
        nu = _checked_order(nu)
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        clipped = np.clip(flat, self.start_time, self.end_time)
        values = self.evaluate_inside(clipped, nu)
        if nu > 0:
            values[flat != clipped] = 0.0
        return values.reshape(t.shape + (self._dof,))

    def state(self, t):
        """Position, velocity and acceleration at ``t``, held outside the range like ``__call__``.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times (s).

        Returns
        -------
        State
            Fields shape (dof,) for a scalar ``t``, (m, dof) for an array.
        """
        return State(*(self(t, nu) for nu in range(3)))

    def evaluate_inside(self, t, nu):
        """The ``nu``-th derivative at times known to lie in the range: no checks, no clipping.

        Parameters
        ----------
        t : ndarray, shape (m,)
            Times within ``[start_time, end_time]`` (s).
        nu : int, 0..3

        Returns
        -------
        ndarray, shape (m, dof)
        """
        if self._rational:
            return self._derivatives(t, nu)[nu]
        return self._ppoly(t, nu)  # a polynomial needs only the derivative asked for

    def sample(self, period):
        """Sample positions, velocities and accelerations every ``period`` seconds.

        Parameters
        ----------
        period : float
            Sample spacing (s), > 0.

        Returns
        -------
        Samples
            ``times`` from ``start_time`` in steps of ``period``; the last sample is exactly at
            ``end_time`` (a shorter last step rather than a missed end).
        """
        period = float(period)
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        times = self.sample_times(period)
        derivatives = self._derivatives(times, 2, ascending=True)
        return Samples(times, *derivatives)

    def sample_times(self, period):
        """The time grid of :meth:`sample`: shape (m,), last entry exactly ``end_time``."""
        steps = int(np.floor(self.duration / period * (1 + 1e-12)))
        times = self.start_time + period * np.arange(steps + 1)
        if self.end_time - times[-1] > 1e-9 * period:
            times = np.append(times, self.end_time)
        times[-1] = self.end_time
        return times

    def one_sided(self, t, nu, side):
        """Left or right limit of the ``nu``-th derivative at times ``t``.

        For jumps at breakpoints.

        Parameters
        ----------
        t : array_like, shape (m,)
            Times within the range (s).
        nu : int, 0..3
        side : {'left', 'right'}

        Returns
        -------
        ndarray, shape (m, dof)
        """
        nu = _checked_order(nu)
        if side not in ('left', 'right'):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x = self._ppoly.x
        interval = np.clip(np.searchsorted(x, t, side=side) - 1, 0, len(x) - 2)
        return self.on_pieces(interval, t - x[interval], nu)

    def on_pieces(self, pieces, local, nu):
        """The ``nu``-th derivative of given pieces at times measured from each piece's start.

        Unlike ``__call__`` this says which piece a time belongs to: at a breakpoint, the end of
        one piece and the start of the next are two values where a derivative jumps.

        Parameters
        ----------
        pieces : ndarray of int, shape (m,)
            Piece indices, 0 .. len(breakpoints) - 2.
        local : ndarray, shape (m,)
            Times since each piece's first breakpoint (s), within the piece.
        nu : int, 0..3

        Returns
        -------
        ndarray, shape (m, dof)
        """
        nu = _checked_order(nu)
        local = np.asarray(local, dtype=float)[:, None]
        coefficients = self._ppoly.c[:, pieces, :]  # (k, m, cols)
        orders = range(nu + 1) if self._rational else (nu,)
        values = {}
        for k in orders:
            # k-th derivative of sum_i c_i (t - x)^(order-1-i): Horner on the differentiated terms.
            factors = _FALLING_FACTORIALS[coefficients.shape[0]][k]
            acc = factors[0] * coefficients[0]
            for i in range(1, coefficients.shape[0] - k):
                acc = acc * local + factors[i] * coefficients[i]
            values[k] = acc
        if self._rational:
            return rational_derivatives([values[k] for k in orders], nu)[nu]
        return values[nu]

    # -- internals -------------------------------------------------------------------------------
    def _derivatives(self, t, nu, ascending=False):
        """Derivatives 0..nu at times within the range: list of arrays shape (len(t), dof).

        ``ascending``: ``t`` is sorted, so a grid with many samples per piece is evaluated piece by
        piece (:func:`_grid_derivatives`).
        """
        ppoly = self._ppoly
        if ascending and t.shape[0] >= _GRID_SAMPLES_PER_PIECE * (ppoly.x.shape[0] - 1):
            values = list(_grid_derivatives(ppoly, t, nu))
        else:
            values = [ppoly(t, k) for k in range(nu + 1)]
        if self._rational:
            return rational_derivatives(values, nu)
        return values

    def _homogeneous(self):
        """Coefficients with a weight column appended (ones for a polynomial trajectory)."""
        if self._rational:
            return self._ppoly.c
        weight = np.zeros(self._ppoly.c.shape[:2] + (1,))
        weight[-1] = 1.0
        return np.concatenate([self._ppoly.c, weight], axis=2)

    def __repr__(self):
        kind = 'rational' if self._rational else 'polynomial'
        method = self._info.get('method', '?')
        return (
            f"Trajectory(method={method!r}, dof={self._dof}, start_time={self.start_time:g}, "
            f"duration={self.duration:g}, pieces={len(self._breakpoints) - 1}, {kind})"
        )


def spline_to_ppoly(spline):
    """The power-basis form of a ``scipy.interpolate.BSpline`` with values of any shape.

    Parameters
    ----------
    spline : scipy.interpolate.BSpline
        Degree k, coefficients shape (n, ...).

    Returns
    -------
    scipy.interpolate.PPoly
        Breakpoints: the distinct knots of the base interval; coefficients shape (k + 1, m, ...).

    Notes
    -----
    Taylor expansion at each interval's left end: the coefficient of ``(t - x_i)^j`` is
    ``s^(j)(x_i) / j!``, the right-hand derivative (``BSpline`` evaluates a knot in the interval to
    its right). Unlike ``PPoly.from_spline`` it accepts vector-valued splines.
    """
    k = spline.k
    base = spline.t[k : len(spline.t) - k]
    x = np.unique(base)
    left = x[:-1]
    coefficients = np.stack([spline(left, nu=j) / factorial(j) for j in range(k, -1, -1)])
    return PPoly.construct_fast(coefficients, x)


def _falling_factorials(order):
    """``table[k][i]``: the factor d^k/dt^k brings to the i-th PPoly coefficient.

    That coefficient is of power order-1-i.
    """
    powers = np.arange(order - 1, -1, -1)
    return [
        np.prod(powers[:, None] - np.arange(k)[None, :], axis=1).astype(float)
        for k in range(MAX_DERIVATIVE + 1)
    ]


_FALLING_FACTORIALS = {order: _falling_factorials(order) for order in range(1, 12)}
# Samples per piece from which _grid_derivatives beats one PPoly evaluation per derivative.
_GRID_SAMPLES_PER_PIECE = 16


def _grid_derivatives(ppoly, t, nu):
    """Derivatives 0..nu of ``ppoly`` at the sorted times ``t``: shape (nu + 1, len(t), columns).

    Per piece, the samples' powers of the local time (one row per power, each a vector product)
    times each derivative's coefficients, written in place, instead of one ``PPoly`` evaluation
    per derivative, which would rebuild the same powers for every derivative. Times before the
    first breakpoint belong to the first piece, as ``PPoly`` extrapolates.
    """
    coefficients, x = ppoly.c, ppoly.x
    order, pieces, columns = coefficients.shape
    by_power = coefficients[::-1]
    stacked = np.zeros((pieces, nu + 1, order, columns))
    for k in range(nu + 1):
        factors = _FALLING_FACTORIALS[order][k][::-1, None, None]
        stacked[:, k, : order - k] = np.moveaxis(by_power[k:] * factors[k:], 0, 1)
    starts = np.searchsorted(t, x[:-1], side='left')
    starts[0] = 0
    stops = np.append(starts[1:], t.shape[0])
    values = np.empty((nu + 1, t.shape[0], columns))
    for piece in np.flatnonzero(stops > starts):
        rows = slice(starts[piece], stops[piece])
        powers = np.empty((order, stops[piece] - starts[piece]))
        powers[0] = 1.0
        if order > 1:
            np.subtract(t[rows], x[piece], out=powers[1])
        for j in range(2, order):
            np.multiply(powers[j - 1], powers[1], out=powers[j])
        for k in range(nu + 1):
            np.matmul(powers.T, stacked[piece, k], out=values[k, rows])
    return values


def _checked_order(nu):
    """``nu`` as an int in 0..MAX_DERIVATIVE (a float or bool order is a caller's mistake)."""
    if (
        isinstance(nu, bool)
        or not isinstance(nu, (int, np.integer))
        or not 0 <= nu <= MAX_DERIVATIVE
    ):
        raise ValueError(f"nu must be one of 0..{MAX_DERIVATIVE} (an int), got {nu!r}")
    return int(nu)


def _read_only(value):
    """An ``info`` value as stored: arrays as read-only copies.

    The caller's array stays writable.
    """
    if isinstance(value, np.ndarray) and value.flags.writeable:
        value = value.copy()
        value.setflags(write=False)
    return value


def _pad_order(coefficients, order):
    """Raise the polynomial order of PPoly coefficients (leading zeros)."""
    missing = order - coefficients.shape[0]
    if missing == 0:
        return coefficients
    pad = np.zeros((missing,) + coefficients.shape[1:])
    return np.concatenate([pad, coefficients], axis=0)
