"""Exact extremes of polynomial trajectories: roots of the derivative where a bound is near."""

import numpy as np
import pytest
from fivebfive_planner.core.extremes import extreme_times
from fivebfive_planner.core.hermite import make_hermite


@pytest.mark.parametrize('margin', [0.0, 0.5])
def test_extreme_times_hold_every_peak_of_the_interpolant(rng, margin):
    # Random samples: the peaks lie between them. With bounds at (or inside) the samples' own
    # range, pieces are searched for roots; the dense grid must find nothing beyond the values at
    # the times.
    times = np.cumsum(rng.uniform(0.05, 0.5, 30))
    command = make_hermite(times, *(rng.normal(size=(30, 5)) for _ in range(3)))
    for nu in (0, 1):
        dense = command(np.linspace(times[0], times[-1], 200_001), nu)
        middle = (dense.max(axis=0) + dense.min(axis=0)) / 2
        half = (dense.max(axis=0) - dense.min(axis=0)) / 2 * (1 - margin)
        found = command(extreme_times(command, nu, middle - half, middle + half), nu)
        assert np.all(found.max(axis=0) >= dense.max(axis=0) - 1e-12)
        assert np.all(found.min(axis=0) <= dense.min(axis=0) + 1e-12)


def test_extreme_times_search_only_pieces_that_may_leave_the_bounds():
    times = np.linspace(0.0, 1.0, 11)
    positions, velocities = np.zeros((11, 1)), np.zeros((11, 1))
    positions[5], velocities[5] = (
        0.5,
        1.0,
    )  # still rising at t = 0.5: the peak is inside (0.5, 0.6)
    command = make_hermite(times, positions, velocities, np.zeros((11, 1)))
    dense = np.linspace(0.0, 1.0, 100_001)
    peak = command(dense).max()
    extra = np.setdiff1d(extreme_times(command, 0, np.array([-0.4]), np.array([0.4])), times)
    assert extra.size == 1 and 0.5 < extra[0] < 0.6
    # The root is the true peak: the 10 us grid can only come close from below.
    assert peak > 0.5 and peak <= command(extra)[0, 0] <= peak + 1e-8
    # Far enough above the peak, no piece's Bernstein hull reaches the bound: the breakpoints
    # suffice.
    np.testing.assert_array_equal(
        extreme_times(command, 0, np.array([-2 * peak]), np.array([2 * peak])), times
    )
