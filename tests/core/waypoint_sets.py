"""Shared helpers of the core's planner tests.

youBot-like waypoint sets and continuity measures.
"""

import numpy as np
from fivebfive_planner.core.kinematics import YOUBOT
from hypothesis import strategies as st

# Random waypoint intervals (s) and joint ranges (rad, DH zero) like the youBot arm's.
MIN_INTERVAL, MAX_INTERVAL = 0.5, 2.0
LOWER, UPPER = YOUBOT.position_lower, YOUBOT.position_upper


def joint_ranges(dof):
    """Lower and upper position bounds, shape (dof,): the youBot's, repeated past 5 joints."""
    return np.resize(LOWER, dof), np.resize(UPPER, dof)


def random_waypoints(rng, n, dof=5, start=0.0):
    """Random waypoints within the ranges.

    ``times`` shape (n,) with intervals in [0.5, 2] s and ``positions`` shape (n, dof) within the
    ranges.
    """
    times = start + np.concatenate(
        [[0.0], np.cumsum(rng.uniform(MIN_INTERVAL, MAX_INTERVAL, n - 1))]
    )
    lower, upper = joint_ranges(dof)
    return times, rng.uniform(lower, upper, size=(n, dof))


@st.composite
def waypoint_sets(draw, min_points=2, max_points=10, max_dof=5):
    """A hypothesis strategy for ``(times, positions)`` like :func:`random_waypoints`."""
    n = draw(st.integers(min_points, max_points))
    dof = draw(st.integers(1, max_dof))
    start = draw(st.floats(-5.0, 5.0))
    intervals = draw(
        st.lists(st.floats(MIN_INTERVAL, MAX_INTERVAL), min_size=n - 1, max_size=n - 1)
    )
    lower, upper = joint_ranges(dof)
    fractions = np.array(
        draw(
            st.lists(
                st.lists(st.floats(0.0, 1.0), min_size=dof, max_size=dof), min_size=n, max_size=n
            )
        )
    )
    times = start + np.concatenate([[0.0], np.cumsum(intervals)])
    return times, lower + fractions * (upper - lower)


def derivative_scale(trajectory, nu):
    """Largest |q^(nu)| on a dense grid (at least 1): the yardstick for relative tolerances."""
    grid = np.linspace(trajectory.start_time, trajectory.end_time, 2001)
    return max(1.0, float(np.max(np.abs(trajectory(grid, nu)))))


def relative_jumps(trajectory, nu, at=None):
    """Largest |right - left| limit of q^(nu), over its scale.

    At the interior breakpoints (or ``at``).
    """
    times = trajectory.breakpoints[1:-1] if at is None else np.asarray(at, dtype=float)
    if times.size == 0:
        return 0.0
    jump = trajectory.one_sided(times, nu, 'right') - trajectory.one_sided(times, nu, 'left')
    return float(np.max(np.abs(jump))) / derivative_scale(trajectory, nu)


def snap_jumps(trajectory, at):
    """Largest jump of the 4th derivative at ``at``, over its scale.

    For polynomial pieces of degree <= 5. The jerk of such a piece is a quadratic, so the
    three-point one-sided difference is exact: it gives the left and right limits of the 4th
    derivative without evaluating it.
    """
    at = np.asarray(at, dtype=float)
    x = trajectory.breakpoints
    index = np.searchsorted(x, at)
    step = 0.25 * np.minimum(at - x[index - 1], x[index + 1] - at)[:, None]
    left = (
        3 * trajectory.one_sided(at, 3, 'left')
        - 4 * trajectory(at - step[:, 0], 3)
        + trajectory(at - 2 * step[:, 0], 3)
    ) / (2 * step)
    right = (
        -3 * trajectory.one_sided(at, 3, 'right')
        + 4 * trajectory(at + step[:, 0], 3)
        - trajectory(at + 2 * step[:, 0], 3)
    ) / (2 * step)
    scale = derivative_scale(trajectory, 3) / np.min(np.diff(x))
    return float(np.max(np.abs(right - left))) / scale
