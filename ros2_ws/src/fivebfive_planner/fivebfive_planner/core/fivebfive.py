"""The 5-B-5 construction on validated input: quintic, NURBS through the inner waypoints, quintic.

:func:`build_5b5` assembles the trajectory for given waypoint times, NURBS weights and junction
states; :func:`~fivebfive_planner.core.planners.plan_5b5` validates the input and chooses them
(Bessel rule, or :mod:`~fivebfive_planner.core.optimize`), and the optimiser evaluates it.
"""

import numpy as np
from scipy.interpolate import PPoly

from .nurbs_interpolation import make_interp_nurbs
from .quintic import quintic_coefficients, quintic_segment
from .trajectory import Trajectory


def bessel_state(times, positions):
    """Velocity and acceleration at the middle of three waypoints, from the parabola through them.

    Parameters
    ----------
    times : ndarray, shape (3,)
    positions : ndarray, shape (3, dof)

    Returns
    -------
    velocity, acceleration : ndarray, shape (dof,)
        The Bessel tangent ``(h1 d0 + h0 d1) / (h0 + h1)`` and ``2 (d1 - d0) / (h0 + h1)``, with
        ``h`` the interval lengths and ``d`` the chord slopes.
    """
    h0, h1 = np.diff(times)
    d0, d1 = np.diff(positions, axis=0) / np.array([[h0], [h1]])
    return (h1 * d0 + h0 * d1) / (h0 + h1), 2 * (d1 - d0) / (h0 + h1)


def bessel_junction_states(times, positions):
    """The default junction states: :func:`bessel_state` at t1 and at t_{n-2}, n >= 3.

    Returns
    -------
    velocities, accelerations : ndarray, shape (2, dof)
    """
    first = bessel_state(times[:3], positions[:3])
    last = bessel_state(times[-3:], positions[-3:])
    return np.stack([first[0], last[0]]), np.stack([first[1], last[1]])


def nurbs_weight_count(n, degree):
    """Number of NURBS control points (and weights) 5-B-5 uses for ``n`` waypoints.

    ``n - 3 + degree``.
    """
    return n - 3 + degree


def build_5b5(
    times,
    positions,
    degree=5,
    weights=None,
    junction_states=None,
    start_state=None,
    waypoint_states=None,
):
    """5-B-5 on validated input, optionally with chosen junction states (no checks: internal).

    Parameters
    ----------
    times : ndarray, shape (n,)
    positions : ndarray, shape (n, dof)
    degree : {3, 5}
    weights : ndarray, shape (n - 3 + degree,) or None
    junction_states : tuple of ndarray, optional
        ``(velocities, accelerations)``, each shape (2, dof): the states at t1 and t_{n-2}, given
        to the NURBS as end derivatives (accelerations only for degree 5). Default: Bessel rule.
    start_state : tuple of ndarray, optional
        ``(velocity, acceleration)`` at ``times[0]``, each shape (dof,): the first quintic starts
        there instead of at rest (a plan that takes over a moving arm).
    waypoint_states : (indices, velocities, accelerations), optional
        States prescribed at waypoints ``indices`` (in 2..n-3, inside the NURBS), velocities and
        accelerations each shape (k, dof): degree 5 only (the NURBS keeps C2 there, see
        ``point_derivatives`` of :func:`make_interp_nurbs`).

    Returns
    -------
    Trajectory
    """
    n = positions.shape[0]
    info = {'method': '5b5', 'degree': degree, 'segment_times': np.unique(times[[0, 1, -2, -1]])}
    zeros = np.zeros_like(positions[0])
    start_velocity, start_acceleration = (zeros, zeros) if start_state is None else start_state
    if n == 2:
        rest = quintic_segment(
            positions[0],
            start_velocity,
            start_acceleration,
            positions[1],
            zeros,
            zeros,
            times[1] - times[0],
        )
        return rest.shifted(times[0]).with_info(
            **info, weights=None, nurbs=None, junction_velocities=None, junction_accelerations=None
        )
    if junction_states is None:
        junction_states = bessel_junction_states(times, positions)
    velocities, accelerations = junction_states
    if n == 3:
        nurbs = None
    else:
        orders = 1 if degree == 3 else 2
        end_derivatives = np.stack([velocities, accelerations], axis=1)[:, :orders]  # (2, r, dof)
        point_derivatives = None
        if waypoint_states is not None and len(waypoint_states[0]):
            indices, point_velocities, point_accelerations = waypoint_states
            point_derivatives = (
                np.asarray(indices) - 1,
                np.stack([point_velocities, point_accelerations], axis=1),
            )
        nurbs = make_interp_nurbs(
            times[1:-1],
            positions[1:-1],
            degree=degree,
            weights=weights,
            end_derivatives=end_derivatives,
            point_derivatives=point_derivatives,
        )
        ends = times[[1, -2]]
        velocities, accelerations = nurbs(ends, 1), nurbs(ends, 2)
    first = Trajectory(
        PPoly.construct_fast(
            quintic_coefficients(
                positions[0],
                start_velocity,
                start_acceleration,
                positions[1],
                velocities[0],
                accelerations[0],
                times[1] - times[0],
            ),
            times[:2],
        )
    )
    last = Trajectory(
        PPoly.construct_fast(
            quintic_coefficients(
                positions[-2],
                velocities[1],
                accelerations[1],
                positions[-1],
                zeros,
                zeros,
                times[-1] - times[-2],
            ),
            times[-2:],
        )
    )
    middle = [] if nurbs is None else [nurbs.to_trajectory()]
    info.update(
        weights=None if nurbs is None else nurbs.weights,
        nurbs=nurbs,
        junction_velocities=velocities,
        junction_accelerations=accelerations,
    )
    return Trajectory.concatenate([first, *middle, last], info=info)
