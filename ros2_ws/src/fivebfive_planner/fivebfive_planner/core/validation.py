"""Input checks shared by the core's public factories.

One rule, one ``ValueError``, values named.
"""

import numpy as np


def finite_array(name, value, ndim=None):
    """``value`` as a float array, rejecting NaN/inf and (when given) the wrong number of axes."""
    array = np.asarray(value, dtype=float)
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite, got {array[index]} at index {index}")
    return array


def number_array(name, value):
    """``value`` as a float array, rejecting NaN; infinities pass (a bound that is not there)."""
    array = np.asarray(value, dtype=float)
    if np.isnan(array).any():
        index = tuple(int(i) for i in np.argwhere(np.isnan(array))[0])
        raise ValueError(f"{name} must not be NaN, got {array[index]} at index {index}")
    return array


def strictly_increasing(name, values):
    """Raise unless the 1-D ``values`` strictly increase; report the first offending pair."""
    steps = np.diff(values)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise ValueError(
            f"{name} must be strictly increasing, got {name}[{i}]={float(values[i])!r} "
            f"and {name}[{i + 1}]={float(values[i + 1])!r}"
        )


def waypoints(times, positions, min_points=2):
    """Validate a planner's ``(times, positions)``; ``times`` may be None (assigned later).

    Returns
    -------
    times : ndarray, shape (n,) or None
    positions : ndarray, shape (n, dof)
    """
    positions = finite_array('positions', positions)
    if positions.ndim != 2:
        raise ValueError(f"positions must have shape (n, dof), got shape {positions.shape}")
    n = positions.shape[0]
    if n < min_points:
        raise ValueError(f"need at least {min_points} waypoints, got n={n}")
    if positions.shape[1] < 1:
        raise ValueError(f"positions must have at least one joint, got shape {positions.shape}")
    if times is None:
        return None, positions
    times = finite_array('times', times, ndim=1)
    if times.shape[0] != n:
        raise ValueError(
            f"times {times.shape} "
            f"and positions {positions.shape} disagree on the number of waypoints"
        )
    strictly_increasing('times', times)
    return times, positions


def start_state(value, dof):
    """A planner's ``start_state``: ``(velocity, acceleration)``, each shape (dof,), or None.

    Returns
    -------
    tuple of ndarray or None
        None when ``value`` is None or both are zero (a start at rest).
    """
    if value is None:
        return None
    try:
        velocity, acceleration = value
    except (TypeError, ValueError):
        raise ValueError(f"start_state must be (velocity, acceleration), got {value!r}") from None
    arrays = []
    for name, array in (('velocity', velocity), ('acceleration', acceleration)):
        array = finite_array(f'start_state {name}', array)
        if array.shape not in ((), (1,), (dof,)):
            raise ValueError(
                f"start_state {name} must be a scalar or shape ({dof},), got shape {array.shape}"
            )
        arrays.append(np.broadcast_to(array, (dof,)).copy())
    if not any(np.any(array) for array in arrays):
        return None
    return tuple(arrays)
