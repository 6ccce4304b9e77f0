"""Limits: uniform slow-down to the smallest sufficient factor, times from limits, validation."""

import dataclasses
from functools import partial

import numpy as np
import pytest
from fivebfive_planner.core import (
    Limits,
    LimitUsage,
    plan_5b5,
    plan_353,
    plan_bspline,
    plan_minjerk,
)
from fivebfive_planner.core.kinematics import YOUBOT
from waypoint_sets import random_waypoints

DENSE_SAMPLES = 20_000
RESPECTED = 1e-6  # a peak may exceed its limit by this much, relative
REACHED = 1e-4  # the tightest limit is met to within this, relative (sampled peaks sit just below)

PLANNERS = {
    '5b5 degree 3': partial(plan_5b5, degree=3),
    '5b5 degree 5': plan_5b5,
    # For 6 waypoints: n - 3 + degree weights.
    '5b5 weighted': partial(plan_5b5, weights=[0.5, 2.0, 1.0, 3.0, 0.4, 1.5, 0.8, 2.5]),
    '353': plan_353,
    'bspline': plan_bspline,
    'minjerk': plan_minjerk,
}
LIMIT_SETS = {
    'velocity': Limits(max_velocity=YOUBOT.max_velocity),
    'acceleration': Limits(max_acceleration=YOUBOT.max_acceleration),
    'jerk': Limits(max_jerk=YOUBOT.max_jerk),
    'all': Limits(YOUBOT.max_velocity, YOUBOT.max_acceleration, YOUBOT.max_jerk),
}


def sampled_usage(trajectory, limits):
    """Peak |q^(nu)| / limit per limited derivative, on a dense grid and around every breakpoint.

    The grid is uniform, plus both sides of every breakpoint (acceleration and jerk may jump
    there). Independent of the core's peak search.
    """
    grid = np.linspace(trajectory.start_time, trajectory.end_time, DENSE_SAMPLES)
    usage = {}
    for name, nu in (('max_velocity', 1), ('max_acceleration', 2), ('max_jerk', 3)):
        limit = getattr(limits, name)
        if limit is None:
            continue
        peak = np.max(
            np.abs(
                np.concatenate(
                    [
                        trajectory(grid, nu),
                        trajectory(trajectory.breakpoints, nu),
                        trajectory.one_sided(trajectory.breakpoints, nu, 'left'),
                    ]
                )
            ),
            axis=0,
        )
        usage[name] = peak / limit
    return usage


def assert_within_limits_and_tight(trajectory, limits):
    usage = sampled_usage(trajectory, limits)
    for name, ratio in usage.items():
        assert np.max(ratio) <= 1 + RESPECTED, f"{name} broken: {np.max(ratio):.9f} of the limit"
    tightest = max(np.max(ratio) for ratio in usage.values())
    assert tightest >= 1 - REACHED, (
        f"no limit is reached (tightest {tightest:.6f}): not the smallest factor"
    )


def fast_waypoints(rng, n):
    """Waypoints far too fast for the youBot: 0.05-0.2 s per interval over rad-sized steps."""
    _, positions = random_waypoints(rng, n)
    times = 0.3 + np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.2, n - 1))])
    return times, positions


def scale_needed(trajectory, limits):
    """S = max(v / v_max, sqrt(a / a_max), cbrt(j / j_max)) of ``trajectory``.

    From dense samples.
    """
    usage = sampled_usage(trajectory, limits)
    powers = {'max_velocity': 1, 'max_acceleration': 2, 'max_jerk': 3}
    return max(np.max(ratio) ** (1 / powers[name]) for name, ratio in usage.items())


# -- given times ---------------------------------------------------------------------------------
@pytest.mark.parametrize('limit_name', list(LIMIT_SETS))
@pytest.mark.parametrize('planner_name', list(PLANNERS))
def test_too_fast_times_are_slowed_uniformly_to_the_tightest_limit(rng, planner_name, limit_name):
    planner, limits = PLANNERS[planner_name], LIMIT_SETS[limit_name]
    times, positions = fast_waypoints(rng, 6)
    unlimited = planner(times, positions)
    trajectory = planner(times, positions, limits=limits)
    scale = trajectory.info['time_scale']
    assert scale > 1
    # Uniformly: the plan for the stretched times, same start.
    assert scale == pytest.approx(scale_needed(unlimited, limits), rel=10 * REACHED)
    assert trajectory.start_time == times[0]
    assert trajectory.duration == pytest.approx(scale * (times[-1] - times[0]), rel=1e-12)
    stretched = planner(times[0] + scale * (times - times[0]), positions)
    t = np.linspace(trajectory.start_time, trajectory.end_time, 501)
    for nu in range(4):
        np.testing.assert_allclose(trajectory(t, nu), stretched(t, nu), rtol=1e-9, atol=1e-9)
        # ... which is the unlimited plan in slow motion.
        np.testing.assert_allclose(
            trajectory(t, nu) * scale**nu,
            unlimited(times[0] + (t - times[0]) / scale, nu),
            rtol=1e-7,
            atol=1e-7 * scale**nu,
        )
    assert_within_limits_and_tight(trajectory, limits)


@pytest.mark.parametrize('planner_name', list(PLANNERS))
def test_the_reported_usage_after_a_stretch_is_the_measured_one(rng, planner_name):
    # The usage of a stretched plan follows from the unstretched one (v / s, a / s^2, j / s^3);
    # what the plan reports must be what its peaks say.
    times, positions = fast_waypoints(rng, 6)
    # Only 5-B-5 of degree 5 keeps the ranges.
    limits = YOUBOT.limits
    if planner_name != '5b5 degree 5':
        limits = Limits(YOUBOT.max_velocity, YOUBOT.max_acceleration, YOUBOT.max_jerk)
    for trajectory in (
        PLANNERS[planner_name](times, positions, limits=limits),
        PLANNERS[planner_name](None, positions, limits=limits),
    ):
        reported, measured = trajectory.info['limit_usage'], limits.usage(trajectory)
        for field in LimitUsage._fields:
            np.testing.assert_allclose(
                getattr(reported, field), getattr(measured, field), rtol=1e-9
            )
        assert reported.scale_factor() <= 1.0


@pytest.mark.parametrize('planner_name', list(PLANNERS))
def test_slow_enough_times_are_left_alone(rng, planner_name):
    planner = PLANNERS[planner_name]
    _, positions = random_waypoints(rng, 6)
    times = np.arange(6) * 20.0  # 20 s per interval: far inside the youBot's limits
    trajectory = planner(times, positions, limits=LIMIT_SETS['all'])
    assert trajectory.info['time_scale'] == 1.0
    t = np.linspace(0.0, 100.0, 301)
    for nu in range(4):
        np.testing.assert_array_equal(trajectory(t, nu), planner(times, positions)(t, nu))
    usage = sampled_usage(trajectory, LIMIT_SETS['all'])
    assert max(np.max(ratio) for ratio in usage.values()) < 0.5


def test_a_motion_that_does_not_move_is_left_alone():
    positions = np.tile([0.1, 0.2, 0.3, 0.4, 0.5], (4, 1))
    trajectory = plan_5b5([0.0, 0.1, 0.2, 0.3], positions, limits=LIMIT_SETS['all'])
    assert trajectory.info['time_scale'] == 1.0
    np.testing.assert_allclose(
        trajectory(np.linspace(0, 0.3, 31)), np.tile(positions[0], (31, 1)), atol=1e-15
    )


def test_without_limits_the_time_scale_is_one(rng):
    times, positions = fast_waypoints(rng, 5)
    assert plan_5b5(times, positions).info['time_scale'] == 1.0


# -- times from limits ----------------------------------------------------------------------------
@pytest.mark.parametrize('limit_name', list(LIMIT_SETS))
@pytest.mark.parametrize('planner_name', list(PLANNERS))
def test_times_none_are_timed_and_meet_the_tightest_limit(rng, planner_name, limit_name):
    planner, limits = PLANNERS[planner_name], LIMIT_SETS[limit_name]
    _, positions = random_waypoints(rng, 6)
    trajectory = planner(None, positions, limits=limits)
    assert trajectory.start_time == 0.0 and trajectory.duration > 0
    # The waypoint times are the breakpoints of every planner here: it passes them in order.
    np.testing.assert_allclose(trajectory(trajectory.breakpoints), positions, rtol=0, atol=1e-10)
    assert_within_limits_and_tight(trajectory, limits)
    # ... and no slower than the assigned times scaled uniformly onto the limits.
    assigned = limits.assign_times(positions)
    uniform = assigned[-1] * limits.scale_factor(planner(assigned, positions))
    assert trajectory.duration <= uniform * (1 + 1e-6)
    assert trajectory.info['timing']['method']


def test_times_none_copes_with_a_repeated_waypoint(rng):
    _, positions = random_waypoints(rng, 5)
    positions[2] = positions[1]
    trajectory = plan_5b5(None, positions, limits=LIMIT_SETS['all'])
    assert np.all(np.diff(trajectory.breakpoints) > 0)
    np.testing.assert_allclose(trajectory(trajectory.breakpoints), positions, rtol=0, atol=1e-10)
    assert_within_limits_and_tight(trajectory, LIMIT_SETS['all'])


def test_assign_times_gives_each_interval_the_rest_to_rest_quintic_time():
    positions = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 5.0]])
    # The rest-to-rest quintic over D in T peaks at 15/8 D/T, 10/sqrt(3) D/T^2 and 60 D/T^3
    # (derived in test_metrics); the joint that needs longest sets each interval.
    by_velocity = Limits(max_velocity=[1.0, 2.0]).assign_times(positions)
    np.testing.assert_allclose(by_velocity, np.cumsum([0.0, 15 / 8, 15 / 8 * 4 / 2]))
    by_acceleration = Limits(max_acceleration=[1.0, 2.0]).assign_times(positions)
    np.testing.assert_allclose(
        by_acceleration,
        np.cumsum([0.0, np.sqrt(10 / np.sqrt(3)), np.sqrt(10 / np.sqrt(3) * 4 / 2)]),
    )
    by_jerk = Limits(max_jerk=[1.0, 2.0]).assign_times(positions)
    np.testing.assert_allclose(by_jerk, np.cumsum([0.0, np.cbrt(60.0), np.cbrt(60 * 4 / 2)]))
    # Each interval satisfies every limit: the longest of the three.
    combined = Limits([1.0, 2.0], [1.0, 2.0], [1.0, 2.0]).assign_times(positions)
    np.testing.assert_allclose(
        np.diff(combined),
        np.max([np.diff(by_velocity), np.diff(by_acceleration), np.diff(by_jerk)], axis=0),
    )
    # A repeated waypoint still gets a positive interval (1 ms).
    assert np.diff(Limits(max_velocity=1.0).assign_times(np.zeros((2, 2))))[0] == pytest.approx(
        1e-3
    )


def test_scalar_limits_apply_to_every_joint(rng):
    times, positions = fast_waypoints(rng, 5)
    scalar = plan_minjerk(times, positions, limits=Limits(max_velocity=1.2))
    vector = plan_minjerk(times, positions, limits=Limits(max_velocity=np.full(5, 1.2)))
    assert scalar.info['time_scale'] == vector.info['time_scale']


# -- Limits itself --------------------------------------------------------------------------------
def test_usage_is_peak_over_limit_per_joint(rng):
    times, positions = fast_waypoints(rng, 5)
    trajectory = plan_minjerk(times, positions)
    limits = Limits(max_velocity=YOUBOT.max_velocity, max_jerk=YOUBOT.max_jerk)
    usage = limits.usage(trajectory)
    assert isinstance(usage, LimitUsage)
    sampled = sampled_usage(trajectory, limits)
    np.testing.assert_allclose(usage.velocity, sampled['max_velocity'], rtol=1e-6)
    np.testing.assert_allclose(usage.jerk, sampled['max_jerk'], rtol=1e-6)
    np.testing.assert_array_equal(usage.acceleration, np.zeros(5))
    assert limits.scale_factor(trajectory) == pytest.approx(
        max(np.max(usage.velocity), np.cbrt(np.max(usage.jerk))), rel=1e-12
    )


def test_limits_are_frozen_and_read_only():
    limits = Limits(max_velocity=[1.0, 2.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        limits.max_velocity = np.ones(2)
    with pytest.raises(ValueError, match='read-only'):
        limits.max_velocity[0] = 5.0


def test_limits_copy_the_callers_array():
    velocity = np.array([1.0, 2.0])
    limits = Limits(max_velocity=velocity)
    velocity[0] = 7.0  # the caller's array stays the caller's: writable, not shared
    np.testing.assert_array_equal(limits.max_velocity, [1.0, 2.0])


@pytest.mark.parametrize('name', ['max_velocity', 'max_acceleration', 'max_jerk'])
@pytest.mark.parametrize('bad', [0.0, -1.0])
def test_limits_must_be_positive(name, bad):
    with pytest.raises(ValueError, match=rf'limits.{name} must be > 0, got \[1.0, {bad}\]'):
        Limits(**{name: [1.0, bad]})


@pytest.mark.parametrize('name', ['max_velocity', 'max_acceleration', 'max_jerk'])
@pytest.mark.parametrize('bad', [np.nan, np.inf])
def test_limits_must_be_finite(name, bad):
    with pytest.raises(
        ValueError, match=rf'limits.{name} must be finite, got {bad} at index \(1,\)'
    ):
        Limits(**{name: [1.0, bad, 2.0]})


def test_limits_must_be_a_scalar_or_a_vector():
    with pytest.raises(
        ValueError, match=r'limits.max_jerk must be a scalar or shape \(dof,\), got shape \(2, 2\)'
    ):
        Limits(max_jerk=np.ones((2, 2)))


@pytest.mark.parametrize('times', ['given', None])
def test_limits_must_match_the_number_of_joints(rng, times):
    given, positions = random_waypoints(rng, 4)
    with pytest.raises(
        ValueError, match='limits.max_acceleration has 3 entries but the waypoints have 5 joints'
    ):
        plan_5b5(
            given if times else None, positions, limits=Limits(max_acceleration=[1.0, 2.0, 3.0])
        )


def test_times_none_needs_a_limit_that_is_set(rng):
    _, positions = random_waypoints(rng, 4)
    with pytest.raises(
        ValueError,
        match=r'times=None needs at least one limit to assign times from, got Limits\(\)',
    ):
        plan_5b5(None, positions, limits=Limits())


def test_times_none_without_limits(rng):
    _, positions = random_waypoints(rng, 4)
    with pytest.raises(
        ValueError, match='times=None needs limits to assign times from, got limits=None'
    ):
        plan_minjerk(None, positions)


# -- a joint without a range beside ranged ones ---------------------------------------------------
def ranges_with_a_free_joint(free):
    """The youBot's ranges with joint ``free`` unranged (-inf, inf), as a continuous joint is."""
    lower, upper = YOUBOT.position_lower.copy(), YOUBOT.position_upper.copy()
    lower[free], upper[free] = -np.inf, np.inf
    return lower, upper


@pytest.mark.parametrize('times', ['given', None])
def test_a_joint_without_a_range_moves_freely_and_the_others_keep_theirs(rng, times):
    # 5-B-5 of degree 5: the planner that keeps ranges through its shape, so they take part.
    free = 2
    lower, upper = ranges_with_a_free_joint(free)
    given, positions = random_waypoints(rng, 6)
    # The free joint turns several times round, far beyond any range the others have.
    positions[:, free] = np.linspace(0.0, 4 * np.pi, 6) * rng.choice([-1.0, 1.0])
    limits = Limits(YOUBOT.max_velocity, YOUBOT.max_acceleration, YOUBOT.max_jerk, lower, upper)
    trajectory = plan_5b5(given if times else None, positions, limits=limits)
    assert limits.range_excess(trajectory) is None
    grid = np.linspace(trajectory.start_time, trajectory.end_time, DENSE_SAMPLES)
    sampled = trajectory(grid)
    ranged = np.arange(5) != free
    assert np.all(sampled[:, ranged] >= lower[ranged] - 1e-8)
    assert np.all(sampled[:, ranged] <= upper[ranged] + 1e-8)
    assert np.ptp(sampled[:, free]) >= 4 * np.pi - 1e-9
    usage = sampled_usage(trajectory, limits)
    assert all(np.max(ratio) <= 1 + RESPECTED for ratio in usage.values()), usage


def test_a_joint_without_a_range_is_reported_as_minus_and_plus_infinity():
    lower, upper = ranges_with_a_free_joint(0)
    limits = Limits(position_lower=lower, position_upper=upper)
    assert limits.position_lower[0] == -np.inf and limits.position_upper[0] == np.inf
    low, high = limits.ranges_for_dof(5)
    assert np.all(np.isfinite(low)) and np.all(np.isfinite(high)), "finite stand-ins"
    assert low[0] < -1e100 < 1e100 < high[0]
    np.testing.assert_array_equal(low[1:], YOUBOT.position_lower[1:])


@pytest.mark.parametrize(
    'lower, upper', [(-np.inf, 1.0), (-1.0, np.inf)], ids=['no lower end', 'no upper end']
)
def test_a_range_has_two_finite_ends_or_none(lower, upper):
    with pytest.raises(
        ValueError,
        match=r"limits.position_lower and position_upper of joint 1 must both be finite or be "
        r"-inf and inf \(no range\), got \[",
    ):
        Limits(position_lower=[-1.0, lower], position_upper=[1.0, upper])


@pytest.mark.parametrize('name', ['position_lower', 'position_upper'])
def test_a_range_end_must_not_be_nan(name):
    values = {'position_lower': [-1.0, -1.0], 'position_upper': [1.0, 1.0]}
    values[name] = [-1.0 if name == 'position_lower' else 1.0, np.nan]
    message = rf"limits.{name} must not be NaN, got nan at index \(1,\)"
    with pytest.raises(ValueError, match=message):
        Limits(**values)
