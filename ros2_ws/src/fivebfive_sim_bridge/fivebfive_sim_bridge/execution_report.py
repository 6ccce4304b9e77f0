"""How well a trajectory was executed: tracking and effort totals, and the report they make.

No ROS and no simulator here. :class:`ExecutionTotals` adds up blocks of control steps (commanded
and measured positions, the controller's torques) while a trajectory runs; when it ends,
:meth:`ExecutionTotals.report` makes the immutable :class:`ExecutionReport` the bridge publishes.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class ExecutionReport:
    """How one trajectory was executed.

    Per-joint arrays have shape (dof,), in ``joint_names`` order.

    Attributes
    ----------
    joint_names : tuple of str
    rms_error, max_error : ndarray
        RMS and maximum |commanded - measured| position over the control steps executed (rad).
    final_error : ndarray
        |commanded - measured| position when the trajectory ended, was preempted or aborted (rad).
    peak_effort : ndarray
        Maximum |applied torque| (N m).
    effort_squared_integral : ndarray
        Integral of torque^2 over the execution (N^2 m^2 s).
    saturated_steps : ndarray of int
        Control steps in which the effort limit clipped the controller's torque.
    duration : float
        Executed time (s).
    end_time : float
        Simulated time at which it ended (s).
    outcome : str
        ``'completed'``; ``'preempted'`` when a newer trajectory took over
        (``duration`` 0 and zero errors when it was replaced while waiting for its start);
        ``'aborted'`` when it was stopped (the figures so far).
    """

    joint_names: tuple
    rms_error: np.ndarray
    max_error: np.ndarray
    final_error: np.ndarray
    peak_effort: np.ndarray
    effort_squared_integral: np.ndarray
    saturated_steps: np.ndarray
    duration: float
    end_time: float
    outcome: str

    @property
    def completed(self):
        """bool: the trajectory ran to its end."""
        return self.outcome == 'completed'


class ExecutionTotals:
    """Running totals of one execution, per joint.

    Parameters
    ----------
    time_step : float
        Control step (s).
    max_effort : ndarray, shape (dof,)
        Effort limits (N m): torques are clamped to them, and a clamp counts as saturation.
    """

    def __init__(self, time_step, max_effort):
        dof = len(max_effort)
        self.time_step, self.max_effort = time_step, max_effort
        self.squared_error = np.zeros(dof)
        self.max_error = np.zeros(dof)
        self.peak_effort = np.zeros(dof)
        self.effort_squared_integral = np.zeros(dof)
        self.saturated_steps = np.zeros(dof, dtype=int)
        self.steps = 0

    def record(self, desired_positions, measured, torques):
        """Add a block of steps: commanded and measured position rows (rad), unclamped torques."""
        error = np.abs(np.array(desired_positions) - np.array(measured))
        torques = np.array(torques)
        efforts = np.clip(torques, -self.max_effort, self.max_effort)
        self.squared_error += (error**2).sum(axis=0)
        np.maximum(self.max_error, error.max(axis=0), out=self.max_error)
        np.maximum(self.peak_effort, np.abs(efforts).max(axis=0), out=self.peak_effort)
        self.effort_squared_integral += (efforts**2).sum(axis=0) * self.time_step
        self.saturated_steps += (np.abs(torques) > self.max_effort).sum(axis=0)
        self.steps += len(measured)

    def report(self, joint_names, final_error, start_time, now, outcome):
        """The :class:`ExecutionReport` of these totals.

        Parameters
        ----------
        joint_names : sequence of str
        final_error : ndarray, shape (dof,)
            Commanded minus measured position at the end (rad).
        start_time, now : float
            Simulated times (s) at which the execution started and ended.
        outcome : str
            ``'completed'``, ``'preempted'`` or ``'aborted'``.
        """
        rms = np.sqrt(self.squared_error / max(self.steps, 1))
        return ExecutionReport(
            tuple(joint_names),
            rms,
            self.max_error.copy(),
            np.abs(final_error),
            self.peak_effort.copy(),
            self.effort_squared_integral.copy(),
            self.saturated_steps.copy(),
            float(max(now - start_time, 0.0)),
            float(now),
            outcome,
        )
