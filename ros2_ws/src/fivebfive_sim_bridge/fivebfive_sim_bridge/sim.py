"""The youBot arm in headless PyBullet, following sampled joint trajectories (no ROS here).

:class:`YoubotSim` owns one PyBullet physics server (DIRECT mode, its own client id, so several can
run in one process), loads the project's URDF with a fixed base, gravity on and a fixed time step,
and runs a joint-space controller at every step.

Trajectory input is sample based -- ``times`` (m,) and positions, velocities, accelerations (m, 5)
-- and interpolated between samples by the core's quintic Hermite interpolant
(:func:`~fivebfive_planner.core.hermite.make_hermite`), so the command matches every sample's
position, velocity and acceleration and is C2 in between.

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
rad, final error <= 3e-6 rad, no effort saturation (``tests/test_sim.py`` keeps the issue's goals,
0.005 and 0.002 rad).

The alternative, PyBullet's POSITION_CONTROL with velocity feed-forward (position gain 0.1-1,
velocity gain 1, force = effort limit), tracked the same plan as closely (RMS 1e-6 to 3e-6 rad),
because it is a constraint solved inside the physics step rather than a controller with physical
gains. Computed torque was chosen because its torques are explicit: the reported efforts are
exactly what the arm received, the clamp to the effort limits is ours and visible
(``saturated_steps``), ``integral tau^2 dt`` means what it says, and the error obeys a known
second-order law.

Semantics
---------
* Idle: the controller holds the last commanded position against gravity.
* A new trajectory starts now or at its ``start_time`` (below); its ``times`` count from there. Its
  first sample, whatever its time, must lie within ``start_tolerance`` (position) and
  ``start_velocity_tolerance`` of the commanded state: a jump is a mechanical shock. At t = 0 the
  small remaining offset is blended out over ``BLEND_TIME`` by a quintic, so the command stays C2;
  a first sample later than 0 is reached from the commanded state by the quintic Hermite connection
  over ``[0, times[0]]``, which must also be within the effort limits (inverse dynamics of the
  commanded motion at ``CONNECTION_EFFORT_SAMPLES`` times), so a short ``times[0]`` cannot turn the
  small offset into a shock.
* A trajectory whose interpolated command (connection or blend included) leaves the position range
  or exceeds the velocity limit anywhere is rejected, as is one that does not end at rest. The
  check is exact and costs O(samples), not O(duration / time_step): each quintic piece's extremes
  are at its ends or at the real roots of its derivative.
* A trajectory may start later (``follow(..., start_time=...)``, on the control-step grid): until
  then the running trajectory (or the hold) carries on, and the checks above use the state
  commanded at the start -- the command is a function of time, so it is known at acceptance. At
  most one trajectory waits; accepting another replaces it (reported as preempted after 0 s).
* A trajectory preempts the running one when it starts; the preempted one's report says
  ``completed=False``.
"""

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet
from fivebfive_planner.core import State
from fivebfive_planner.core.extremes import extreme_times
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.core.validation import finite_array
from fivebfive_planner.share import share_file
from pybullet_utils.bullet_client import BulletClient

PACKAGE_NAME = 'fivebfive_sim_bridge'
URDF_NAME = 'youbot_arm.urdf'
TOOL_LINK = 'tool'
GRAVITY = 9.81
DEFAULT_TIME_STEP = 1e-3
DEFAULT_NATURAL_FREQUENCY = 50.0
DEFAULT_DAMPING_RATIO = 1.0
DEFAULT_START_TOLERANCE = 0.02
DEFAULT_START_VELOCITY_TOLERANCE = 0.05
BLEND_TIME = 0.25
# A sample this close to BLEND_TIME ends the blend itself: a tiny extra piece would be
# ill-conditioned.
BLEND_SNAP = 0.1 * BLEND_TIME
# Times at which the connection to a first sample later than t = 0 is checked against the effort
# limits.
CONNECTION_EFFORT_SAMPLES = 33
# Interpolating between samples may overshoot a limit the samples touch by a hair.
POSITION_SLACK = 1e-6
VELOCITY_SLACK = 1e-3
# Control steps whose command is interpolated at once.
STEP_BLOCK = 200


def default_urdf_path():
    """The package's URDF, ``share/fivebfive_sim_bridge/urdf/youbot_arm.urdf``.

    Next to the sources (editable install) or in ``share/`` (colcon install): see
    :func:`fivebfive_planner.share.share_file`.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If neither place holds it.
    """
    return share_file(PACKAGE_NAME, f'urdf/{URDF_NAME}')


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
        |commanded - measured| position when the trajectory ended or was preempted (rad).
    peak_effort : ndarray
        Maximum |applied torque| (N m).
    effort_squared_integral : ndarray
        Integral of torque^2 over the execution (N^2 m^2 s).
    saturated_steps : ndarray of int
        Control steps in which the effort limit clipped the controller's torque.
    duration : float
        Executed time (s).
    completed : bool
        False when a newer trajectory preempted this one (``duration`` 0 and zero errors when it
        was replaced while waiting for its start).
    """

    joint_names: tuple
    rms_error: np.ndarray
    max_error: np.ndarray
    final_error: np.ndarray
    peak_effort: np.ndarray
    effort_squared_integral: np.ndarray
    saturated_steps: np.ndarray
    duration: float
    completed: bool


class _Execution:
    """Running totals of one trajectory's execution."""

    def __init__(self, command, start_time, dof):
        self.command = command
        self.start_time = start_time
        self._block_start = 0
        self._block = None
        self.squared_error = np.zeros(dof)
        self.max_error = np.zeros(dof)
        self.peak_effort = np.zeros(dof)
        self.effort_squared_integral = np.zeros(dof)
        self.saturated_steps = np.zeros(dof, dtype=int)
        self.steps = 0

    @property
    def end_time(self):
        return self.start_time + self.command.end_time

    def desired(self, now):
        return self.command.state(now - self.start_time)

    def desired_at_step(self, step, time_step):
        """The command at the ``step``-th control step since the start.

        Evaluated in blocks (fast).
        """
        offset = step - self._block_start
        if self._block is None or offset >= len(self._block.positions):
            self._block_start, offset = step, 0
            self._block = self.desired(
                self.start_time + time_step * np.arange(step, step + STEP_BLOCK)
            )
        return State(*(values[offset] for values in self._block))

    def record(self, error, effort, saturated, time_step):
        magnitude = np.abs(error)
        self.squared_error += magnitude**2
        np.maximum(self.max_error, magnitude, out=self.max_error)
        np.maximum(self.peak_effort, np.abs(effort), out=self.peak_effort)
        self.effort_squared_integral += effort**2 * time_step
        self.saturated_steps += saturated
        self.steps += 1

    def report(self, joint_names, final_error, now, completed):
        rms = np.sqrt(self.squared_error / max(self.steps, 1))
        return ExecutionReport(
            tuple(joint_names),
            rms,
            self.max_error.copy(),
            np.abs(final_error),
            self.peak_effort.copy(),
            self.effort_squared_integral.copy(),
            self.saturated_steps.copy(),
            float(now - self.start_time),
            completed,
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
    Use as a context manager or call :meth:`close`; each instance has its own physics client.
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
        self.start_tolerance = start_tolerance
        self.start_velocity_tolerance = start_velocity_tolerance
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
        try:
            self._load(path)
            self.reset(initial_positions)
        except Exception:
            self._client.disconnect()
            raise

    # -- set-up ----------------------------------------------------------------------------------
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
        self._joints = [by_name[name][0] for name in self.joint_names]
        joint_infos = [by_name[name] for name in self.joint_names]
        self.position_lower = np.array([info[8] for info in joint_infos])
        self.position_upper = np.array([info[9] for info in joint_infos])
        self.max_effort = np.array([info[10] for info in joint_infos])
        self.max_velocity = np.array([info[11] for info in joint_infos])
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
        self._efforts = zeros.copy()
        self._execution = None
        self._pending = None
        self._reports = []

    def close(self):
        """Disconnect the physics client (idempotent)."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- reading ---------------------------------------------------------------------------------
    @property
    def time(self):
        """float: simulated time since start (s)."""
        return self._steps * self.time_step

    @property
    def is_executing(self):
        """bool: a trajectory is running."""
        return self._execution is not None

    def joint_states(self):
        """Measured positions (rad), velocities (rad/s) and applied torques (N m).

        The torques are those applied in the last step.
        """
        states = self._client.getJointStates(self._body, self._joints)
        return JointStates(
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            self._efforts.copy(),
        )

    def tool_position(self):
        """ndarray, shape (3,): the tool frame's origin in the base frame (m)."""
        state = self._client.getLinkState(self._body, self._tool, computeForwardKinematics=True)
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

        Commanded by the running trajectory or the hold.
        """
        execution = self._execution
        if execution is None:
            return self._hold
        desired = execution.desired(at)
        if at < execution.end_time:
            return desired
        # What _finish will hold once the trajectory is over.
        zeros = np.zeros_like(desired.positions)
        return State(desired.positions, zeros, zeros)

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
            Sample times relative to now (s), >= 0, strictly increasing.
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
            Bad shapes or values; a ``start_time`` before now; a first sample away from the state
            commanded at the start (at any time); a connection to a later first sample beyond the
            effort limits; a command outside the position range or over the velocity limit; a final
            velocity that is not zero. The running and the waiting trajectory then carry on.
        """
        dof = len(self.joint_names)
        times = finite_array('times', times, ndim=1)
        if times.size == 0:
            raise ValueError("times must hold at least one sample, got none")
        if times[0] < 0:
            raise ValueError(
                f"times must be >= 0 (relative to now), got times[0]={float(times[0])!r}"
            )
        positions = finite_array('positions', positions, ndim=2)
        if positions.shape != (times.size, dof):
            raise ValueError(
                f"positions must have shape ({times.size}, {dof}) for {times.size} times, "
                f"got shape {positions.shape}"
            )
        derivatives = []
        for name, value in (('velocities', velocities), ('accelerations', accelerations)):
            array = (
                np.zeros_like(positions) if value is None else finite_array(name, value, ndim=2)
            )
            if array.shape != positions.shape:
                raise ValueError(
                    f"{name} must have shape {positions.shape} like positions, "
                    f"got shape {array.shape}"
                )
            derivatives.append(array)
        velocities, accelerations = derivatives
        self._check_final_rest(velocities[-1])
        start_step = self._start_step(start_time)
        current = self._command_at(start_step * self.time_step)
        self._check_start(positions[0], velocities[0], current)
        if times[0] == 0:
            command = self._blended(
                make_hermite(times, positions, velocities, accelerations),
                current,
            )
        else:
            command = make_hermite(
                np.concatenate([[0.0], times]),
                np.vstack([current.positions, positions]),
                np.vstack([current.velocities, velocities]),
                np.vstack([current.accelerations, accelerations]),
            )
            self._check_connection_effort(command, float(times[0]))
        self._check_limits(command)
        waiting, self._pending = (
            self._pending,
            _Execution(command, start_step * self.time_step, dof),
        )
        if waiting is not None:
            # Replaced before its start: nothing executed.
            self._reports.append(
                waiting.report(
                    self.joint_names, np.zeros(dof), waiting.start_time, completed=False
                )
            )
        self._start_if_due()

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

    def _check_start(self, first_positions, first_velocities, current):
        """The first sample must be within tolerance of the commanded state, whatever its time."""
        for name, value, tolerance, unit in (
            ('position', current.positions - first_positions, self.start_tolerance, 'rad'),
            (
                'velocity',
                current.velocities - first_velocities,
                self.start_velocity_tolerance,
                'rad/s',
            ),
        ):
            worst = int(np.argmax(np.abs(value)))
            if abs(value[worst]) > tolerance:
                raise ValueError(
                    f"first point's {name} of {self.joint_names[worst]} is "
                    f"{-value[worst]:+.4f} {unit} away from the commanded state "
                    f"(tolerance {tolerance} {unit}): a jump is a mechanical shock"
                )

    @staticmethod
    def _blended(command, current):
        """``command`` plus a quintic that takes the offset ``current - command(0)`` to zero.

        The blend lasts ``BLEND_TIME`` (or ends at a sample within ``BLEND_SNAP`` of it), also past
        the end of a shorter command. The sum is quintic on every piece between the sample times
        and the blend's end, so it is the Hermite interpolant of its own states there (exact, one
        piecewise polynomial for the controller and the limit check).
        """
        offset = State(*(c - f for c, f in zip(current, command.state(0.0))))
        if not any(np.any(value != 0) for value in offset):
            return command
        times = command.breakpoints
        nearest = times[int(np.argmin(np.abs(times - BLEND_TIME)))]
        duration = nearest if abs(nearest - BLEND_TIME) < BLEND_SNAP else BLEND_TIME
        zeros = np.zeros_like(offset.positions)
        blend = make_hermite(
            [0.0, duration],
            [offset.positions, zeros],
            [offset.velocities, zeros],
            [offset.accelerations, zeros],
        )
        knots = np.union1d(times, [duration])
        return make_hermite(
            knots, *(c + b for c, b in zip(command.state(knots), blend.state(knots)))
        )

    def _check_connection_effort(self, command, duration):
        """Reject a connection to a later first sample that needs more than the effort limits.

        The torque is the inverse dynamics of the commanded motion (what the controller feeds
        forward with zero tracking error), at ``CONNECTION_EFFORT_SAMPLES`` evenly spaced times of
        ``[0, duration]``.
        """
        sample_times = np.linspace(0.0, duration, CONNECTION_EFFORT_SAMPLES)
        state = command.state(sample_times)
        torques = np.array(
            [
                self._client.calculateInverseDynamics(
                    self._body, q.tolist(), v.tolist(), a.tolist()
                )
                for q, v, a in zip(*state)
            ]
        )
        beyond = np.abs(torques) > self.max_effort
        if np.any(beyond):
            k, j = (int(i) for i in np.argwhere(beyond)[0])
            raise ValueError(
                f"reaching the first point at t = {duration:.3f} s from the commanded state needs "
                f"{torques[k, j]:+.2f} N m on {self.joint_names[j]} at "
                f"t = {sample_times[k]:.3f} s, beyond its effort limit {self.max_effort[j]:g} "
                "N m: give the first point a later time_from_start"
            )

    def _check_final_rest(self, final_velocity):
        worst = int(np.argmax(np.abs(final_velocity)))
        if abs(final_velocity[worst]) > self.start_velocity_tolerance:
            raise ValueError(
                f"last point's velocity of {self.joint_names[worst]} is "
                f"{float(final_velocity[worst])!r} rad/s: a "
                f"trajectory must end at rest (tolerance {self.start_velocity_tolerance} rad/s)"
            )

    def _check_limits(self, command):
        """Reject a command that leaves the range or breaks the velocity limit anywhere (exact).

        Position is checked at the sample times and where the velocity is zero, velocity at the
        sample times and where the acceleration is zero (core ``extreme_times``). Reports the worst
        excess.
        """
        for name, nu, lower, upper, unit in (
            (
                'position',
                0,
                self.position_lower - POSITION_SLACK,
                self.position_upper + POSITION_SLACK,
                'rad',
            ),
            (
                'velocity',
                1,
                -self.max_velocity * (1 + VELOCITY_SLACK),
                self.max_velocity * (1 + VELOCITY_SLACK),
                'rad/s',
            ),
        ):
            times = extreme_times(command, nu, lower, upper)
            values = command(times, nu)
            excess = np.maximum(values - upper, lower - values)
            if np.any(excess > 0):
                k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
                raise ValueError(
                    f"{name} of {self.joint_names[j]} reaches {values[k, j]:.4f} {unit} "
                    f"at t = {times[k]:.3f} s,"
                    f" outside its limits [{lower[j]:.4f}, {upper[j]:.4f}] {unit}"
                )

    # -- running ---------------------------------------------------------------------------------
    def step(self, steps=1):
        """Advance ``steps`` control and physics steps of ``time_step`` each."""
        for _ in range(int(steps)):
            self._step_once()

    def run(self, duration):
        """Advance by ``duration`` seconds (rounded to whole steps)."""
        self.step(int(round(float(duration) / self.time_step)))

    def _retire_if_done(self):
        if self._execution is not None and self.time >= self._execution.end_time:
            self._finish(completed=True)

    def _start_if_due(self):
        """Retire a finished trajectory; start the waiting one at its time.

        The waiting one preempts the running one.
        """
        self._retire_if_done()
        if self._pending is None or self.time < self._pending.start_time:
            return
        if self._execution is not None:
            self._finish(completed=False)
        self._execution, self._pending = self._pending, None

    def _step_once(self):
        self._start_if_due()
        execution = self._execution
        if execution is None:
            desired = self._hold
        else:
            desired = execution.desired_at_step(execution.steps, self.time_step)
        measured = self._client.getJointStates(self._body, self._joints)
        positions = np.array([s[0] for s in measured])
        velocities = np.array([s[1] for s in measured])
        error = desired.positions - positions
        acceleration = (
            desired.accelerations + self._kp * error + self._kd * (desired.velocities - velocities)
        )
        torques = np.array(
            self._client.calculateInverseDynamics(
                self._body, positions.tolist(), velocities.tolist(), acceleration.tolist()
            )
        )
        efforts = np.minimum(np.maximum(torques, -self.max_effort), self.max_effort)
        self._client.setJointMotorControlArray(
            self._body, self._joints, pybullet.TORQUE_CONTROL, forces=efforts.tolist()
        )
        self._client.stepSimulation()
        self._efforts = efforts
        if execution is not None:
            execution.record(error, efforts, efforts != torques, self.time_step)
        self._steps += 1

    def _finish(self, completed):
        """Close the running execution: report it and hold where it was commanded to be now."""
        execution = self._execution
        now = self.time
        desired = execution.desired(now)
        measured = self.joint_states().positions
        self._reports.append(
            execution.report(self.joint_names, desired.positions - measured, now, completed)
        )
        if completed:
            zeros = np.zeros_like(desired.positions)
            self._hold = State(desired.positions, zeros, zeros)
        else:
            self._hold = desired
        self._execution = None
