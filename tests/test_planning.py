"""The planner node's request policy, called without a node: start, hold, limits, budgets."""

import numpy as np
import pytest
from fivebfive_planner.conversions import Waypoints
from fivebfive_planner.core import PlanningError
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.planner_settings import PLANNER_PARAMETERS, settings_from_parameters
from fivebfive_planner.planning import plan_request, planned_summary

MIDDLE = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
POSITIONS = MIDDLE + 0.15 * np.array([[0, 0, 0, 0, 0], [1, -1, 1, 0.5, -1], [0, 0, 0, 0, 0.0]])
TIMES = np.array([1.0, 2.5, 4.0])


def settings(**changes):
    values = {spec.name: spec.default for spec in PLANNER_PARAMETERS}
    values.update(changes)
    return settings_from_parameters(values)


def request(times=TIMES, positions=POSITIONS, stamp=(0, 0)):
    return Waypoints(times, positions, stamp, '', ())


def test_a_recent_current_position_becomes_the_start_at_time_zero():
    current = MIDDLE - 0.05
    plan = plan_request(request(), settings(), current, now=0.0)
    assert plan.start == 'joint_states' and plan.waypoint_count == 4
    np.testing.assert_allclose(plan.trajectory(0.0), current, atol=1e-12)
    np.testing.assert_allclose(plan.trajectory(TIMES), POSITIONS, atol=1e-9)


def test_without_a_current_position_the_first_waypoint_is_held_until_its_time():
    plan = plan_request(request(), settings(), None, now=0.0)
    assert plan.start.startswith('first waypoint (no joint_states')
    held = plan.trajectory(np.linspace(0.0, TIMES[0], 11))
    np.testing.assert_allclose(held, np.broadcast_to(POSITIONS[0], held.shape), atol=1e-12)
    np.testing.assert_allclose(plan.trajectory(TIMES), POSITIONS, atol=1e-9)


def test_too_fast_times_are_scaled_or_rejected_by_the_limit_policy():
    fast = request(times=TIMES * 0.05)
    scaled = plan_request(fast, settings(), None, now=0.0)
    assert scaled.trajectory.info['time_scale'] > 1
    usage = settings().limits.usage(scaled.trajectory)
    assert max(float(np.max(fraction)) for fraction in usage) <= 1 + 1e-6
    with pytest.raises(ValueError, match=r"breaks max_\w+ of 'arm_joint_\d'.*'reject'"):
        plan_request(fast, settings(limit_policy='reject'), None, now=0.0)


def test_the_sample_budget_is_checked_before_sampling():
    with pytest.raises(ValueError, match=r"needs 401 points .* more than max_samples = 100"):
        plan_request(request(), settings(max_samples=100), None, now=0.0)


def test_a_stamp_whose_plan_is_over_is_refused():
    with pytest.raises(ValueError, match=r"header\.stamp = 10\.0+ s plus the plan's 4 s ends"):
        plan_request(request(stamp=(10, 0)), settings(), None, now=20.0)
    plan_request(request(stamp=(10, 0)), settings(), None, now=12.0)


def test_the_summary_names_the_method_and_every_peak_fraction():
    plan = plan_request(request(), settings(method='353'), MIDDLE, now=0.0)
    message, values = planned_summary(plan, request(), settings(method='353'), {'planning': 0.002})
    duration, points = plan.trajectory.end_time, len(plan.samples.times)
    assert message.startswith(
        f'353: 4 waypoints, {duration:.3f} s, {points} points; peak of limit v '
    )
    assert values['planning_ms'] == '2.000' and values['start'] == 'joint_states'
    assert 'nurbs_degree' not in values
    for kind in ('velocity', 'acceleration', 'jerk'):
        assert 0 < float(values[f'peak_{kind}_fraction']) <= 1
        assert len(values[f'peak_{kind}_fraction_per_joint'].split()) == 5


# Waypoints whose default spline bulges over joint 2's upper range end between them.
NEAR_THE_TOP = np.array(
    [
        MIDDLE,
        np.where(np.arange(5) == 1, YOUBOT.position_upper - 0.01, MIDDLE),
        np.where(np.arange(5) == 1, YOUBOT.position_upper - 0.3, MIDDLE),
        np.where(np.arange(5) == 1, YOUBOT.position_upper - 0.01, MIDDLE),
        MIDDLE,
    ]
)
SLOW = np.array([0.0, 4.0, 8.0, 12.0, 16.0])


@pytest.mark.parametrize('limit_policy', ['scale', 'reject'])
def test_5b5_plans_waypoints_near_a_range_end_inside_the_range(limit_policy):
    plan = plan_request(
        request(times=SLOW, positions=NEAR_THE_TOP),
        settings(limit_policy=limit_policy),
        None,
        now=0.0,
    )
    grid = np.linspace(0.0, SLOW[-1], 20_001)
    assert np.all(plan.trajectory(grid) <= YOUBOT.position_upper + 1e-8)
    assert plan.trajectory.info['range_states'].size > 0
    np.testing.assert_allclose(plan.trajectory(SLOW), NEAR_THE_TOP, atol=1e-9)


def test_a_method_without_a_free_shape_that_leaves_a_range_says_so():
    with pytest.raises(PlanningError, match=r"353: the plan leaves the range of joint 1 at t = "):
        plan_request(
            request(times=SLOW, positions=NEAR_THE_TOP), settings(method='353'), None, now=0.0
        )


def test_the_status_reuses_the_cores_exact_usage():
    plan = plan_request(request(), settings(), None, now=0.0)
    usage = plan.trajectory.info['limit_usage']
    _, values = planned_summary(plan, request(), settings(), {})
    assert values['peak_velocity_fraction'] == f"{usage.velocity.max():.4f}"


def test_all_zero_times_are_timed_by_the_core_and_the_status_says_how():
    plan = plan_request(request(times=None), settings(), None, now=0.0)
    _, values = planned_summary(plan, request(times=None), settings(), {})
    assert values['timing'].startswith('time-optimal')
