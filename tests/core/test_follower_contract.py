"""The follower contract as pure functions: the command, and one rejection per rule."""

from unittest import mock

import numpy as np
import pytest
from fivebfive_planner.core import Samples, State, follower_contract, plan_5b5, quintic_segment
from fivebfive_planner.core.follower_contract import (
    BLEND_TIME,
    AcceptanceRules,
    accepted_command,
    check_acceptance,
    check_limits,
)
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.core.kinematics import YOUBOT
from hypothesis import example, given, settings
from hypothesis import strategies as st

RULES = AcceptanceRules(
    YOUBOT.position_lower,
    YOUBOT.position_upper,
    YOUBOT.max_velocity,
    joint_names=YOUBOT.joint_names,
)
CANDLE = YOUBOT.candle_positions
AT_REST = State(CANDLE, np.zeros(5), np.zeros(5))


def move(start, goal, duration, period=0.01):
    return quintic_segment(start, 0.0, 0.0, goal, 0.0, 0.0, duration).sample(period)


def test_a_continuous_trajectory_is_its_own_hermite_interpolant():
    samples = move(CANDLE, CANDLE + 0.3, 2.0)
    command = accepted_command(samples, AT_REST, RULES)
    t = np.linspace(0.0, 2.0, 777)
    exact = quintic_segment(CANDLE, 0.0, 0.0, CANDLE + 0.3, 0.0, 0.0, 2.0)
    for nu in range(3):
        np.testing.assert_allclose(command(t, nu), exact(t, nu), atol=1e-9)


def test_a_moving_start_is_taken_over_without_a_jump():
    """The planner's replanning case: the first sample is the commanded state, moving."""
    running = quintic_segment(CANDLE, 0.0, 0.0, CANDLE + 0.6, 0.0, 0.0, 3.0)
    current = running.state(1.4)
    assert np.abs(current.velocities).max() > 0.2
    replan = quintic_segment(*current, CANDLE - 0.2, 0.0, 0.0, 4.0).sample(0.01)
    command = accepted_command(replan, current, RULES)
    for got, expected in zip(command.state(0.0), current):
        np.testing.assert_allclose(got, expected, atol=1e-12)


def test_the_command_comes_to_rest_at_the_last_sample():
    samples = move(CANDLE, CANDLE + 0.3, 2.0)
    samples.velocities[-1] = 0.04  # within start_velocity_tolerance
    samples.accelerations[-1] = 3.0
    command = accepted_command(samples, AT_REST, RULES)
    end = command.state(command.end_time)
    np.testing.assert_allclose(end.velocities, 0.0, atol=1e-12)
    np.testing.assert_allclose(end.accelerations, 0.0, atol=1e-9)


def test_a_small_offset_is_blended_out():
    samples = move(CANDLE + 0.01, CANDLE + 0.3, 2.0)
    command = accepted_command(samples, AT_REST, RULES)
    np.testing.assert_allclose(command(0.0), CANDLE, atol=1e-12)
    np.testing.assert_allclose(command(BLEND_TIME), samples.positions[25], atol=1e-12)


def test_a_single_sample_is_reached_and_held():
    target = Samples(np.array([0.0]), (CANDLE + 0.01)[None], None, None)
    command = accepted_command(target, AT_REST, RULES)
    np.testing.assert_allclose(command(0.0), CANDLE, atol=1e-12)
    np.testing.assert_allclose(command(100.0), CANDLE + 0.01, atol=1e-12)
    later = target._replace(times=np.array([0.5]))
    np.testing.assert_allclose(accepted_command(later, AT_REST, RULES)(0.5), CANDLE + 0.01)


def rejected(samples, match, current=AT_REST, rules=RULES):
    with pytest.raises(ValueError, match=match):
        accepted_command(samples, current, rules)


def test_one_rejection_per_rule():
    good = move(CANDLE, CANDLE + 0.3, 2.0)
    rejected(good._replace(times=good.times[:0]), 'times must hold at least one sample')
    rejected(
        good,
        'times has 201 points, more than max_points = 100',
        rules=AcceptanceRules(**{**vars(RULES), 'max_points': 100}),
    )
    rejected(good._replace(times=good.times - 0.5), r'times must be >= 0 .* times\[0\]=-0.5')
    reversed_times = good.times.copy()
    reversed_times[3] = reversed_times[2]
    rejected(good._replace(times=reversed_times), r'strictly increasing, got times\[2\]')
    rejected(
        good._replace(times=good.times * 2000), r'times\[200\] = 4000.0 s is beyond max_duration'
    )
    rejected(
        good._replace(positions=good.positions[:, :4]), r'positions must have shape \(201, 5\)'
    )
    rejected(good._replace(velocities=good.velocities[:3]), 'velocities must have shape')
    moving_end = good.velocities.copy()
    moving_end[-1, 2] = 0.5
    rejected(good._replace(velocities=moving_end), "last point's velocity of arm_joint_3 is 0.5")
    rejected(
        good,
        r"first point's position of arm_joint_2 is -0.1000 rad away",
        current=AT_REST._replace(positions=CANDLE + [0, 0.1, 0, 0, 0]),
    )
    rejected(
        good,
        r"first point's velocity of arm_joint_1 is -0.2000 rad/s away",
        current=AT_REST._replace(velocities=np.array([0.2, 0, 0, 0, 0])),
    )
    rejected(
        good,
        r'current.velocities has shape \(3,\), expected \(5,\)',
        current=AT_REST._replace(velocities=np.zeros(3)),
    )
    beyond = CANDLE.copy()
    beyond[3] = YOUBOT.position_upper[3] + 0.05
    rejected(move(CANDLE, beyond, 4.0), 'position of arm_joint_4 reaches .* outside its limits')
    rejected(move(CANDLE, CANDLE + [1.0, 0, 0, 0, 0], 0.5), 'velocity of arm_joint_1 reaches')


def test_the_acceleration_limit_when_given():
    quick = move(CANDLE, CANDLE + [0, 0.3, 0, 0, 0], 1.0)  # 10/sqrt(3) 0.3 = 1.73 rad/s^2
    accepted_command(quick, AT_REST, RULES)  # no acceleration limit: accepted
    limited = AcceptanceRules(**{**vars(RULES), 'max_acceleration': YOUBOT.max_acceleration})
    rejected(quick, r'acceleration of arm_joint_2 reaches -?1.73\d\d rad/s\^2', rules=limited)
    accepted_command(move(CANDLE, CANDLE + [0, 0.3, 0, 0, 0], 1.5), AT_REST, limited)
    with pytest.raises(ValueError, match='max_acceleration must be 5 values > 0'):
        AcceptanceRules(**{**vars(RULES), 'max_acceleration': [1.0, 0.0, 1.0, 1.0, 1.0]})


@pytest.mark.parametrize('start', [0.0, 0.5], ids=['blended start', 'connected start'])
@pytest.mark.parametrize('field', ['velocities', 'accelerations'])
@pytest.mark.parametrize('value', [1e308, -1e308, 1.7e308])
def test_huge_finite_samples_that_overflow_the_command_are_refused(start, field, value):
    """Huge samples that overflow the command to nan are refused, without a warning.

    Found by the bridge's fuzz test: the interpolant's coefficients overflowed to nan, which
    compares false with every bound, and the arm was commanded nan.
    """
    samples = move(CANDLE, CANDLE, 1.0, 0.05)
    samples = Samples(samples.times * (1 - start) + start, *samples[1:])
    getattr(samples, field)[10, 2] = value
    with pytest.raises(ValueError, match=r"arm_joint_3 reaches (nan|-?inf)"):
        with np.errstate(all='raise'):  # and without an overflow warning
            accepted_command(samples, AT_REST, RULES)


def test_the_limit_check_finds_a_peak_between_samples():
    # Two samples, the quintic between them peaks at 15/8 D/T = 1.875 rad/s.
    samples = Samples(
        np.array([0.0, 1.0]), np.stack([CANDLE, CANDLE + [1.0, 0, 0, 0, 0]]), None, None
    )
    with pytest.raises(
        ValueError, match=r'velocity of arm_joint_1 reaches 1.8750 rad/s at t = 0.500'
    ):
        accepted_command(samples, AT_REST, RULES)
    check_limits(quintic_segment(CANDLE, 0, 0, CANDLE + 0.1, 0, 0, 1.0), RULES)


@pytest.mark.parametrize(
    'changes, match',
    [
        ({'position_lower': [0.0] * 4}, r'must have one shape \(dof,\)'),
        ({'position_lower': YOUBOT.position_upper + 1}, r'position_lower\[0\] = .* is above'),
        ({'max_velocity': [0.0] * 5}, 'max_velocity must be > 0'),
        ({'start_tolerance': np.nan}, 'start_tolerance must be finite and > 0'),
        ({'max_duration': 0.0}, 'max_duration must be finite and > 0'),
        ({'max_points': 0}, 'max_points must be >= 1'),
        ({'joint_names': ('a', 'b')}, 'joint_names has 2 names for 5 joints'),
    ],
)
def test_rules_are_checked(changes, match):
    with pytest.raises(ValueError, match=match):
        AcceptanceRules(**{**vars(RULES), **changes})


def test_rules_are_read_only_and_default_their_names():
    rules = AcceptanceRules([0.0, -1.0], [1.0, 1.0], [2.0, 2.0])
    assert rules.joint_names == ('joint 0', 'joint 1') and rules.dof == 2
    with pytest.raises(ValueError):
        rules.max_velocity[0] = 5.0


LIMITED = AcceptanceRules(**{**vars(RULES), 'max_acceleration': YOUBOT.max_acceleration})


def _verdict(check, *args):
    try:
        check(*args)
    except ValueError as error:
        return str(error)
    return None


@settings(max_examples=150, deadline=None)
@given(
    goal=st.lists(st.floats(-1.2, 1.2), min_size=5, max_size=5),
    duration=st.floats(0.4, 4.0),
    period=st.sampled_from([0.001, 0.01, 0.1]),
    start=st.sampled_from([0.0, 0.3]),
    offset=st.floats(-0.015, 0.015),
)
def test_the_hull_screen_never_changes_a_verdict(goal, duration, period, start, offset):
    """Moves near every limit, blended and connected starts: the verdict of the exact search alone.

    The screen (hermite_within) may only save work; check_acceptance says what accepted_command
    says.
    """
    goal = np.clip(CANDLE + goal, YOUBOT.position_lower, YOUBOT.position_upper)
    samples = move(CANDLE, goal, duration, period)
    samples = Samples(samples.times + start, *samples[1:])
    current = State(CANDLE + offset, np.zeros(5), np.zeros(5))
    for rules in (RULES, LIMITED):
        verdict = _verdict(accepted_command, samples, current, rules)
        assert _verdict(check_acceptance, samples, current, rules) == verdict
        with mock.patch.object(follower_contract, 'hermite_within', return_value=False):
            assert _verdict(accepted_command, samples, current, rules) == verdict


def test_a_refusal_by_the_exact_search_names_the_same_excess():
    """Past the hull, the exact search decides, and its message names the worst excess."""
    quick = move(CANDLE, CANDLE + [0, 0.3, 0, 0, 0], 1.0)
    message = _verdict(check_acceptance, quick, AT_REST, LIMITED)
    assert message == _verdict(check_limits, make_hermite(*quick), LIMITED)
    assert 'acceleration of arm_joint_2 reaches' in message


@pytest.mark.parametrize('period', [0.001, 0.01])
def test_a_time_optimal_plan_is_accepted_by_the_hull_alone(monkeypatch, period):
    """The planner's plans (on their limits) never need the exact search: the cheap path runs."""
    rng = np.random.default_rng(5055)
    waypoints = rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, (8, 5))
    samples = plan_5b5(None, waypoints, limits=YOUBOT.limits).sample(period)
    start = State(samples.positions[0], np.zeros(5), np.zeros(5))

    def exact_search(*_):
        raise AssertionError("the exact search ran")

    monkeypatch.setattr(follower_contract, 'check_limits', exact_search)
    check_acceptance(samples, start, LIMITED)


@settings(max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    waypoints=st.integers(2, 7),
    timed=st.booleans(),
    period=st.sampled_from([0.001, 0.01, 0.037, 0.1, 0.23]),
    offset=st.sampled_from([0.0, 0.004, -0.015]),
    moving=st.booleans(),
    tightness=st.floats(0.97, 1.03),
)
# Two tied acceleration peaks (+a and -a): the searches may report either (found in CI).
@example(seed=725, waypoints=2, timed=False, period=0.23, offset=0.0, moving=False, tightness=1.0)
def test_checking_a_plan_from_its_piece_bounds_keeps_every_verdict(
    seed, waypoints, timed, period, offset, moving, tightness
):
    """A plan's samples checked from the rows bounding its pieces: the verdict from all of them.

    Periods that do not divide the pieces put breakpoints between samples; blended starts (an
    offset), moving starts, and limits a hair above or below the plan's own peaks make every rule
    decide somewhere.
    """
    rng = np.random.default_rng(seed)
    points = rng.uniform(YOUBOT.position_lower + 0.3, YOUBOT.position_upper - 0.3, (waypoints, 5))
    times = np.cumsum(rng.uniform(0.6, 2.0, waypoints)) - 0.6 if timed else None
    if times is not None:
        times[0] = 0.0
    plan = plan_5b5(times, points, limits=YOUBOT.limits)
    samples = plan.sample(period)
    velocity = samples.velocities[0] + (rng.uniform(-0.03, 0.03, 5) if moving else 0.0)
    current = State(samples.positions[0] + offset, velocity, samples.accelerations[0])
    peaks = [np.abs(field).max(axis=0) for field in (samples.velocities, samples.accelerations)]
    tight = AcceptanceRules(
        **{
            **vars(RULES),
            'max_velocity': np.maximum(peaks[0] * tightness, 1e-3),
            'max_acceleration': np.maximum(peaks[1] * tightness, 1e-3),
        }
    )
    for rules in (RULES, LIMITED, tight):
        verdict = _verdict(check_acceptance, samples, current, rules)
        assert _same_excess(_verdict(check_acceptance, samples, current, rules, plan), verdict)


def _same_excess(message, expected):
    """Both None, or the same rule and joint exceeding its limits by the same amount.

    The peak's time may round to another millisecond: the two searches cut the pieces differently.
    Where two extremes tie (a rest-to-rest quintic's acceleration peaks +a and -a), either may be
    the one reported: its value's sign and time may differ, not its excess.
    """
    if message is None or expected is None or ' reaches ' not in expected:
        return message == expected
    (what, rest), (expected_what, expected_rest) = (
        m.split(' reaches ') for m in (message, expected)
    )
    return what == expected_what and _excess(rest) == pytest.approx(
        _excess(expected_rest), abs=2e-4
    )


def _excess(reached):
    """How far the value of "<value> <unit> at t = ... outside its limits [lo, hi] ..." is out."""
    value = float(reached.split()[0])
    lower, upper = (float(bound) for bound in reached.split('[')[1].split(']')[0].split(','))
    return max(value - upper, lower - value)
