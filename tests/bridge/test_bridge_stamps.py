"""The bridge's ``header.stamp`` rules: a future stamp waits, stale and far ones are refused.

In fast mode the stamps are simulated time (with ``publish_clock``); in real time, the node clock.
"""

import numpy as np
import pytest
from bridge_harness import (
    spin_until,
    stamped,
    status_stamp,
    trajectory_msg,
)
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import seconds
from fivebfive_sim_bridge.conversions import report_from_diagnostics, time_msg
from motions import rest_to_rest
from rclpy.parameter import Parameter


def test_a_future_stamp_starts_the_trajectory_at_its_stamp(harness_factory):
    # Paced (4 simulated s per s), so the 2 s lead is not over before the message arrives.
    harness = harness_factory(overrides={'publish_clock': True, 'real_time_factor': 4.0})
    spin_until(harness.executor, lambda: seconds(harness.states[-1].header.stamp) >= 0.5)
    start = seconds(harness.states[-1].header.stamp) + 2.0
    goal = YOUBOT.candle_positions + [0.3, 0, 0, 0, 0]
    accepted = harness.send(
        stamped(trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, goal, 1.0)), start)
    )
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    (status,) = harness.wait_for_reports(1)
    report = report_from_diagnostics(status)
    assert report['completed'] and report['duration'] == pytest.approx(1.0, abs=0.011)
    # The report is stamped when the trajectory ended: one second after its stamp, in simulated
    # time.
    assert seconds(status_stamp(harness, status)) == pytest.approx(start + 1.0, abs=0.011)
    stamps = np.array([seconds(state.header.stamp) for state in harness.states])
    positions = np.array([state.position for state in harness.states])
    offsets = np.abs(positions - YOUBOT.candle_positions).max(axis=1)
    # Held until the stamp (states were published while waiting), then on the way 0.2 s later.
    assert np.count_nonzero(stamps < start - 1.0) > 50
    assert np.all(offsets[stamps <= start] < 1e-4)
    assert np.all(offsets[stamps >= start + 0.2] > 2e-3)
    harness.wait_until_at(goal)


def test_stale_and_far_stamps_are_rejected_and_the_node_keeps_serving(harness_factory):
    harness = harness_factory(overrides={'publish_clock': True})
    spin_until(harness.executor, lambda: seconds(harness.states[-1].header.stamp) >= 3.0)
    # Real time from here on: the simulated now moves little while a message travels.
    harness.node.set_parameters([Parameter('real_time_factor', value=1.0)])
    harness.wait_for_state_after(time_msg(harness.node.sim.time + 0.02))
    now = seconds(harness.states[-1].header.stamp)
    move = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0)
    over = harness.send(stamped(trajectory_msg(*move), 1.0))
    assert over.level == DiagnosticStatus.ERROR
    assert "header.stamp = 1.000000000 s plus the trajectory's 1 s is before now (" in over.message
    assert 'the whole trajectory is over' in over.message
    # Half a second late, and 10 s long: still under way however long the message travels
    # (a 1 s one would be over, not "in the middle", if it took half a second on a loaded machine).
    now = seconds(harness.states[-1].header.stamp)
    long_move = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 10.0)
    late = harness.send(stamped(trajectory_msg(*long_move), now - 0.5))
    assert late.level == DiagnosticStatus.ERROR
    assert f"header.stamp = {now - 0.5:.9f} s is " in late.message
    assert 'more than one state period (0.01 s): starting in the middle' in late.message
    far = harness.send(stamped(trajectory_msg(*move), now + 4000.0))
    assert far.level == DiagnosticStatus.ERROR and 'beyond max_duration = 3600 s' in far.message
    assert not harness.statuses('execution')
    # A zero stamp starts on receipt, as before.
    ok = harness.send(trajectory_msg(*move))
    assert ok.level == DiagnosticStatus.OK, ok.message
    (report,) = harness.wait_for_reports(1)
    assert report_from_diagnostics(report)['completed']


def test_in_real_time_mode_stamps_are_on_the_node_clock(harness_factory):
    harness = harness_factory(overrides={'real_time_factor': 2.0})
    move = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0)
    now = harness.client.get_clock().now().nanoseconds * 1e-9
    over = harness.send(stamped(trajectory_msg(*move), now - 10.0))
    assert over.level == DiagnosticStatus.ERROR and 'the whole trajectory is over' in over.message
    start = harness.client.get_clock().now().nanoseconds * 1e-9 + 0.5
    accepted = harness.send(stamped(trajectory_msg(*move), start))
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    (report,) = harness.wait_for_reports(1)
    assert report_from_diagnostics(report)['completed']
    waiting = [state for state in harness.states if seconds(state.header.stamp) <= start]
    offsets = np.abs(np.array([state.position for state in waiting]) - YOUBOT.candle_positions)
    assert np.all(offsets < 1e-4)


def test_a_stamp_in_fast_mode_without_sim_time_is_rejected(harness_factory):
    harness = harness_factory()
    move = rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0)
    now = harness.client.get_clock().now().nanoseconds * 1e-9
    status = harness.send(stamped(trajectory_msg(*move), now + 1.0))
    assert status.level == DiagnosticStatus.ERROR
    assert 'in fast mode (real_time_factor 0) without publish_clock' in status.message
    assert harness.send(trajectory_msg(*move)).level == DiagnosticStatus.OK
    harness.wait_for_reports(1)
