"""The planners' bad input: one ValueError per rule, naming the value; a failed solve raises."""

import numpy as np
import pytest
from fivebfive_planner.core import (
    Limits,
    PlanningError,
    plan_5b5,
    plan_353,
    plan_bspline,
    plan_minjerk,
)

PLANNERS = {'5b5': plan_5b5, '353': plan_353, 'bspline': plan_bspline, 'minjerk': plan_minjerk}


# -- bad input: one rule, one ValueError ----------------------------------------------------------
@pytest.fixture(params=list(PLANNERS))
def planner(request):
    return PLANNERS[request.param]


GOOD_TIMES = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
GOOD_POSITIONS = np.arange(10.0).reshape(5, 2)


def test_rejects_decreasing_times(planner):
    with pytest.raises(
        ValueError,
        match=r'times must be strictly increasing, got times\[2\]=2.0 and times\[3\]=1.5',
    ):
        planner([0.0, 1.0, 2.0, 1.5, 4.0], GOOD_POSITIONS)


def test_rejects_equal_times(planner):
    with pytest.raises(
        ValueError,
        match=r'times must be strictly increasing, got times\[0\]=0.0 and times\[1\]=0.0',
    ):
        planner([0.0, 0.0, 2.0, 3.0, 4.0], GOOD_POSITIONS)


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_rejects_non_finite_times(planner, bad):
    with pytest.raises(ValueError, match=rf'times must be finite, got {bad} at index \(3,\)'):
        planner([0.0, 1.0, 2.0, bad, 4.0], GOOD_POSITIONS)


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_rejects_non_finite_positions(planner, bad):
    positions = GOOD_POSITIONS.copy()
    positions[2, 1] = bad
    with pytest.raises(
        ValueError, match=rf'positions must be finite, got {bad} at index \(2, 1\)'
    ):
        planner(GOOD_TIMES, positions)


def test_rejects_times_and_positions_of_different_lengths(planner):
    with pytest.raises(
        ValueError,
        match=r'times \(4,\) and positions \(5, 2\) disagree on the number of waypoints',
    ):
        planner(GOOD_TIMES[:4], GOOD_POSITIONS)


def test_rejects_times_that_are_not_a_vector(planner):
    with pytest.raises(ValueError, match=r'times must have 1 dimension\(s\), got shape \(5, 1\)'):
        planner(GOOD_TIMES[:, None], GOOD_POSITIONS)


def test_rejects_positions_that_are_not_a_matrix(planner):
    with pytest.raises(
        ValueError, match=r'positions must have shape \(n, dof\), got shape \(5,\)'
    ):
        planner(GOOD_TIMES, GOOD_POSITIONS[:, 0])


def test_rejects_positions_without_joints(planner):
    with pytest.raises(
        ValueError, match=r'positions must have at least one joint, got shape \(5, 0\)'
    ):
        planner(GOOD_TIMES, np.empty((5, 0)))


@pytest.mark.parametrize('name', ['5b5', 'bspline', 'minjerk'])
def test_rejects_a_single_waypoint(name):
    with pytest.raises(ValueError, match='need at least 2 waypoints, got n=1'):
        PLANNERS[name]([0.0], [[1.0, 2.0]])


def test_rejects_limits_that_are_not_limits(planner):
    with pytest.raises(ValueError, match='limits must be a Limits instance or None, got dict'):
        planner(GOOD_TIMES, GOOD_POSITIONS, limits={'max_velocity': 1.0})


@pytest.mark.parametrize('degree', [1, 2, 4, 6, 3.5, '3', None])
def test_5b5_rejects_bad_degree(degree):
    with pytest.raises(ValueError, match=rf'degree must be one of \(3, 5\), got {degree!r}'):
        plan_5b5(GOOD_TIMES, GOOD_POSITIONS, degree=degree)


@pytest.mark.parametrize('degree, count', [(3, 4), (3, 6), (5, 5), (5, 8)])
def test_5b5_rejects_wrong_number_of_weights(degree, count):
    expected = 5 - 3 + degree
    with pytest.raises(
        ValueError,
        match=rf'weights must have n - 3 \+ degree = {expected} entries for n=5, '
        rf'degree={degree}, got {count}',
    ):
        plan_5b5(GOOD_TIMES, GOOD_POSITIONS, degree=degree, weights=np.ones(count))


@pytest.mark.parametrize('bad', [0.0, -1.0])
def test_5b5_rejects_non_positive_weights(bad):
    weights = np.ones(7)
    weights[3] = bad
    with pytest.raises(ValueError, match=r'weights must be > 0, got \[1.0, 1.0, 1.0, ' + f'{bad}'):
        plan_5b5(GOOD_TIMES, GOOD_POSITIONS, weights=weights)


def test_5b5_rejects_non_finite_weights():
    with pytest.raises(ValueError, match=r'weights must be finite, got nan at index \(1,\)'):
        plan_5b5(GOOD_TIMES, GOOD_POSITIONS, weights=[1.0, np.nan, 1.0, 1.0, 1.0, 1.0, 1.0])


def test_5b5_rejects_weights_that_are_not_a_vector():
    with pytest.raises(
        ValueError, match=r'weights must have 1 dimension\(s\), got shape \(7, 1\)'
    ):
        plan_5b5(GOOD_TIMES, GOOD_POSITIONS, weights=np.ones((7, 1)))


@pytest.mark.parametrize('n', [2, 3])
def test_5b5_rejects_weights_without_a_nurbs_segment(n):
    with pytest.raises(
        ValueError, match=rf'weights need n >= 4 waypoints \(a NURBS middle segment\), got n={n}'
    ):
        plan_5b5(GOOD_TIMES[:n], GOOD_POSITIONS[:n], weights=np.ones(n))


def test_times_none_needs_limits(planner):
    with pytest.raises(
        ValueError, match='times=None needs limits to assign times from, got limits=None'
    ):
        planner(None, GOOD_POSITIONS)


def test_bad_input_is_reported_before_limits_are_used(planner):
    # The waypoint rules come first, whatever the limits.
    with pytest.raises(ValueError, match='positions must be finite'):
        planner(
            None,
            [[0.0, 1.0], [np.nan, 2.0], [1.0, 1.0], [2.0, 0.0]],
            limits=Limits(max_velocity=1.0),
        )


def test_an_ill_conditioned_solve_is_a_planning_error():
    times = np.array([0.0, 1.0, 1.0 + 1e-15, 2.0, 3.0])
    positions = np.array([[0.0], [1.0], [-1.0], [2.0], [0.5]])
    with pytest.raises(
        PlanningError, match=r'minjerk: the solve misses waypoint \d \(joint 0\) by'
    ):
        plan_minjerk(times, positions)
