"""The planner node's request policy, called without a node: start, takeover, limits, budgets."""

import re
from dataclasses import replace

import numpy as np
import pytest
from fivebfive_planner.core import PlanningError, State, plan_5b5
from fivebfive_planner.core.follower_contract import accepted_command
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import CommandTimeline, FollowerTimeBase, Waypoints
from fivebfive_planner.node.policy import (
    NANOSECONDS,
    ArmState,
    newest_valid,
    plan_request,
    planned_summary,
    time_base_conflict,
)
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters

MIDDLE = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
POSITIONS = MIDDLE + 0.15 * np.array([[0, 0, 0, 0, 0], [1, -1, 1, 0.5, -1], [0, 0, 0, 0, 0.0]])
TIMES = np.array([1.0, 2.5, 4.0])
NOW = 1_000 * NANOSECONDS  # the node's clock in the tests (ns)
LEAD = 0.25
NOTHING_KNOWN = ArmState()


def settings(**changes):
    values = {spec.name: spec.default for spec in PLANNER_PARAMETERS}
    values.update(changes)
    return settings_from_parameters(values)


def request(times=TIMES, positions=POSITIONS, stamp=(0, 0)):
    return Waypoints(times, positions, stamp, '', ())


def measured(positions, velocities=None):
    zeros = np.zeros_like(positions)
    return ArmState(measured=State(positions, zeros if velocities is None else velocities, zeros))


def moving_timeline(start=NOW - NANOSECONDS):
    """The follower's command: a 6 s motion at full speed that began 1 s before NOW."""
    low, high = MIDDLE - 0.6, MIDDLE + 0.6
    command = plan_5b5(None, np.array([low, high]), limits=YOUBOT.limits)
    samples = command.sample(0.05)
    timeline = make_hermite(*samples)
    return CommandTimeline(divmod(start, NANOSECONDS), timeline)


def holding_timeline(positions):
    zeros = np.zeros((2, positions.size))
    hold = make_hermite([0.0, 1.0], np.vstack([positions, positions]), zeros, zeros)
    return CommandTimeline(divmod(NOW - 5 * NANOSECONDS, NANOSECONDS), hold)


def test_newest_valid_request_is_chosen_and_exceptions_are_skipped():
    assert newest_valid([ValueError('a'), 'first', 'second', ValueError('b')]) == 2
    assert newest_valid([ValueError('a')]) is None
    assert newest_valid([]) is None


def test_a_recent_joint_state_becomes_the_start_at_time_zero():
    current = MIDDLE - 0.05
    planned = plan_request(request(), settings(), measured(current), NOW, LEAD)
    assert planned.start == 'joint_states' and planned.waypoint_count == 4
    assert planned.stamp == (0, 0) and planned.start_time is None
    np.testing.assert_allclose(planned.trajectory(0.0), current, atol=1e-12)
    np.testing.assert_allclose(planned.trajectory(TIMES), POSITIONS, atol=1e-9)


def test_without_any_state_the_first_waypoint_is_held_until_its_time():
    planned = plan_request(request(), settings(), NOTHING_KNOWN, NOW, LEAD)
    assert planned.start.startswith('first waypoint (no commanded_trajectory, no joint_states')
    held = planned.trajectory(np.linspace(0.0, TIMES[0], 11))
    np.testing.assert_allclose(held, np.broadcast_to(POSITIONS[0], held.shape), atol=1e-12)
    np.testing.assert_allclose(planned.trajectory(TIMES), POSITIONS, atol=1e-9)


def test_a_moving_arm_is_taken_over_in_its_commanded_state_at_the_takeover_time():
    arm = ArmState(timeline=moving_timeline())
    planned = plan_request(request(), settings(), arm, NOW + 1234, LEAD)
    # The first whole millisecond of the follower's timeline from now + lead on.
    takeover = NOW + round(LEAD * NANOSECONDS) + 1_000_000
    assert planned.start_time == takeover
    assert planned.stamp == divmod(takeover, NANOSECONDS)
    assert planned.start == 'commanded_trajectory (moving)'
    commanded = arm.timeline.trajectory.state(1.0 + LEAD + 0.001)
    assert np.min(np.abs(commanded.velocities)) > 0.5  # every joint really moving
    start = planned.trajectory.state(0.0)
    for got, want in zip(start, commanded):
        np.testing.assert_allclose(got, want, atol=1e-9)
    # Waypoint times count from the takeover (a zero stamp).
    np.testing.assert_allclose(
        planned.trajectory(TIMES * planned.trajectory.info['time_scale']), POSITIONS, atol=1e-9
    )
    # The follower takes it with no blend: its command is the plan from its own state.
    command = accepted_command(planned.samples, commanded, settings().acceptance_rules)
    assert command.breakpoints[1] == planned.samples.times[1]  # no blend knot
    np.testing.assert_allclose(command.state(0.0).velocities, commanded.velocities, atol=1e-9)


def test_a_stamp_keeps_the_waypoints_absolute_times_when_the_takeover_is_later():
    arm = ArmState(timeline=moving_timeline())
    stamp = NOW - NANOSECONDS // 10  # 0.1 s ago: too soon to meet
    planned = plan_request(request(stamp=divmod(stamp, NANOSECONDS)), settings(), arm, NOW, LEAD)
    takeover = NOW + round(LEAD * NANOSECONDS)
    assert planned.start_time == takeover
    shift = (takeover - stamp) / NANOSECONDS
    scale = planned.trajectory.info['time_scale']
    np.testing.assert_allclose(planned.trajectory((TIMES - shift) * scale), POSITIONS, atol=1e-9)


def test_a_first_waypoint_due_before_the_takeover_is_refused():
    arm = ArmState(timeline=moving_timeline())
    stamp = divmod(NOW - NANOSECONDS, NANOSECONDS)  # waypoint 0 due at NOW, before NOW + LEAD
    with pytest.raises(
        ValueError,
        match=r"points\[0\] is due at header\.stamp \+ 1 s = "
        r"1000\.0+ s, before the plan can start at 1000\.25",
    ):
        plan_request(request(stamp=stamp), settings(), arm, NOW, LEAD)


def test_a_holding_arm_is_started_on_receipt_from_where_it_holds():
    held = MIDDLE + 0.1
    planned = plan_request(
        request(), settings(), ArmState(timeline=holding_timeline(held)), NOW, LEAD
    )
    assert planned.stamp == (0, 0) and planned.start == 'commanded_trajectory (at rest)'
    np.testing.assert_allclose(planned.trajectory(0.0), held, atol=1e-12)
    np.testing.assert_allclose(planned.trajectory(0.0, nu=1), 0.0, atol=1e-12)


def test_a_plan_starting_at_its_first_waypoint_while_the_arm_moves_is_refused():
    arm = ArmState(timeline=moving_timeline())
    with pytest.raises(
        ValueError,
        match=r"follower would reject the plan: first point's "
        r"(position|velocity) of arm_joint_\d is .* away from the commanded state",
    ):
        plan_request(request(times=TIMES - 1.0), settings(), arm, NOW, LEAD)


@pytest.mark.parametrize('method, option', [('353', 'start_state'), ('bspline', 'start_state')])
def test_methods_without_a_moving_start_refuse_a_takeover(method, option):
    positions = np.vstack([POSITIONS, POSITIONS[1]])
    times = np.append(TIMES, 5.5)
    arm = ArmState(timeline=moving_timeline())
    with pytest.raises(ValueError, match=option):
        plan_request(request(times, positions), settings(method=method), arm, NOW, LEAD)


def test_a_stamp_too_soon_delays_a_plan_that_starts_at_its_first_waypoint():
    stamp = NOW + NANOSECONDS // 10
    planned = plan_request(
        request(times=TIMES - 1.0, stamp=divmod(stamp, NANOSECONDS)),
        settings(),
        NOTHING_KNOWN,
        NOW,
        LEAD,
    )
    assert planned.start_time == NOW + round(LEAD * NANOSECONDS)
    assert planned.start.startswith('first waypoint, 0.15 s after header.stamp')
    far = NOW + 5 * NANOSECONDS
    planned = plan_request(
        request(times=TIMES - 1.0, stamp=divmod(far, NANOSECONDS)),
        settings(),
        NOTHING_KNOWN,
        NOW,
        LEAD,
    )
    assert planned.start_time == far and planned.start == 'first waypoint'


def test_too_fast_times_are_scaled_or_rejected_by_the_limit_policy():
    fast = request(times=TIMES * 0.05)
    scaled = plan_request(fast, settings(), NOTHING_KNOWN, NOW, LEAD)
    assert scaled.trajectory.info['time_scale'] > 1
    usage = settings().limits.usage(scaled.trajectory)
    assert max(float(np.max(fraction)) for fraction in usage) <= 1 + 1e-6
    with pytest.raises(ValueError, match=r"breaks max_\w+ of 'arm_joint_\d'.*'reject'"):
        plan_request(fast, settings(limit_policy='reject'), NOTHING_KNOWN, NOW, LEAD)


def test_a_moving_takeover_is_slowed_to_the_limits_too():
    arm = ArmState(timeline=moving_timeline())
    planned = plan_request(request(times=TIMES * 0.2), settings(), arm, NOW, LEAD)
    assert planned.trajectory.info['time_scale'] > 1
    usage = settings().limits.usage(planned.trajectory)
    assert max(float(np.max(fraction)) for fraction in usage) <= 1 + 1e-6


def test_the_sample_budget_is_checked_before_sampling():
    with pytest.raises(ValueError, match=r"needs 401 points .* more than max_samples = 100"):
        plan_request(request(), settings(max_samples=100), NOTHING_KNOWN, NOW, LEAD)


def test_a_stamp_whose_plan_is_over_is_refused():
    with pytest.raises(
        ValueError,
        match=r"header\.stamp = 10\.0+ s plus the last waypoint's "
        r"time_from_start 4 s ends 6 s in the past",
    ):
        plan_request(request(stamp=(10, 0)), settings(), NOTHING_KNOWN, 20 * NANOSECONDS, LEAD)


def test_the_summary_names_the_method_and_every_peak_fraction():
    planned = plan_request(request(), settings(method='353'), measured(MIDDLE), NOW, LEAD)
    message, values = planned_summary(
        planned, request(), settings(method='353'), {'planning': 0.002}
    )
    duration, points = planned.trajectory.end_time, len(planned.samples.times)
    assert message.startswith(
        f'353: 4 waypoints, {duration:.3f} s, {points} points; peak of limit v '
    )
    assert values['planning_ms'] == '2.000' and values['start'] == 'joint_states'
    assert values['stamp'] == '0.000000000'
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
        NOTHING_KNOWN,
        NOW,
        LEAD,
    )
    grid = np.linspace(0.0, SLOW[-1], 20_001)
    assert np.all(plan.trajectory(grid) <= YOUBOT.position_upper + 1e-8)
    assert plan.trajectory.info['range_states'].size > 0
    np.testing.assert_allclose(plan.trajectory(SLOW), NEAR_THE_TOP, atol=1e-9)


def test_a_method_without_a_free_shape_that_leaves_a_range_says_so():
    with pytest.raises(PlanningError, match=r"353: the plan leaves the range of joint 1 at t = "):
        plan_request(
            request(times=SLOW, positions=NEAR_THE_TOP),
            settings(method='353'),
            NOTHING_KNOWN,
            NOW,
            LEAD,
        )


def test_the_status_reuses_the_cores_exact_usage():
    plan = plan_request(request(), settings(), NOTHING_KNOWN, NOW, LEAD)
    usage = plan.trajectory.info['limit_usage']
    _, values = planned_summary(plan, request(), settings(), {})
    assert values['peak_velocity_fraction'] == f"{usage.velocity.max():.4f}"


def test_all_zero_times_are_timed_by_the_core_and_the_status_says_how():
    plan = plan_request(request(times=None), settings(), NOTHING_KNOWN, NOW, LEAD)
    _, values = planned_summary(plan, request(times=None), settings(), {})
    assert values['timing'].startswith('time-optimal')


def test_the_followers_rules_decide_in_place_of_the_defaults():
    """A first waypoint 0.01 rad off the commanded position: fine by default, not at 0.005."""
    held = POSITIONS[0] - np.array([0.01, 0, 0, 0, 0])
    arm = ArmState(timeline=holding_timeline(held))
    at_zero = request(times=np.concatenate([[0.0], TIMES[1:]]))
    plan_request(at_zero, settings(), arm, NOW, LEAD)
    tight = replace(settings().acceptance_rules, start_tolerance=0.005)
    with pytest.raises(ValueError, match=r"would reject the plan: .*\(tolerance 0\.005 rad\)"):
        plan_request(at_zero, settings(), arm, NOW, LEAD, tight)
    loose = replace(settings().acceptance_rules, start_tolerance=0.05)
    far = ArmState(timeline=holding_timeline(POSITIONS[0] - np.array([0.03, 0, 0, 0, 0])))
    with pytest.raises(ValueError, match=r"\(tolerance 0\.02 rad\)"):
        plan_request(at_zero, settings(), far, NOW, LEAD)
    plan_request(at_zero, settings(), far, NOW, LEAD, loose)


@pytest.mark.parametrize(
    'stamps, factor, uses_sim_time, expected',
    [
        ('simulated', 0.0, True, None),
        ('simulated', 1.0, True, None),
        ('system', 1.0, False, None),
        ('simulated', 0.0, False, r"stamps with simulated time .* use_sim_time:=true"),
        ('system', 1.0, True, r"uses simulated time \(use_sim_time\) and the follower stamps"),
        ('system', 0.0, False, r"real_time_factor 0 but stamps with its system clock"),
        ('system', 2.5, False, r"real_time_factor 2.5 but stamps with its system clock"),
    ],
)
def test_a_follower_on_another_time_base_is_named_with_the_fix(
    stamps, factor, uses_sim_time, expected
):
    conflict = time_base_conflict(FollowerTimeBase(stamps, factor), uses_sim_time)
    if expected is None:
        assert conflict is None
    else:
        assert re.search(expected, conflict), conflict


def test_a_follower_that_states_no_time_base_is_taken_at_its_word():
    assert time_base_conflict(None, uses_sim_time=False) is None
    assert time_base_conflict(None, uses_sim_time=True) is None
