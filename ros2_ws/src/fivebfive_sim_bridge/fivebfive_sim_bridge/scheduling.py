"""Which command the arm follows at each step: the hold, the running or the waiting trajectory.

No ROS and no simulator here. Trajectory input is sample based -- ``times`` (m,) and positions,
velocities, accelerations (m, dof) -- and becomes a command by the core's acceptance rules
(:func:`~fivebfive_planner.core.follower_contract.accepted_command`): the quintic Hermite
interpolant of the samples (:func:`~fivebfive_planner.core.hermite.make_hermite`), which matches
every sample's position, velocity and acceleration and is C2 in between, started from the commanded
state by a blend or a connection and brought to rest at the last sample. A planner can call the
same function to know that the simulator will accept its plan.

Semantics
---------
* Idle: the command holds the last commanded position, at rest.
* A new trajectory starts now or at its ``start_time`` (below); its ``times`` count from there.
  The rules of :mod:`fivebfive_planner.core.follower_contract` apply against the state commanded at
  the start (start tolerances, exact range, velocity and acceleration check of the command, end at
  rest, at most ``max_points`` samples up to ``max_duration``); the acceleration limits fit the
  effort limits, so an accepted command never saturates the motors (otherwise the arm falls behind
  a too-quick command and the controller's catch-up outruns the velocity limit), and a short
  ``times[0]`` cannot turn the small start offset into a shock.
* A trajectory may start later (``start_time``, on the control-step grid): until then the running
  trajectory (or the hold) carries on, and the checks above use the state commanded at the start
  -- the command is a function of time, so it is known at acceptance. At most one trajectory
  waits; accepting another replaces it (it ends as preempted after 0 s).
* A trajectory preempts the running one when it starts (outcome ``'preempted'``).
  :meth:`Schedule.abort` ends the running one (outcome ``'aborted'``), drops a waiting one, and
  holds the commanded position at rest.
* :meth:`Schedule.command_timeline` gives the whole command from now on as samples whose quintic
  Hermite interpolant it is, exactly: the rest of the running trajectory (blend or connection
  included), the hold or the running one until a waiting trajectory starts, and that one.
  :attr:`Schedule.timeline_version` changes whenever that timeline does (acceptance, start, end,
  preemption, abort, reset).

Every change that ends a trajectory returns :class:`Ended` records, so that the caller can measure
the arm at that moment and report the execution.
"""

import math
from dataclasses import replace
from typing import NamedTuple, Optional

import numpy as np
from fivebfive_planner.core import (
    MIN_KNOT_GAP,
    Samples,
    State,
    accepted_command,
    finite_array,
    knot_samples,
)

# Control steps whose command is interpolated at once.
STEP_BLOCK = 200
# The physics and control step (s) the bridge runs at unless told otherwise.
DEFAULT_TIME_STEP = 1e-3


class Execution:
    """One accepted trajectory: its command and its start and end step."""

    def __init__(self, command, start_step, time_step):
        self.command = command
        self.start_step = start_step
        self.time_step = time_step
        # The first step at which the command is over (it holds its end from then on).
        self.end_step = start_step + math.ceil(command.end_time / time_step - 1e-9)
        self._block_start = None
        self._block = None

    @property
    def start_time(self):
        """float: simulated time (s) of the trajectory's t = 0."""
        return self.start_step * self.time_step

    def desired(self, at):
        """The commanded state at simulated time ``at`` (s); held after the end."""
        return self.command.state(at - self.start_time)

    def desired_rows(self, step, count):
        """The command at steps ``step .. step + count - 1`` as three lists of ``count`` rows.

        Interpolated ``STEP_BLOCK`` steps at a time (one vectorised evaluation per block).
        """
        start = self._block_start
        if start is None or step < start or step + count > start + STEP_BLOCK:
            start = self._block_start = step
            times = (step - self.start_step + np.arange(STEP_BLOCK)) * self.time_step
            self._block = [values.tolist() for values in self.command.state(times)]
        offset = step - start
        return [rows[offset : offset + count] for rows in self._block]


class Ended(NamedTuple):
    """A trajectory that ended now: how, and the state commanded then.

    ``commanded`` is None for one that ended while waiting for its start (nothing executed).
    """

    execution: Execution
    outcome: str
    commanded: Optional[State]


class Schedule:
    """The command timeline of one arm, on a grid of control steps.

    Parameters
    ----------
    time_step : float
        Control step (s).
    rules : fivebfive_planner.core.AcceptanceRules
        What a trajectory must satisfy.
    positions : ndarray, shape (dof,)
        Where the hold starts (rad), at rest.

    Notes
    -----
    Simulated time is ``steps * time_step``; :meth:`advance` moves it on, :meth:`start_if_due`
    then retires and starts trajectories at their steps.
    """

    def __init__(self, time_step, rules, positions):
        self.time_step = time_step
        self._rules = rules
        self._steps = 0
        self._timeline_version = 0
        self.reset(positions)

    def reset(self, positions):
        """Hold ``positions`` (rad) at rest, dropping any trajectory (unreported: none ended)."""
        zeros = np.zeros_like(positions)
        self._hold = State(positions.copy(), zeros, zeros)
        self._running = None
        self._pending = None
        self._timeline_version += 1

    # -- rules -----------------------------------------------------------------------------------
    @property
    def rules(self):
        """AcceptanceRules: what a trajectory must satisfy."""
        return self._rules

    def update_rules(self, **changes):
        """Change tolerances or bounds of :attr:`rules` (``AcceptanceRules`` field names)."""
        self._rules = replace(self._rules, **changes)

    # -- reading ---------------------------------------------------------------------------------
    @property
    def time(self):
        """float: simulated time since start (s)."""
        return self._steps * self.time_step

    @property
    def running(self):
        """Execution or None: the trajectory being followed."""
        return self._running

    @property
    def timeline_version(self):
        """int: changes whenever :meth:`command_timeline` does (not only its starting time)."""
        return self._timeline_version

    @property
    def pending_start_time(self):
        """float: simulated time (s) when the waiting trajectory starts; nan when none waits."""
        return float('nan') if self._pending is None else self._pending.start_time

    def command_at(self, at):
        """The state commanded at simulated time ``at`` >= now (s).

        Commanded by the running trajectory or the hold (what runs now carries on until ``at``).
        """
        running = self._running
        if running is None:
            return self._hold
        return running.desired(at)

    def command_rows(self, count):
        """The command for the next ``count`` steps, as :meth:`Execution.desired_rows` gives it.

        No trajectory may start or end within them (:meth:`steps_to_next_event`).
        """
        if self._running is None:
            return [[values.tolist()] * count for values in self._hold]
        return self._running.desired_rows(self._steps, count)

    def command_timeline(self):
        """The command from now on, as samples whose quintic Hermite interpolant it is.

        Returns
        -------
        Samples
            ``times`` shape (m,) from 0 (now) in s, strictly increasing; positions, velocities,
            accelerations shape (m, dof). The interpolant (``make_hermite``) equals the command on
            ``[0, times[-1]]``; after the last sample the command holds its position at rest. One
            sample: the arm holds still there.

        Notes
        -----
        The running command's remaining breakpoints (its samples, the blend's end or the
        connection) and a waiting trajectory's, each command's states there: a quintic piece is
        the Hermite interpolant of its own end states. A waiting trajectory's command starts from
        the state commanded at its start (acceptance built it so), so the junction is exact.
        """
        now = self.time
        running, waiting = self._running, self._pending
        switch = math.inf if waiting is None else waiting.start_time
        if running is not None:
            head = knot_samples(
                running.command, now - running.start_time, switch - running.start_time
            )
            head = head._replace(times=head.times + (running.start_time - now))
        else:
            head = Samples(np.zeros(1), *(np.atleast_2d(value) for value in self._hold))
        if waiting is None:
            return head
        tail = knot_samples(waiting.command, 0.0)
        tail = tail._replace(times=tail.times + (switch - now))
        # The head ends at the switch (or holds its end until then): its sample there is the
        # waiting command's first one.
        keep = head.times < tail.times[0] - MIN_KNOT_GAP
        return Samples(*(np.concatenate([h[keep], t]) for h, t in zip(head, tail)))

    # -- commanding ------------------------------------------------------------------------------
    def follow(self, times, positions, velocities=None, accelerations=None, start_time=None):
        """Accept a sampled trajectory from now or from ``start_time``.

        Parameters as :meth:`fivebfive_sim_bridge.sim.ArmSim.follow`.

        Returns
        -------
        accepted : Execution
        ended : list of Ended
            A waiting trajectory it replaced, and the running one if it starts now.

        Raises
        ------
        ValueError
            As :meth:`fivebfive_sim_bridge.sim.ArmSim.follow`; nothing changes then.
        """
        samples = Samples(
            finite_array('times', times, ndim=1), positions, velocities, accelerations
        )
        start_step = self._start_step(start_time)
        current = self.command_at(start_step * self.time_step)
        command = accepted_command(samples, current, self._rules)
        accepted = Execution(command, start_step, self.time_step)
        waiting, self._pending = self._pending, accepted
        # Replaced before its start: nothing executed.
        ended = [] if waiting is None else [Ended(waiting, 'preempted', None)]
        self._timeline_version += 1
        return accepted, ended + self.start_if_due()

    def abort(self):
        """Drop a waiting trajectory and stop the running one; hold the commanded position.

        Returns
        -------
        list of Ended
            The waiting one (aborted before its start), then the running one. Empty when there
            was nothing to abort.
        """
        ended = []
        if self._pending is not None:
            ended.append(Ended(self._pending, 'aborted', None))
            self._pending = None
            self._timeline_version += 1
        if self._running is not None:
            ended.append(self._finish('aborted'))
        return ended

    def _start_step(self, start_time):
        """The control step at which a trajectory starting at ``start_time`` begins.

        ``start_time`` in s; None: now.
        """
        if start_time is None:
            return self._steps
        start_time = float(start_time)
        step = round(start_time / self.time_step) if math.isfinite(start_time) else -1
        if step < self._steps:
            raise ValueError(
                f"start_time must be finite and not before now ({self.time:.6f} s), "
                f"got {start_time!r} s"
            )
        return step

    # -- running ---------------------------------------------------------------------------------
    def advance(self, count):
        """Count ``count`` control steps as done."""
        self._steps += count

    def steps_to_next_event(self):
        """Steps until the running trajectory ends or the waiting one starts (>= 1)."""
        events = [math.inf]
        if self._running is not None:
            events.append(self._running.end_step)
        if self._pending is not None:
            events.append(self._pending.start_step)
        return max(1, min(events) - self._steps)

    def start_if_due(self):
        """Retire a finished trajectory; start the waiting one at its step.

        The waiting one preempts the running one.

        Returns
        -------
        list of Ended
        """
        ended = []
        if self._running is not None and self._steps >= self._running.end_step:
            ended.append(self._finish('completed'))
        if self._pending is None or self._steps < self._pending.start_step:
            return ended
        if self._running is not None:
            ended.append(self._finish('preempted'))
        self._running, self._pending = self._pending, None
        self._timeline_version += 1
        return ended

    def _finish(self, outcome):
        """Close the running execution and hold where it was commanded to be now."""
        running = self._running
        desired = running.desired(self.time)
        # Completed: the command is at rest at its end. Preempted: the waiting trajectory takes
        # over from this very state. Aborted: the arm is stopped where it was commanded to be.
        zeros = np.zeros_like(desired.positions)
        self._hold = desired if outcome == 'preempted' else State(desired.positions, zeros, zeros)
        self._running = None
        self._timeline_version += 1
        return Ended(running, outcome, desired)
