"""Quintic Hermite interpolation: the C2 trajectory through sampled states (q, v, a).

A controller that receives a sampled trajectory (``trajectory_msgs/JointTrajectory``) needs the
command between the samples; the quintic with each end's position, velocity and acceleration
(:func:`~fivebfive_planner.core.quintic.quintic_coefficients`, the paper's eq. 10 corrected) is
the unique lowest-degree piece that matches them all, so the interpolant is C2 and reproduces any
quintic exactly.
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
