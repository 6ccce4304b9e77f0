"""What a trajectory costs the robot.

Peaks (exact, from :mod:`~fivebfive_planner.core.extremes`), boundary states, jerk energy, jumps
and waypoint error.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .extremes import peak_abs
from .validation import waypoints as check_waypoints

# Gauss-Legendre nodes per interval: exact for the jerk^2 of polynomial pieces up to degree 10.
_QUADRATURE_NODES = 8
# Rational (NURBS) pieces are bisected until halving changes no interval's integral by more than
# this fraction of the total: their jerk can be sharply peaked, and one 8-node rule per piece is
# then far off.
_QUADRATURE_RTOL = 1e-12
_MAX_BISECTIONS = 30


def jerk_squared_integral(trajectory):
    """``∫ ||q'''(t)||^2 dt`` over the trajectory (rad^2/s^5).

    Gauss-Legendre quadrature per piece, exact for polynomial pieces. For a rational trajectory the
    intervals are bisected (all at once, level by level) until the two halves of each agree with
    the whole to ``_QUADRATURE_RTOL`` of the total.
    """
    x = trajectory.breakpoints
    starts, ends = x[:-1], x[1:]
    whole = _gauss_jerk_squared(trajectory, starts, ends)
    if not trajectory.is_rational:
        return float(np.sum(whole))
    accepted = 0.0
    for _ in range(_MAX_BISECTIONS):
        middles = (starts + ends) / 2
        left = _gauss_jerk_squared(trajectory, starts, middles)
        right = _gauss_jerk_squared(trajectory, middles, ends)
        halves = left + right
        converged = np.abs(halves - whole) <= _QUADRATURE_RTOL * (accepted + np.sum(halves))
        accepted += float(np.sum(halves[converged]))
        if np.all(converged):
            return accepted
        refine = ~converged
        starts = np.concatenate([starts[refine], middles[refine]])
        ends = np.concatenate([middles[refine], ends[refine]])
        whole = np.concatenate([left[refine], right[refine]])
    # A positive denominator makes every piece analytic, so the bisection converges long before
    # this.
    return accepted + float(np.sum(whole))


def _gauss_jerk_squared(trajectory, starts, ends):
    """``∫ ||q'''||^2`` over each ``[starts[i], ends[i]]`` by one Gauss-Legendre rule.

    Shape (m,).
    """
    nodes, weights = np.polynomial.legendre.leggauss(_QUADRATURE_NODES)
    half = ((ends - starts) / 2)[:, None]
    times = (starts[:, None] + half * (nodes[None, :] + 1)).reshape(-1)
    jerk_squared = np.sum(trajectory(times, 3) ** 2, axis=1).reshape(half.shape[0], -1)
    return np.sum(half * weights[None, :] * jerk_squared, axis=1)


@dataclass(frozen=True)
class Metrics:
    """Figures of one trajectory. Arrays are per joint; units rad, s.

    Attributes
    ----------
    boundary_velocity, boundary_acceleration : ndarray, shape (2, dof)
        ``|v|`` and ``|a|`` at the start (row 0) and the end (row 1).
    peak_velocity, peak_acceleration, peak_jerk : ndarray, shape (dof,)
        Largest ``|v|``, ``|a|``, ``|j|`` over the motion.
    jerk_squared_integral : float
        ``∫ ||q'''||^2 dt`` (rad^2/s^5): the smoothness cost min-jerk minimises.
    max_acceleration_jump, max_jerk_jump : float
        Largest difference of left and right limits at a breakpoint, over joints
        (rad/s^2, rad/s^3).
    waypoint_error : float or None
        Largest ``|q(t_i) - q_i|`` (rad) over the waypoints given to :func:`metrics`, else None.
    duration : float
        Length of the motion (s).
    """

    boundary_velocity: np.ndarray
    boundary_acceleration: np.ndarray
    peak_velocity: np.ndarray
    peak_acceleration: np.ndarray
    peak_jerk: np.ndarray
    jerk_squared_integral: float
    max_acceleration_jump: float
    max_jerk_jump: float
    waypoint_error: Optional[float]
    duration: float

    def as_dict(self):
        """Plain Python types (lists and floats), ready for JSON."""
        return {
            name: (value.tolist() if isinstance(value, np.ndarray) else value)
            for name, value in self.__dict__.items()
        }


def metrics(trajectory, waypoints=None):
    """Measure a trajectory.

    Parameters
    ----------
    trajectory : Trajectory
    waypoints : tuple (times, positions), optional
        ``times`` shape (n,) (s) and ``positions`` shape (n, dof) (rad) the trajectory should pass.

    Returns
    -------
    Metrics
    """
    ends = np.array([trajectory.start_time, trajectory.end_time])
    interior = trajectory.breakpoints[1:-1]

    def largest_jump(nu):
        if interior.size == 0:
            return 0.0
        jump = trajectory.one_sided(interior, nu, 'right') - trajectory.one_sided(
            interior, nu, 'left'
        )
        return float(np.max(np.abs(jump)))

    waypoint_error = None
    if waypoints is not None:
        times, positions = check_waypoints(*waypoints)
        if positions.shape[1] != trajectory.dof:
            raise ValueError(
                f"waypoint positions have {positions.shape[1]} joints "
                f"but the trajectory has {trajectory.dof}"
            )
        waypoint_error = float(np.max(np.abs(trajectory(times) - positions)))
    peak_velocity, peak_acceleration, peak_jerk = peak_abs(trajectory, (1, 2, 3))
    return Metrics(
        boundary_velocity=np.abs(trajectory(ends, 1)),
        boundary_acceleration=np.abs(trajectory(ends, 2)),
        peak_velocity=peak_velocity,
        peak_acceleration=peak_acceleration,
        peak_jerk=peak_jerk,
        jerk_squared_integral=jerk_squared_integral(trajectory),
        max_acceleration_jump=largest_jump(2),
        max_jerk_jump=largest_jump(3),
        waypoint_error=waypoint_error,
        duration=trajectory.duration,
    )
