"""Quintic Hermite interpolation: the C2 trajectory through sampled states (q, v, a).

A controller that receives a sampled trajectory (``trajectory_msgs/JointTrajectory``) needs the
command between the samples; the quintic with each end's position, velocity and acceleration
(:func:`~fivebfive_planner.core.quintic.quintic_coefficients`, the paper's eq. 10 corrected) is
the unique lowest-degree piece that matches them all, so the interpolant is C2 and reproduces any
quintic exactly.

:func:`hermite_within` bounds the interpolant without building it: on a piece of length ``T`` the
quintic's Bernstein coefficients in ``s = (t - t0) / T`` are

    q0,  q0 + T v0 / 5,  q0 + 2 T v0 / 5 + T^2 a0 / 20,
    q1 - 2 T v1 / 5 + T^2 a1 / 20,  q1 - T v1 / 5,  q1,

and the derivative's are 5 / T times their differences (the second derivative's 20 / T^2 times the
second differences); each derivative lies between its smallest and largest coefficient (the
Bernstein hull [1]_), exact at the ends and within O(T^2) of the truth inside. In terms of two
residuals of a piece, which vanish for samples of a cubic,

    r = q1 - q0 - T (v0 + v1) / 2 - T^2 (a0 - a1) / 12,   u = v1 - v0 - T (a0 + a1) / 2,

the inner velocity coefficients are ``v0 + T a0 / 4``,
``5 r / T + (v0 + v1) / 2 + T (a0 - a1) / 6`` and ``v1 - T a1 / 4``, the inner acceleration ones
``+-20 r / T^2 + 2 u / T`` plus a convex combination of ``a0`` and ``a1``. So the samples'
extremes and the largest residuals bound the whole hull, per joint, at a fifth of the cost of
building it: enough for the samples of a smooth plan, whose residuals are tiny. Only where that
bound reaches past a limit is the hull itself built.

References
----------
.. [1] R. T. Farouki, V. T. Rajan, "On the numerical condition of polynomials in Bernstein form",
       CAGD 4 (1987).
"""

import numpy as np
from scipy.interpolate import PPoly

from .quintic import quintic_coefficients
from .trajectory import Samples, Trajectory
from .validation import finite_array, strictly_increasing

_FIELDS = ('positions', 'velocities', 'accelerations')
# A breakpoint this close (s) to a cut is dropped: messages give times in whole nanoseconds, and
# closer samples could round to one time. The interpolant then differs from the trajectory by about
# (jerk step) * gap * piece^2, below 1e-6 rad for any plausible motion.
MIN_KNOT_GAP = 2e-9
# Pieces per step of hermite_within.
_CHUNK = 1024


def make_hermite(times, positions, velocities, accelerations):
    """The quintic Hermite interpolant of sampled states.

    Parameters
    ----------
    times : array_like, shape (m,)
        Strictly increasing sample times (s), m >= 2.
    positions, velocities, accelerations : array_like, shape (m, dof)
        rad, rad/s, rad/s^2 at each sample.

    Returns
    -------
    Trajectory
        Quintic pieces between the sample times (``info['method'] == 'hermite'``); outside them
        the nearer end's position is held at rest, as every :class:`Trajectory` does.
    """
    times = finite_array('times', times, ndim=1)
    if times.shape[0] < 2:
        raise ValueError(f"times must hold at least 2 samples, got {times.shape[0]}")
    strictly_increasing('times', times)
    arrays = [
        finite_array(name, value, ndim=2)
        for name, value in zip(_FIELDS, (positions, velocities, accelerations))
    ]
    for name, array in zip(_FIELDS, arrays):
        if array.shape != arrays[0].shape or array.shape[0] != times.shape[0]:
            raise ValueError(
                f"{name} has shape {array.shape}, expected ({times.shape[0]}, dof) like "
                f"positions {arrays[0].shape} and times {times.shape}"
            )
    q, v, a = arrays
    coefficients = quintic_coefficients(
        q[:-1], v[:-1], a[:-1], q[1:], v[1:], a[1:], np.diff(times)[:, None]
    )
    return Trajectory(PPoly.construct_fast(coefficients[:, 0], times), info={'method': 'hermite'})


def knot_samples(trajectory, start, stop=np.inf):
    """States of a piecewise-quintic trajectory whose quintic Hermite interpolant is it on a span.

    The inverse of :func:`make_hermite`: on each piece, a polynomial of degree <= 5 is the unique
    quintic with its end states, so the interpolant of the states at ``start``, at the breakpoints
    in between and at the end reproduces ``trajectory`` exactly on ``[start, stop]``.

    Parameters
    ----------
    trajectory : Trajectory
        Polynomial, pieces of degree <= 5 (e.g. a :func:`make_hermite` result).
    start : float
        First sample time (s), >= ``trajectory.start_time`` (before it the trajectory holds its
        first position, which a Hermite piece up to a moving start cannot reproduce).
    stop : float
        Last time of the span (s), > ``start``; beyond ``trajectory.end_time`` (default: infinity)
        the last sample is at ``end_time`` and the interpolant holds it, as the trajectory does.

    Returns
    -------
    Samples
        ``times`` shape (m,) (s), strictly increasing: ``start``, the breakpoints more than
        ``MIN_KNOT_GAP`` inside the span, and ``min(stop, end_time)``; the states there, shape
        (m, dof). A single sample, ``start``, when the span ends within ``MIN_KNOT_GAP`` of it
        (after ``end_time``: the held position, at rest).
    """
    if trajectory.is_rational or trajectory.coefficients.shape[0] > 6:
        raise ValueError(
            "knot_samples needs a polynomial trajectory of degree <= 5, got "
            f"{'a rational one' if trajectory.is_rational else 'degree '}"
            f"{'' if trajectory.is_rational else trajectory.coefficients.shape[0] - 1}"
        )
    start, stop = float(start), float(stop)
    if not (np.isfinite(start) and stop > start):
        raise ValueError(
            f"start must be finite and before stop, got start={start!r}, stop={stop!r}"
        )
    if start < trajectory.start_time:
        raise ValueError(
            f"start = {start!r} s is before the trajectory's start_time "
            f"{trajectory.start_time!r} s"
        )
    end = min(stop, trajectory.end_time)
    if end - start <= MIN_KNOT_GAP:
        times = np.array([start])
    else:
        knots = trajectory.breakpoints
        inside = knots[(knots > start + MIN_KNOT_GAP) & (knots < end - MIN_KNOT_GAP)]
        times = np.concatenate([[start], inside, [end]])
    return Samples(times, *trajectory.state(times))


def hermite_within(
    times,
    positions,
    velocities,
    accelerations,
    position_lower,
    position_upper,
    max_velocity,
    max_acceleration=None,
):
    """Whether the Bernstein hull proves the interpolant within bounds everywhere (module notes).

    A sufficient test, O(samples) and about ten times cheaper than the exact extremes of
    :func:`make_hermite`'s result (:mod:`~fivebfive_planner.core.extremes`): True means every
    piece's position, velocity and acceleration stay within the bounds (to rounding); False means
    the hull reaches past one somewhere, and only the exact extremes can tell whether the
    interpolant does. Not-a-number anywhere gives False.

    Parameters
    ----------
    times : ndarray, shape (m,)
        Strictly increasing (s), m >= 2 (not checked: the caller has validated them).
    positions, velocities, accelerations : ndarray, shape (m, dof)
        rad, rad/s, rad/s^2.
    position_lower, position_upper : array_like, shape (dof,)
        rad.
    max_velocity : array_like, shape (dof,)
        rad/s: the bound of ``|velocity|``.
    max_acceleration : array_like, shape (dof,), optional
        rad/s^2: the bound of ``|acceleration|``; None leaves accelerations unbounded.

    Returns
    -------
    bool
    """
    bounds = [
        None if bound is None else np.asarray(bound, dtype=float)[:, None]
        for bound in (position_lower, position_upper, max_velocity, max_acceleration)
    ]
    if _residual_bound_within(times, positions, velocities, accelerations, *bounds):
        return True
    states = (positions, velocities, accelerations)
    return all(
        _chunk_within(times[k : k + _CHUNK + 1], *(x[k : k + _CHUNK + 1] for x in states), *bounds)
        for k in range(0, times.shape[0] - 1, _CHUNK)
    )


def _joint_major(*arrays):
    """Contiguous (dof, m) copies: the operations on them run along rows of samples."""
    return (np.ascontiguousarray(np.transpose(x)) for x in arrays)


def _residual_bound_within(
    times, positions, velocities, accelerations, lower, upper, top_speed, top_acceleration
):
    """Whether the hull's bound from the samples' extremes and residuals is within (notes)."""
    longest = np.diff(times).max()
    states = (positions, velocities, accelerations)
    # Per joint, the largest of each figure over every chunk (nan, from a sample that is not a
    # number, carries through the maximum and fails every comparison below).
    lowest, highest, speed, acceleration, turn, residual, bend, lag = np.max(
        [
            _chunk_reaches(times[k : k + _CHUNK + 1], *(x[k : k + _CHUNK + 1] for x in states))
            for k in range(0, times.shape[0] - 1, _CHUNK)
        ],
        axis=0,
    )
    drift = 0.4 * longest * speed + 0.05 * longest**2 * acceleration
    if not (np.all(-lowest - drift >= lower[:, 0]) and np.all(highest + drift <= upper[:, 0])):
        return False
    inner_speed = speed + longest * np.maximum(0.25 * acceleration, turn / 6) + 5 * residual
    if not np.all(inner_speed <= top_speed[:, 0]):
        return False
    if top_acceleration is None:
        return True
    inner_acceleration = acceleration + 20 * bend + 2 * lag
    return bool(np.all(inner_acceleration <= top_acceleration[:, 0]))


def _chunk_reaches(times, positions, velocities, accelerations):
    """Per joint: -min q, max q, and the largest |v|, |a|, |a0 - a1|, |r / T|, |r / T^2|, |u / T|.

    Shape (8, dof). Chunks keep the temporaries small: fresh large arrays cost more in page faults
    than in arithmetic.
    """
    lengths = np.diff(times)
    inverse = 1.0 / lengths
    q, v, a = _joint_major(positions, velocities, accelerations)
    v0, v1, a0, a1 = v[:, :-1], v[:, 1:], a[:, :-1], a[:, 1:]
    turn = a0 - a1
    # r / T and u / T per piece.
    residual = (q[:, 1:] - q[:, :-1]) * inverse - 0.5 * (v0 + v1) - turn * (lengths / 12)
    lag = (v1 - v0) * inverse - 0.5 * (a0 + a1)
    return np.stack(
        [-q.min(axis=1), q.max(axis=1)]
        + [_reach(x) for x in (v, a, turn, residual, residual * inverse, lag)]
    )


def _reach(x):
    """Largest |x| per row (nan when the row holds one)."""
    return np.maximum(x.max(axis=1), -x.min(axis=1))


def _chunk_within(
    times, positions, velocities, accelerations, lower, upper, top_speed, top_acceleration
):
    lengths = np.diff(times)
    squares = lengths * lengths
    q, v, a = _joint_major(positions, velocities, accelerations)
    # Comparisons are written so that nan fails them. The end coefficients are the samples.
    if not (np.all(q >= lower) and np.all(q <= upper) and np.all(np.abs(v) <= top_speed)):
        return False
    q0, q1 = q[:, :-1], q[:, 1:]
    step0, step1 = v[:, :-1] * lengths, v[:, 1:] * lengths  # T v
    bend0, bend1 = a[:, :-1] * squares, a[:, 1:] * squares  # T^2 a
    inner_positions = (
        q0 + 0.2 * step0,
        q0 + 0.4 * step0 + 0.05 * bend0,
        q1 - 0.4 * step1 + 0.05 * bend1,
        q1 - 0.2 * step1,
    )
    if not all(np.all(p >= lower) and np.all(p <= upper) for p in inner_positions):
        return False
    # The inner velocity coefficients times T against the bound times T, the acceleration ones
    # times T^2 against it times T^2: no division by short pieces.
    rise = q1 - q0
    steps = step0 + step1
    inner_velocities = (
        step0 + 0.25 * bend0,
        5 * rise - 2 * steps + 0.25 * (bend1 - bend0),
        step1 - 0.25 * bend1,
    )
    speed_bound = top_speed * lengths
    if not all(np.all(np.abs(p) <= speed_bound) for p in inner_velocities):
        return False
    if top_acceleration is None:
        return True
    if not np.all(np.abs(a) <= top_acceleration):
        return False
    shared, skew = 20 * rise - 10 * steps, 2 * (step1 - step0)
    inner_accelerations = (shared + skew + bend1 - 2 * bend0, skew - shared + bend0 - 2 * bend1)
    acceleration_bound = top_acceleration * squares
    return all(np.all(np.abs(p) <= acceleration_bound) for p in inner_accelerations)
