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
from .trajectory import Trajectory
from .validation import finite_array, strictly_increasing

_FIELDS = ('positions', 'velocities', 'accelerations')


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
