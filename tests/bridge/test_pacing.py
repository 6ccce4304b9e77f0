"""``fivebfive_sim_bridge.pacing``: the steady-clock schedule and where a stamped start lies."""

import pytest
from fivebfive_sim_bridge.pacing import Pacer, start_time_of_stamp


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_the_pace_is_an_absolute_schedule():
    clock = FakeClock()
    pacer = Pacer(clock=clock)
    pacer.restart(sim_time=5.0, factor=2.0)
    assert pacer.delay(5.0) == 0.0
    assert pacer.delay(6.0) == pytest.approx(0.5)  # 1 simulated s = 0.5 wall s at 2x
    clock.now += 0.7  # a late wake-up: the next wait is shorter, the error does not add up
    assert pacer.delay(6.0) == 0.0 and pacer.delay(6.5) == pytest.approx(0.05)
    clock.now += 0.05
    assert pacer.achieved_factor(6.5) == pytest.approx(2.0)


def test_a_pace_far_behind_restarts_instead_of_sprinting():
    clock = FakeClock()
    pacer = Pacer(clock=clock, max_lag=0.5)
    pacer.restart(0.0, 1.0)
    clock.now += 3.0  # suspended: 3 s behind
    assert pacer.delay(0.01) == 0.0 and pacer.restarts == 1
    assert pacer.delay(0.02) == pytest.approx(0.01)  # from now on, in real time again
    fast = Pacer(clock=clock)
    fast.restart(0.0, 0.0)
    assert fast.delay(1e6) == 0.0


@pytest.mark.parametrize(
    'stamp, duration, expected',
    [
        ((0, 0), 1.0, 10.0),  # zero: now
        ((12, 500_000_000), 1.0, 12.5),  # ahead: then
        ((9, 995_000_000), 1.0, 10.0),  # within a state period past: now
    ],
)
def test_a_stamp_is_placed_on_simulated_time(stamp, duration, expected):
    start = start_time_of_stamp(stamp, duration, 10.0, 10_000_000_000, 1.0, 0.01, 60.0)
    assert start == pytest.approx(expected)


def test_a_stamp_on_the_node_clock_counts_real_time_factor_simulated_seconds():
    # The node clock at 1.7e9 s, 2 simulated s per clock second: 0.25 s ahead = 0.5 simulated s.
    now_ns = 1_700_000_000_000_000_000
    start = start_time_of_stamp((1_700_000_000, 250_000_000), 1.0, 30.0, now_ns, 2.0, 0.01, 60.0)
    assert start == pytest.approx(30.5)


@pytest.mark.parametrize(
    'stamp, clock_ns, match',
    [
        (
            (5, 0),
            10_000_000_000,
            "plus the trajectory's 1 s is before now .* the whole trajectory",
        ),
        ((9, 0), 10_000_000_000, r"is 1 s before now .* more than one state period \(0.01 s\)"),
        ((100, 0), 10_000_000_000, 'beyond max_duration = 60 s'),
        ((1, 0), None, 'cannot be honoured in fast mode'),
    ],
)
def test_a_stamp_that_cannot_start_is_refused(stamp, clock_ns, match):
    with pytest.raises(ValueError, match=match):
        start_time_of_stamp(stamp, 1.0, 10.0, clock_ns, 1.0, 0.01, 60.0)
