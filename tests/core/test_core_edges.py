"""Edge cases found in review: extreme durations, a vanishing denominator, comparing limits."""

import numpy as np
import pytest
from fivebfive_planner.core import Limits, PlanningError, Trajectory, quintic_segment
from scipy.interpolate import PPoly


@pytest.mark.parametrize('duration', [1e-70, 1e70])
def test_quintic_with_a_duration_beyond_floating_point_is_a_planning_error(duration):
    with pytest.raises(PlanningError, match='too extreme'):
        quintic_segment(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, duration)


def test_rational_trajectory_needs_a_positive_denominator():
    breakpoints = np.array([0.0, 1.0])
    numerator = PPoly(np.array([[1.0], [0.0]])[:, :, None], breakpoints)
    crossing = PPoly(np.array([[-2.0], [1.0]]), breakpoints)  # 1 - 2t: zero at t = 0.5
    with pytest.raises(ValueError, match=r'denominator must stay > 0.*0\.5'):
        Trajectory.from_ppoly(numerator, crossing)


def test_limits_compare_by_value_and_are_not_hashable():
    assert Limits([1.0, 2.0], 3.0) == Limits(np.array([1.0, 2.0]), 3.0)
    assert Limits([1.0, 2.0]) != Limits([1.0, 3.0])
    assert Limits(1.0) != Limits(None, 1.0)
    with pytest.raises(TypeError):
        hash(Limits(1.0))
