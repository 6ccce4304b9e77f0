"""A fixed-base arm in headless PyBullet, following sampled joint trajectories (no ROS here).

:class:`ArmSim` puts three parts together and is what the worker process and the benchmarks
drive: the plant and its computed-torque controller (:mod:`fivebfive_sim_bridge.plant`), the
trajectory schedule -- follow, abort, preempt, the command timeline --
(:mod:`fivebfive_sim_bridge.scheduling`), and the execution accounting
(:mod:`fivebfive_sim_bridge.execution_report`). The arm is a
:class:`~fivebfive_sim_bridge.bridge_robot.SimulatedRobot` (the youBot by default): its model
gives the plant its joints, tip link and efforts, and the acceptance rules their ranges, velocity
and acceleration limits (:func:`~fivebfive_sim_bridge.bridge_robot.acceptance_limits`).
"""

import numpy as np
from fivebfive_planner.core import (
    DEFAULT_START_TOLERANCE,
    DEFAULT_START_VELOCITY_TOLERANCE,
    AcceptanceRules,
)

from .bridge_robot import (
    PybulletUrdf,
    SimulatedRobot,
    acceptance_limits,
    load_robot,
    rest_positions,
)
from .execution_report import ExecutionTotals
from .plant import DEFAULT_DAMPING_RATIO, DEFAULT_NATURAL_FREQUENCY, DEFAULT_TIME_STEP, ArmPlant
from .scheduling import STEP_BLOCK, Schedule


class ArmSim:
    """One simulated arm: PyBullet DIRECT, gravity, fixed step, computed-torque control.

    Parameters
    ----------
    robot : SimulatedRobot, str or Path, optional
        The arm, or its URDF file (its own limits); default: the youBot
        (:func:`~fivebfive_sim_bridge.bridge_robot.load_robot`).
    time_step : float
        Physics and control step (s), in (0, 0.01].
    initial_positions : array_like, shape (dof,), optional
        Chain joint positions (rad or m) to start at, at rest. Default:
        :func:`~fivebfive_sim_bridge.bridge_robot.rest_positions` (the youBot's candle pose).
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
    What is accepted and when it runs: :mod:`fivebfive_sim_bridge.scheduling`. Use as a context
    manager or call :meth:`close`; each instance has its own physics client. Not thread-safe: one
    thread at a time (the bridge node holds a lock).
    """

    def __init__(
        self,
        robot=None,
        time_step=DEFAULT_TIME_STEP,
        initial_positions=None,
        natural_frequency=DEFAULT_NATURAL_FREQUENCY,
        damping_ratio=DEFAULT_DAMPING_RATIO,
        start_tolerance=DEFAULT_START_TOLERANCE,
        start_velocity_tolerance=DEFAULT_START_VELOCITY_TOLERANCE,
    ):
        if not isinstance(robot, SimulatedRobot):
            robot = load_robot(urdf_path=str(robot or ''))
        self.robot = robot
        self._file = PybulletUrdf(robot)
        try:
            self._plant = plant = ArmPlant(
                self._file.path, robot.model, time_step, natural_frequency, damping_ratio
            )
        except Exception:
            self._file.close()
            raise
        try:
            rules = AcceptanceRules(
                **acceptance_limits(robot.model),
                start_tolerance=start_tolerance,
                start_velocity_tolerance=start_velocity_tolerance,
                joint_names=plant.joint_names,
            )
            positions = plant.reset(self._initial(initial_positions))
        except Exception:
            self.close()
            raise
        self._schedule = Schedule(plant.time_step, rules, positions)
        self._totals = {}  # Execution -> ExecutionTotals, from acceptance to its end
        self._reports = []

    def _initial(self, positions):
        return rest_positions(self.robot) if positions is None else positions

    def reset(self, initial_positions=None):
        """Put the arm at rest at ``initial_positions`` and hold it there, dropping any trajectory.

        Parameters
        ----------
        initial_positions : array_like, shape (dof,), optional
            Chain joint positions (rad or m) within the ranges. Default: as at construction.

        Raises
        ------
        ValueError
            Wrong shape, not finite, or outside a joint's range.
        """
        positions = self._plant.reset(self._initial(initial_positions))
        self._schedule.reset(positions)
        self._totals.clear()
        self._reports = []

    def close(self):
        """Disconnect the physics client, remove a temporary URDF (idempotent)."""
        self._plant.close()
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- the arm ---------------------------------------------------------------------------------
    @property
    def joint_names(self):
        """Tuple of str: the joints, in the order of every array here."""
        return self._plant.joint_names

    @property
    def time_step(self):
        """float: physics and control step (s)."""
        return self._plant.time_step

    @property
    def urdf_path(self):
        """str: where the URDF came from (its file, or ``robot_description``)."""
        return self.robot.source

    @property
    def published_joint_names(self):
        """Tuple of str: every movable joint, chain first (:meth:`measure`'s order)."""
        return self._plant.published_joint_names

    @property
    def position_lower(self):
        """ndarray, shape (dof,): the model's lower joint limits (rad or m; -inf: none)."""
        return self._plant.position_lower

    @property
    def position_upper(self):
        """ndarray, shape (dof,): the model's upper joint limits (rad or m; inf: none)."""
        return self._plant.position_upper

    @property
    def max_velocity(self):
        """ndarray, shape (dof,): the model's velocity limits (rad/s or m/s; inf: none)."""
        return self._plant.max_velocity

    @property
    def max_effort(self):
        """ndarray, shape (dof,): the URDF's effort limits (N m or N; inf: none)."""
        return self._plant.max_effort

    def joint_states(self):
        """Measured positions (rad), velocities (rad/s) and applied torques (N m).

        The torques are those applied in the last step.
        """
        return self._plant.joint_states()

    def tool_position(self):
        """ndarray, shape (3,): the tip link's origin in the base frame (m)."""
        return self._plant.tool_position()

    def measure(self):
        """One published state as a list of floats (:meth:`.plant.ArmPlant.measure`)."""
        return self._plant.measure()

    @property
    def link_tree(self):
        """LinkTree: every URDF joint, for the links' frames of :meth:`measure`."""
        return self._plant.link_tree

    # -- rules -----------------------------------------------------------------------------------
    @property
    def rules(self):
        """AcceptanceRules: what a trajectory must satisfy (the model's ranges and limits)."""
        return self._schedule.rules

    def update_rules(self, **changes):
        """Change tolerances or bounds of :attr:`rules` (``AcceptanceRules`` field names)."""
        self._schedule.update_rules(**changes)

    @property
    def start_tolerance(self):
        """float: largest start position offset (rad); see :attr:`rules`."""
        return self.rules.start_tolerance

    @property
    def start_velocity_tolerance(self):
        """float: largest start velocity offset and final velocity (rad/s); see :attr:`rules`."""
        return self.rules.start_velocity_tolerance

    # -- the schedule ----------------------------------------------------------------------------
    @property
    def time(self):
        """float: simulated time since start (s)."""
        return self._schedule.time

    @property
    def is_executing(self):
        """bool: a trajectory is running."""
        return self._schedule.running is not None

    @property
    def timeline_version(self):
        """int: changes whenever :meth:`command_timeline` does (not only its starting time)."""
        return self._schedule.timeline_version

    @property
    def pending_start_time(self):
        """float: simulated time (s) at which the waiting trajectory starts.

        nan when none waits.
        """
        return self._schedule.pending_start_time

    def commanded_state(self, at=None):
        """State, fields shape (dof,): what the controller tracks at simulated time ``at``.

        ``at`` (s) not before now; default now. What runs now carries on until then.
        """
        return self._schedule.command_at(self.time if at is None else at)

    def command_timeline(self):
        """Samples: the command from now on (:meth:`.scheduling.Schedule.command_timeline`)."""
        return self._schedule.command_timeline()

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
        positions : array_like, shape (m, dof)
            Joint positions (rad or m), joints in ``joint_names`` order.
        velocities, accelerations : array_like, shape (m, dof), optional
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
        accepted, ended = self._schedule.follow(
            times, positions, velocities, accelerations, start_time
        )
        self._totals[accepted] = ExecutionTotals(self.time_step, self.max_effort)
        self._report(ended)

    def abort(self):
        """Stop the running trajectory and drop a waiting one; hold the commanded position at rest.

        The running one is reported with outcome ``'aborted'`` and its figures so far, a waiting
        one as aborted after 0 s. Nothing to abort: nothing happens.
        """
        self._report(self._schedule.abort())

    def _report(self, ended):
        """Report trajectories that ended now, measuring the arm for those that ran."""
        now = self.time
        for execution, outcome, commanded in ended:
            if commanded is None:
                final_error = np.zeros(len(self.joint_names))
            else:
                final_error = commanded.positions - self._plant.joint_states().positions
            self._reports.append(
                self._totals.pop(execution).report(
                    self.joint_names, final_error, execution.start_time, now, outcome
                )
            )

    # -- running ---------------------------------------------------------------------------------
    def step(self, steps=1):
        """Advance ``steps`` control and physics steps of ``time_step`` each."""
        schedule = self._schedule
        remaining = int(steps)
        while remaining > 0:
            self._report(schedule.start_if_due())
            count = min(remaining, STEP_BLOCK, schedule.steps_to_next_event())
            self._run(count)
            remaining -= count
        self._report(schedule.start_if_due())

    def run(self, duration):
        """Advance by ``duration`` seconds (rounded to whole steps)."""
        self.step(int(round(float(duration) / self.time_step)))

    def _run(self, count):
        """``count`` control and physics steps, with no trajectory starting or ending between."""
        running = self._schedule.running
        rows = self._schedule.command_rows(count)
        measured, torques = self._plant.track(rows)
        self._schedule.advance(count)
        if running is not None:
            self._totals[running].record(rows[0], measured, torques)
