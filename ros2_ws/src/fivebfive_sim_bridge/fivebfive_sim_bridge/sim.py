"""The youBot arm in headless PyBullet, following sampled joint trajectories (no ROS here).

:class:`YoubotSim` owns one PyBullet physics server (DIRECT mode, its own client id, so several can
run in one process), loads the project's URDF with a fixed base, gravity on and a fixed time step,
and runs a joint-space controller at every step.

Trajectory input is sample based -- ``times`` (m,) and positions, velocities, accelerations (m, 5)
-- and becomes a command by the core's acceptance rules
(:func:`~fivebfive_planner.core.follower_contract.accepted_command`): the quintic Hermite
interpolant of the samples (:func:`~fivebfive_planner.core.hermite.make_hermite`), which matches
every sample's position, velocity and acceleration and is C2 in between, started from the commanded
state by a blend or a connection and brought to rest at the last sample. A planner can call the
same function to know that the simulator will accept its plan.

Controller
----------
Computed torque (inverse dynamics with PD in the acceleration)::

    a_cmd = a_d + kp (q_d - q) + kd (v_d - v),   kp = wn^2,  kd = 2 zeta wn
    tau   = clip(ID(q, v, a_cmd), -max_effort, max_effort)

``ID`` is ``pybullet.calculateInverseDynamics`` of the same model (M(q) a + C(q, v) v + g(q)),
applied in torque mode with the motors' default velocity control disabled and PyBullet's default
link damping removed, so the model is exact and the closed loop is ``e'' + kd e' + kp e = 0`` until
an effort limit clips. Default ``wn = 50 rad/s``, ``zeta = 1`` (critically damped;
``wn * time_step = 0.05`` keeps the 1 ms discrete loop far from instability). Measured on the 5-B-5
plan of the default youBot waypoints (20 s): RMS tracking error <= 6e-6 rad per joint, maximum 2e-5
rad, final error <= 3e-6 rad, no effort saturation (``tests/bridge/test_sim.py`` keeps the goals,
0.005 and 0.002 rad).

The alternative, PyBullet's POSITION_CONTROL with velocity feed-forward (position gain 0.1-1,
velocity gain 1, force = effort limit), tracked the same plan as closely (RMS 1e-6 to 3e-6 rad),
because it is a constraint solved inside the physics step rather than a controller with physical
gains. Computed torque was chosen because its torques are explicit: the reported efforts are
exactly what the arm received, the clamp to the effort limits is ours and visible
(``saturated_steps``), ``integral tau^2 dt`` means what it says, and the error obeys a known
second-order law.

Speed: the step loop calls PyBullet directly (no ``BulletClient`` attribute look-up), works on
Python lists of five floats, takes the command for ``STEP_BLOCK`` steps at once from one
vectorised evaluation, and reduces the tracking statistics per block with numpy; about 75 % of a
step is then PyBullet's own (stepSimulation, joint states, inverse dynamics, torques).

Semantics
---------
* Idle: the controller holds the last commanded position against gravity, at rest.
* A new trajectory starts now or at its ``start_time`` (below); its ``times`` count from there.
  The rules of :mod:`fivebfive_planner.core.follower_contract` apply against the state commanded at
  the start (start tolerances, exact range, velocity and acceleration check of the command, end at
  rest, at most ``max_points`` samples up to ``max_duration``); the acceleration limits
  (``YOUBOT.max_acceleration``) fit the effort limits, so an accepted command never saturates the
  motors (the fuzz test found what happens otherwise: the arm falls behind a too-quick command and
  the controller's catch-up outruns the velocity limit), and a short ``times[0]`` cannot turn the
  small start offset into a shock.
* A trajectory may start later (``follow(..., start_time=...)``, on the control-step grid): until
  then the running trajectory (or the hold) carries on, and the checks above use the state
  commanded at the start -- the command is a function of time, so it is known at acceptance. At
  most one trajectory waits; accepting another replaces it (reported as preempted after 0 s).
* A trajectory preempts the running one when it starts; the preempted one's report has outcome
  ``'preempted'``. :meth:`YoubotSim.abort` ends the running one (outcome ``'aborted'``, with the
  errors so far), drops a waiting one, and holds the commanded position at rest.
* :meth:`YoubotSim.command_timeline` gives the whole command from now on as samples whose quintic
  Hermite interpolant it is, exactly: the rest of the running trajectory (blend or connection
  included), the hold or the running one until a waiting trajectory starts, and that one.
  :attr:`YoubotSim.timeline_version` changes whenever that timeline does (acceptance, start,
  end, preemption, abort, reset).
"""

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet
from fivebfive_planner.core import (
    DEFAULT_START_TOLERANCE,
    DEFAULT_START_VELOCITY_TOLERANCE,
    MIN_KNOT_GAP,
    YOUBOT,
    AcceptanceRules,
    Samples,
    State,
    accepted_command,
    finite_array,
    knot_samples,
)
from fivebfive_planner.robot.files import youbot_urdf_path
from pybullet_utils.bullet_client import BulletClient

TOOL_LINK = 'tool'
GRAVITY = 9.81
DEFAULT_TIME_STEP = 1e-3
DEFAULT_NATURAL_FREQUENCY = 50.0
DEFAULT_DAMPING_RATIO = 1.0
# Control steps whose command is interpolated at once.
STEP_BLOCK = 200
OUTCOMES = ('completed', 'preempted', 'aborted')


def default_urdf_path():
    """The youBot's URDF, ``share/fivebfive_planner/urdf/youbot_arm.urdf``.

    Next to the sources (editable install) or in ``share/`` (colcon install): see
    :func:`fivebfive_planner.robot.files.youbot_urdf_path`.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If neither place holds it.
    """
    return youbot_urdf_path()


class JointStates(NamedTuple):
    """Measured joint state, each field shape (5,).

    In rad, rad/s, and the applied (clamped) torque in N m.
    """

    positions: np.ndarray
    velocities: np.ndarray
    efforts: np.ndarray


@dataclass(frozen=True, eq=False)
class ExecutionReport:
    """How one trajectory was executed. Per-joint arrays have shape (5,), in ``joint_names`` order.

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
        ``'completed'``; ``'preempted'`` when a newer trajectory took over (``duration`` 0 and zero
        errors when it was replaced while waiting for its start); ``'aborted'`` when
        :meth:`YoubotSim.abort` stopped it (the figures so far).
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


class _Execution:
    """One accepted trajectory: its command, its start and end step, and its running totals."""

    def __init__(self, command, start_step, time_step, dof):
        self.command = command
        self.start_step = start_step
        self.time_step = time_step
        # The first step at which the command is over (it holds its end from then on).
        self.end_step = start_step + math.ceil(command.end_time / time_step - 1e-9)
        self._block_start = None
        self._block = None
        self.squared_error = np.zeros(dof)
        self.max_error = np.zeros(dof)
        self.peak_effort = np.zeros(dof)
        self.effort_squared_integral = np.zeros(dof)
        self.saturated_steps = np.zeros(dof, dtype=int)
        self.steps = 0

    @property
    def start_time(self):
        return self.start_step * self.time_step

    @property
    def end_time(self):
        return self.start_time + self.command.end_time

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

    def record(self, desired_positions, measured, torques, max_effort):
        """Add a block of steps to the totals: commanded and measured rows, unclipped torques."""
        error = np.abs(np.array(desired_positions) - np.array(measured))
        torques = np.array(torques)
        efforts = np.clip(torques, -max_effort, max_effort)
        self.squared_error += (error**2).sum(axis=0)
        np.maximum(self.max_error, error.max(axis=0), out=self.max_error)
        np.maximum(self.peak_effort, np.abs(efforts).max(axis=0), out=self.peak_effort)
        self.effort_squared_integral += (efforts**2).sum(axis=0) * self.time_step
        self.saturated_steps += (np.abs(torques) > max_effort).sum(axis=0)
        self.steps += len(measured)

    def report(self, joint_names, final_error, now, outcome):
        rms = np.sqrt(self.squared_error / max(self.steps, 1))
        return ExecutionReport(
            tuple(joint_names),
            rms,
            self.max_error.copy(),
            np.abs(final_error),
            self.peak_effort.copy(),
            self.effort_squared_integral.copy(),
            self.saturated_steps.copy(),
            float(max(now - self.start_time, 0.0)),
            float(now),
            outcome,
        )


class YoubotSim:
    """One simulated youBot arm: PyBullet DIRECT, gravity, fixed step, computed-torque control.

    Parameters
    ----------
    urdf_path : str or Path, optional
        Default: :func:`default_urdf_path`. Joints are found by name (``YOUBOT.joint_names``); the
        position, effort and velocity limits are read from the file.
    time_step : float
        Physics and control step (s), in (0, 0.01].
    initial_positions : array_like, shape (5,), optional
        DH joint angles (rad) to start at, at rest. Default: the candle pose.
    natural_frequency : float
        Closed-loop ``wn`` (rad/s) of the computed-torque controller.
    damping_ratio : float
        Closed-loop ``zeta``.
    start_tolerance : float
        Largest position offset (rad) of a trajectory's first sample from the commanded state.
    start_velocity_tolerance : float
        Largest velocity offset (rad/s) there, and largest final velocity of a trajectory.

    Notes
    -----
    Use as a context manager or call :meth:`close`; each instance has its own physics client. Not
    thread-safe: one thread at a time (the bridge node holds a lock).
    """

    def __init__(
        self,
        urdf_path=None,
        time_step=DEFAULT_TIME_STEP,
        initial_positions=None,
        natural_frequency=DEFAULT_NATURAL_FREQUENCY,
        damping_ratio=DEFAULT_DAMPING_RATIO,
        start_tolerance=DEFAULT_START_TOLERANCE,
        start_velocity_tolerance=DEFAULT_START_VELOCITY_TOLERANCE,
    ):
        time_step = float(time_step)
        if not (np.isfinite(time_step) and 0 < time_step <= 0.01):
            raise ValueError(f"time_step must be in (0, 0.01] s, got {time_step!r}")
        for name, value in (
            ('natural_frequency', natural_frequency),
            ('damping_ratio', damping_ratio),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        self.time_step = time_step
        self.joint_names = tuple(YOUBOT.joint_names)
        self._kp = natural_frequency**2
        self._kd = 2 * damping_ratio * natural_frequency
        path = Path(urdf_path) if urdf_path is not None else default_urdf_path()
        self.urdf_path = path
        if not path.is_file():
            raise ValueError(f"urdf_path {str(path)!r} is not a file")
        self._client = BulletClient(connection_mode=pybullet.DIRECT)
        self._steps = 0
        self._timeline_version = 0
        try:
            self._load(path)
            self._rules = AcceptanceRules(
                self.position_lower,
                self.position_upper,
                self.max_velocity,
                start_tolerance,
                start_velocity_tolerance,
                joint_names=self.joint_names,
                # The URDF has no acceleration limits: the model's, chosen to fit the efforts.
                max_acceleration=YOUBOT.max_acceleration,
            )
            self.reset(initial_positions)
        except Exception:
            self._client.disconnect()
            raise

    def _load(self, path):
        client = self._client
        client.setGravity(0, 0, -GRAVITY)
        client.setTimeStep(self.time_step)
        try:
            self._body = client.loadURDF(
                str(path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE
            )
        except pybullet.error as error:
            raise ValueError(f"urdf_path {str(path)!r} cannot be loaded: {error}") from error
        infos = [
            client.getJointInfo(self._body, j) for j in range(client.getNumJoints(self._body))
        ]
        by_name = {info[1].decode(): info for info in infos}
        missing = [name for name in self.joint_names if name not in by_name]
        if missing:
            raise ValueError(f"urdf_path {str(path)!r} lacks joints {missing}")
        tools = [info[0] for info in infos if info[12].decode() == TOOL_LINK]
        if not tools:
            raise ValueError(f"urdf_path {str(path)!r} has no link named {TOOL_LINK!r}")
        self._tool = tools[0]
        self._id = client._client
        self._joints = [by_name[name][0] for name in self.joint_names]
        joint_infos = [by_name[name] for name in self.joint_names]
        self.position_lower = np.array([info[8] for info in joint_infos])
        self.position_upper = np.array([info[9] for info in joint_infos])
        self.max_effort = np.array([info[10] for info in joint_infos])
        self.max_velocity = np.array([info[11] for info in joint_infos])
        self._effort_lower, self._effort_upper = (
            (-self.max_effort).tolist(),
            self.max_effort.tolist(),
        )
        for link in range(-1, client.getNumJoints(self._body)):
            # PyBullet damps every link by default; the inverse dynamics knows nothing of that.
            client.changeDynamics(
                self._body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0
            )
        # Torque control needs the default velocity motors switched off.
        client.setJointMotorControlArray(
            self._body, self._joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self._joints)
        )

    def reset(self, initial_positions=None):
        """Put the arm at rest at ``initial_positions`` and hold it there, dropping any trajectory.

        Parameters
        ----------
        initial_positions : array_like, shape (5,), optional
            DH joint angles (rad) within the URDF's ranges. Default: the candle pose.

        Raises
        ------
        ValueError
            Wrong shape, not finite, or outside a joint's range.
        """
        positions = YOUBOT.candle_positions if initial_positions is None else initial_positions
        positions = finite_array('initial_positions', positions, ndim=1)
        if positions.shape != (len(self.joint_names),):
            raise ValueError(
                f"initial_positions must have shape (5,), got shape {positions.shape}"
            )
        outside = (positions < self.position_lower) | (positions > self.position_upper)
        if np.any(outside):
            j = int(np.argmax(outside))
            raise ValueError(
                f"initial_positions[{j}] = {float(positions[j])!r} rad is outside the range of "
                f"{self.joint_names[j]} "
                f"[{self.position_lower[j]:.4f}, {self.position_upper[j]:.4f}]"
            )
        for joint, angle in zip(self._joints, positions):
            self._client.resetJointState(self._body, joint, float(angle), 0.0)
        zeros = np.zeros_like(positions)
        self._hold = State(positions.copy(), zeros, zeros)
        self._efforts = zeros.tolist()
        self._execution = None
        self._pending = None
        self._reports = []
        self._timeline_version += 1

    def close(self):
        """Disconnect the physics client (idempotent)."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- rules -----------------------------------------------------------------------------------
    @property
    def rules(self):
        """AcceptanceRules: what a trajectory must satisfy (the URDF's ranges and velocities)."""
        return self._rules

    def update_rules(self, **changes):
        """Change tolerances or bounds of :attr:`rules` (``AcceptanceRules`` field names)."""
        self._rules = replace(self._rules, **changes)

    @property
    def start_tolerance(self):
        """float: largest start position offset (rad); see :attr:`rules`."""
        return self._rules.start_tolerance

    @property
    def start_velocity_tolerance(self):
        """float: largest start velocity offset and final velocity (rad/s); see :attr:`rules`."""
        return self._rules.start_velocity_tolerance

    # -- reading ---------------------------------------------------------------------------------
    @property
    def time(self):
        """float: simulated time since start (s)."""
        return self._steps * self.time_step

    @property
    def is_executing(self):
        """bool: a trajectory is running."""
        return self._execution is not None

    @property
    def timeline_version(self):
        """int: changes whenever :meth:`command_timeline` does (not only its starting time)."""
        return self._timeline_version

    def joint_states(self):
        """Measured positions (rad), velocities (rad/s) and applied torques (N m).

        The torques are those applied in the last step.
        """
        states = pybullet.getJointStates(self._body, self._joints, physicsClientId=self._id)
        return JointStates(
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            np.array(self._efforts),
        )

    def tool_position(self):
        """ndarray, shape (3,): the tool frame's origin in the base frame (m)."""
        state = pybullet.getLinkState(
            self._body, self._tool, computeForwardKinematics=True, physicsClientId=self._id
        )
        return np.array(state[4])

    @property
    def pending_start_time(self):
        """float: simulated time (s) at which the waiting trajectory starts.

        nan when none waits.
        """
        return float('nan') if self._pending is None else self._pending.start_time

    def commanded_state(self):
        """State, fields shape (5,): what the controller tracks now."""
        return self._command_at(self.time)

    def _command_at(self, at):
        """The state commanded at simulated time ``at`` >= now (s).

        Commanded by the running trajectory or the hold (what runs now carries on until ``at``).
        """
        execution = self._execution
        if execution is None:
            return self._hold
        return execution.desired(at)

    def command_timeline(self):
        """The command from now on, as samples whose quintic Hermite interpolant it is.

        Returns
        -------
        Samples
            ``times`` shape (m,) from 0 (now) in s, strictly increasing; positions, velocities,
            accelerations shape (m, 5). The interpolant (``make_hermite``) equals the command on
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
        running, waiting = self._execution, self._pending
        switch = math.inf if waiting is None else waiting.start_time
        if running is not None:
            head = knot_samples(
                running.command, now - running.start_time, switch - running.start_time
            )
            head = head._replace(times=head.times + (running.start_time - now))
        else:
            hold = self._hold
            head = Samples(np.zeros(1), *(np.atleast_2d(value) for value in hold))
        if waiting is None:
            return head
        tail = knot_samples(waiting.command, 0.0)
        tail = tail._replace(times=tail.times + (switch - now))
        # The head ends at the switch (or holds its end until then): its sample there is the
        # waiting command's first one.
        keep = head.times < tail.times[0] - MIN_KNOT_GAP
        return Samples(*(np.concatenate([h[keep], t]) for h, t in zip(head, tail)))

    def take_reports(self):
        """Reports of the trajectories finished or preempted since the last call, oldest first."""
        reports, self._reports = self._reports, []
        return reports

    # -- commanding ------------------------------------------------------------------------------
    def follow(self, times, positions, velocities=None, accelerations=None, start_time=None):
        """Execute a sampled trajectory from now or from ``start_time``.

        It replaces the running one then.

        Parameters
        ----------
        times : array_like, shape (m,)
            Sample times relative to the start (s), >= 0, strictly increasing.
        positions : array_like, shape (m, 5)
            DH joint angles (rad), joints in ``joint_names`` order.
        velocities, accelerations : array_like, shape (m, 5), optional
            rad/s and rad/s^2. Omitted: zero (the arm comes to rest at every sample).
        start_time : float, optional
            Simulated time (s) of the trajectory's t = 0, rounded to the nearest control step, not
            before now. Default: now. A later start waits, replacing a trajectory already waiting.

        Raises
        ------
        ValueError
            Bad shapes or values; a ``start_time`` before now; a broken acceptance rule
            (:func:`~fivebfive_planner.core.follower_contract.accepted_command`); a connection to a
            later first sample beyond the effort limits. The running and the waiting trajectory
            then carry on.
        """
        samples = Samples(
            finite_array('times', times, ndim=1),
            positions,
            velocities,
            accelerations,
        )
        start_step = self._start_step(start_time)
        current = self._command_at(start_step * self.time_step)
        command = accepted_command(samples, current, self._rules)
        dof = len(self.joint_names)
        waiting, self._pending = (
            self._pending,
            _Execution(command, start_step, self.time_step, dof),
        )
        if waiting is not None:
            # Replaced before its start: nothing executed.
            self._reports.append(
                waiting.report(self.joint_names, np.zeros(dof), self.time, 'preempted')
            )
        self._timeline_version += 1
        self._start_if_due()

    def abort(self):
        """Stop the running trajectory and drop a waiting one; hold the commanded position at rest.

        The running one is reported with outcome ``'aborted'`` and its figures so far, a waiting
        one as aborted after 0 s. Nothing to abort: nothing happens.
        """
        if self._pending is not None:
            waiting, self._pending = self._pending, None
            self._reports.append(
                waiting.report(
                    self.joint_names,
                    np.zeros(len(self.joint_names)),
                    self.time,
                    'aborted',
                )
            )
            self._timeline_version += 1
        if self._execution is not None:
            self._finish('aborted')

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
    def step(self, steps=1):
        """Advance ``steps`` control and physics steps of ``time_step`` each."""
        remaining = int(steps)
        while remaining > 0:
            self._start_if_due()
            count = min(remaining, STEP_BLOCK, self._steps_to_next_event())
            self._run(count)
            remaining -= count
        self._start_if_due()

    def run(self, duration):
        """Advance by ``duration`` seconds (rounded to whole steps)."""
        self.step(int(round(float(duration) / self.time_step)))

    def _steps_to_next_event(self):
        """Steps until the running trajectory ends or the waiting one starts (>= 1)."""
        events = [math.inf]
        if self._execution is not None:
            events.append(self._execution.end_step)
        if self._pending is not None:
            events.append(self._pending.start_step)
        return max(1, min(events) - self._steps)

    def _start_if_due(self):
        """Retire a finished trajectory; start the waiting one at its step.

        The waiting one preempts the running one.
        """
        if self._execution is not None and self._steps >= self._execution.end_step:
            self._finish('completed')
        if self._pending is None or self._steps < self._pending.start_step:
            return
        if self._execution is not None:
            self._finish('preempted')
        self._execution, self._pending = self._pending, None
        self._timeline_version += 1

    def _run(self, count):
        """``count`` control and physics steps, with no trajectory starting or ending between."""
        execution = self._execution
        if execution is None:
            rows = [[values.tolist()] * count for values in self._hold]
        else:
            rows = execution.desired_rows(self._steps, count)
        body, joints, client = self._body, self._joints, self._id
        kp, kd = self._kp, self._kd
        lower, upper = self._effort_lower, self._effort_upper
        get_states = pybullet.getJointStates
        inverse_dynamics = pybullet.calculateInverseDynamics
        apply = pybullet.setJointMotorControlArray
        step = pybullet.stepSimulation
        measured, torques_applied = [], []
        efforts = self._efforts
        for q_d, v_d, a_d in zip(*rows):
            states = get_states(body, joints, physicsClientId=client)
            q = [s[0] for s in states]
            v = [s[1] for s in states]
            command = [
                a + kp * (qd - qi) + kd * (vd - vi)
                for a, qd, qi, vd, vi in zip(a_d, q_d, q, v_d, v)
            ]
            torques = inverse_dynamics(body, q, v, command, physicsClientId=client)
            efforts = [min(max(t, lo), hi) for t, lo, hi in zip(torques, lower, upper)]
            apply(body, joints, pybullet.TORQUE_CONTROL, forces=efforts, physicsClientId=client)
            step(physicsClientId=client)
            measured.append(q)
            torques_applied.append(torques)
        self._efforts = efforts
        self._steps += count
        if execution is not None:
            execution.record(rows[0], measured, torques_applied, self.max_effort)

    def _finish(self, outcome):
        """Close the running execution: report it and hold where it was commanded to be now."""
        execution = self._execution
        now = self.time
        desired = execution.desired(now)
        measured = self.joint_states().positions
        self._reports.append(
            execution.report(self.joint_names, desired.positions - measured, now, outcome)
        )
        # Completed: the command is at rest at its end. Preempted: the waiting trajectory takes
        # over from this very state. Aborted: the arm is stopped where it was commanded to be.
        zeros = np.zeros_like(desired.positions)
        self._hold = desired if outcome == 'preempted' else State(desired.positions, zeros, zeros)
        self._execution = None
        self._timeline_version += 1
