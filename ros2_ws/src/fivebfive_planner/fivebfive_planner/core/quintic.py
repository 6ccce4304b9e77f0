"""The quintic segment of 5-B-5 (the paper's eq. 10, with its typos corrected)."""

import numpy as np
from scipy.interpolate import PPoly

from .errors import PlanningError
from .trajectory import Trajectory
from .validation import finite_array


def quintic_segment(q0, v0, a0, q1, v1, a1, duration):
    """The quintic polynomial with given position, velocity and acceleration at both ends.

    Parameters
    ----------
    q0, v0, a0 : float or array_like, shape (dof,)
        Position (rad), velocity (rad/s) and acceleration (rad/s^2) at t = 0.
    q1, v1, a1 : float or array_like, shape (dof,)
        The same at t = ``duration``.
    duration : float
        Segment length T (s), > 0.

    Returns
    -------
    Trajectory
        On ``[0, duration]``; ``info['method'] == 'quintic'``.

    Notes
    -----
    With h = q1 - q0 and tau = t in [0, T]::

        q(t) = q0 + v0 t + a0/2 t^2
               + (20 h - (8 v1 + 12 v0) T - (3 a0 - a1) T^2) / (2 T^3) t^3
               + (-30 h + (14 v1 + 16 v0) T + (3 a0 - 2 a1) T^2) / (2 T^4) t^4
               + (12 h - 6 (v1 + v0) T - (a0 - a1) T^2) / (2 T^5) t^5

    The paper's printed eq. 10 has two typos: its t^2 coefficient reads theta_dot_0 / 2 (it is the
    acceleration, a0 / 2) and the velocity term of its t^4 coefficient has the wrong sign (it is
    ``+(14 v1 + 16 v0) T``). Both are fixed here and the six boundary conditions are tested.

    References
    ----------
    Nie et al., "Trajectory planning algorithm of manipulator based on NURBS", eq. 10.
    """
    duration = float(duration)
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    names = ('q0', 'v0', 'a0', 'q1', 'v1', 'a1')
    values = [
        np.atleast_1d(finite_array(name, value))
        for name, value in zip(names, (q0, v0, a0, q1, v1, a1))
    ]
    try:
        q0, v0, a0, q1, v1, a1 = np.broadcast_arrays(*values)
    except ValueError:
        shapes = ', '.join(f"{n} {v.shape}" for n, v in zip(names, values))
        raise ValueError(f"boundary values must share one shape (dof,), got {shapes}") from None
    if q0.ndim != 1:
        raise ValueError(f"boundary values must be scalars or shape (dof,), got shape {q0.shape}")
    with np.errstate(over='ignore', under='ignore', divide='ignore', invalid='ignore'):
        coefficients = quintic_coefficients(q0, v0, a0, q1, v1, a1, np.float64(duration))
    segment = Trajectory(
        PPoly.construct_fast(coefficients, np.array([0.0, duration])), info={'method': 'quintic'}
    )
    # Extreme durations overflow or underflow the powers of T: then the end state is missed.
    with np.errstate(over='ignore', invalid='ignore'):
        reached = np.stack([segment(duration, nu) for nu in range(3)])
    target = np.stack([q1, v1, a1])
    scale = 1.0 + np.abs(target) + np.abs(np.stack([q0, v0, a0]))
    if not (
        np.all(np.isfinite(coefficients)) and np.all(np.abs(reached - target) <= 1e-6 * scale)
    ):
        raise PlanningError(
            f"quintic_segment: duration {duration!r} s is too extreme for this floating point"
        )
    return segment


def quintic_coefficients(q0, v0, a0, q1, v1, a1, duration):
    """PPoly coefficients, shape (6, 1, dof), highest power first, of :func:`quintic_segment`."""
    T = duration
    h = q1 - q0
    c3 = (20 * h - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T**2) / (2 * T**3)
    c4 = (-30 * h + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T**2) / (2 * T**4)
    c5 = (12 * h - 6 * (v1 + v0) * T - (a0 - a1) * T**2) / (2 * T**5)
    return np.stack([c5, c4, c3, a0 / 2, v0, q0])[:, None, :]
