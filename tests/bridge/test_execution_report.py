"""``fivebfive_sim_bridge.execution_report``: totals over blocks of steps, and their report."""

import numpy as np
import pytest
from fivebfive_sim_bridge.execution_report import ExecutionTotals


def test_totals_over_blocks_are_the_totals_over_all_steps(rng):
    max_effort = np.array([1.0, 2.0, 3.0])
    desired, measured = rng.normal(size=(2, 30, 3))
    torques = rng.normal(scale=2.0, size=(30, 3))
    totals = ExecutionTotals(0.001, max_effort)
    for block in (slice(0, 7), slice(7, 8), slice(8, 30)):
        totals.record(desired[block].tolist(), measured[block].tolist(), torques[block].tolist())
    final_error = np.array([-0.1, 0.0, 0.2])
    report = totals.report(('a', 'b', 'c'), final_error, 2.0, 2.5, 'aborted')

    error = np.abs(desired - measured)
    efforts = np.clip(torques, -max_effort, max_effort)
    np.testing.assert_allclose(report.rms_error, np.sqrt((error**2).mean(axis=0)))
    np.testing.assert_array_equal(report.max_error, error.max(axis=0))
    np.testing.assert_array_equal(report.peak_effort, np.abs(efforts).max(axis=0))
    np.testing.assert_allclose(report.effort_squared_integral, (efforts**2).sum(axis=0) * 0.001)
    np.testing.assert_array_equal(report.saturated_steps, (np.abs(torques) > max_effort).sum(0))
    np.testing.assert_array_equal(report.final_error, np.abs(final_error))
    assert report.joint_names == ('a', 'b', 'c') and report.outcome == 'aborted'
    assert report.duration == pytest.approx(0.5) and report.end_time == 2.5
    assert not report.completed


def test_a_trajectory_replaced_before_its_start_reports_nothing_executed():
    report = ExecutionTotals(0.001, np.ones(2)).report(
        ('a', 'b'), np.zeros(2), 5.0, 3.0, 'preempted'
    )
    assert (
        report.duration == 0.0 and not report.rms_error.any() and not report.saturated_steps.any()
    )
