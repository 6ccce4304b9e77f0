"""The simulated experiment: plans executed on the simulated arm, and what that measured.

:class:`Experiment` starts the planner and bridge nodes as child processes with a client node,
proves with a hold at the first waypoint that plans reach the bridge, executes a method's plan
while recording it (:meth:`Experiment.execute_plan`) and brings the arm back to the first waypoint
(:meth:`Experiment.return_to_start`). :func:`measured_execution` gives tracking and torque figures
of a recording against the plan.
"""

import contextlib
import os
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.core import plan_5b5
from fivebfive_planner.node.conversions import seconds, to_joint_trajectory_msg, to_waypoints_msg
from fivebfive_planner.ros.dds_profile import select_dds_profile

from ..conversions import report_from_diagnostics
from .client import REPLY_TIMEOUT, Client, Recording
from .errors import DemoError, ReplyTimeout
from .methods import METHODS
from .processes import ChildProcesses, node_command, ros_arguments

STARTUP_TIMEOUT = 60.0  # s of wall time for both child processes to come up on a loaded machine
# Wall seconds allowed per simulated second of execution, beyond REPLY_TIMEOUT: fast mode runs
# many times faster than real time, so this leaves room for a loaded machine.
EXECUTION_SLOWDOWN = 2.0
# rad: a plan that ends this close to the first waypoint needs no return move
AT_START_TOLERANCE = 1e-6
# The bridge refuses a jump of more than this (its default start_velocity_tolerance, rad/s) ...
BRIDGE_VELOCITY_TOLERANCE = 0.05
# ... so for a plan that starts or stops moving (the B-spline) it is raised to this multiple of the
# jump.
VELOCITY_TOLERANCE_HEADROOM = 1.25
RETURN_SAMPLE_PERIOD = 0.01  # s
SETTLE_TIME = 0.5  # s of simulated time recorded after a motion ends
STATE_PERIOD = 0.01  # s between the bridge's states (its default state_rate)
END_WAITS = 100  # at most, for the streams to end together
HANDSHAKE_HOLD = 0.2  # s: the hold at the first waypoint that proves planner -> bridge works
HANDSHAKE_RETRY = 3.0  # s before the hold is requested again
SAMPLE_PERIOD = 0.01  # s: the planner's sample_period, the bridge interpolates between samples
PLANNER_NODE, BRIDGE_NODE = 'fivebfive_planner', 'fivebfive_sim_bridge'


def _plan_arrays(msg, joint_names):
    """A received JointTrajectory as ``times`` (m,) and positions (m, dof).

    Positions are in ``joint_names`` order.
    """
    columns = [list(msg.joint_names).index(name) for name in joint_names]
    times = np.array([seconds(point.time_from_start) for point in msg.points])
    positions = np.array([point.positions for point in msg.points])[:, columns]
    return times, positions


def _report_figures(status):
    """The bridge's execution report as plain values (lists per joint, for the JSON record).

    Its errors are against the bridge's command, which blends a start jump away;
    :func:`measured_execution` measures against the plan itself.
    """
    return {
        key: value.tolist() if isinstance(value, np.ndarray) else value
        for key, value in report_from_diagnostics(status).items()
    }


def measured_execution(recording, trajectory, max_effort):
    """Tracking and torque figures of one execution from recorded joint_states, against the plan.

    Parameters
    ----------
    recording : Recording
        joint_states of the motion and the SETTLE_TIME after it (the plan holds its end position
        then).
    trajectory : Trajectory
        The plan, time from the start of the motion.
    max_effort : ndarray, shape (dof,)
        The joints' effort limits (N m).

    Returns
    -------
    dict
        Per joint: ``rms_error``, ``max_error`` (rad, planned - measured), ``peak_effort`` (N m),
        ``effort_squared_integral`` (N^2 m^2 s, trapezoidal over the samples), ``peak_effort_rate``
        (N m/s, between samples); their largest (or total) over joints, ``peak_effort_rate_joint``
        (its index); ``peak_effort_fraction`` (of the joint's effort limit), ``samples``,
        ``window_s``.
    """
    times, efforts = recording.state_times, recording.state_efforts
    if times.size < 2:
        raise DemoError(f"only {times.size} joint_states were recorded during the motion")
    error = np.abs(trajectory(times) - recording.state_positions)
    rms, peak_error = np.sqrt(np.mean(error**2, axis=0)), error.max(axis=0)
    peak_effort = np.abs(efforts).max(axis=0)
    steps = np.diff(times)[:, None]
    effort_integral = np.sum((efforts[1:] ** 2 + efforts[:-1] ** 2) / 2 * steps, axis=0)
    # Gravity dominates the torque itself; a shock shows in how fast the torque changes.
    peak_rate = np.abs(np.diff(efforts, axis=0) / steps).max(axis=0)
    return {
        'rms_error': rms.tolist(),
        'max_error': peak_error.tolist(),
        'peak_effort': peak_effort.tolist(),
        'effort_squared_integral': effort_integral.tolist(),
        'peak_effort_rate': peak_rate.tolist(),
        'rms_error_max': float(rms.max()),
        'max_error_max': float(peak_error.max()),
        'peak_effort_max': float(peak_effort.max()),
        'effort_squared_integral_total': float(effort_integral.sum()),
        'peak_effort_rate_max': float(peak_rate.max()),
        'peak_effort_rate_joint': int(np.argmax(peak_rate)),
        'peak_effort_fraction': float(np.max(peak_effort / max_effort)),
        'samples': int(times.size),
        'window_s': float(times[-1]),
    }


class Experiment:
    """Planner and bridge processes plus the client: executes plans and records what happens.

    Use as a context manager: leaving it stops the processes, whatever happened. A ``recorder``
    (:class:`~.bag.BagRecorder`), when given, gets every message the client receives. ``robot``
    (:class:`~.robots.DemoRobot`) gives both nodes its parameters; the arm starts at
    ``first_positions`` (shape (dof,)).

    Attributes
    ----------
    namespace : str
        This run's own ROS namespace of the nodes.
    log_dir : Path
        Where the child processes' logs go (``<out_dir>/logs``).
    startup_seconds : float or None
        Wall time from starting the processes until a plan reached the bridge (once entered).
    """

    def __init__(self, out_dir, robot, first_positions, recorder=None):
        # DDS stays on this machine for the client and every child (scripts/with-loopback sets it
        # too).
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        # The Fast DDS profile of the nodes' entry points, for the client and every child.
        select_dds_profile()
        self.namespace = f"/fivebfive_demo_{os.getpid()}"
        self.log_dir = Path(out_dir) / 'logs'
        self.startup_seconds = None
        self._children = ChildProcesses(self.log_dir)
        self._first = np.asarray(first_positions, dtype=float)
        self._client = None
        self._recorder = recorder
        self._robot = robot
        self.joint_names = robot.joint_names
        self._planner_status = f"{self.namespace}/{PLANNER_NODE}: trajectory planning"
        # Both nodes name their statuses by their full names: this run's namespace keeps another
        # demo's nodes on the same domain from answering for them.
        self._bridge_node = BRIDGE_NODE
        self._bridge_trajectory = f"{self.namespace}/{BRIDGE_NODE}: trajectory"
        self._bridge_execution = f"{self.namespace}/{BRIDGE_NODE}: execution"
        self._velocity_tolerance = BRIDGE_VELOCITY_TOLERANCE

    def __enter__(self):
        try:
            self._start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()

    def end_recording(self):
        """Let the recorded streams end together (for the bag).

        The bridge idles in real time, so the client's backlog drains: wait until joint_states
        and tool_position end within a state of each other (each wait: both past the newest
        state so far).
        """
        client = self._client
        for _ in range(END_WAITS):
            client.wait_past(client.states[-1][0])
            if abs(client.tools[-1][0] - client.states[-1][0]) <= 1.5 * STATE_PERIOD:
                return

    def close(self):
        """Close the client node, then stop the child processes."""
        try:
            if self._client is not None:
                self._client.close()
                self._client = None
        finally:
            self._children.close()

    def _start(self):
        started = time.monotonic()
        planner = node_command('planner_node', 'fivebfive_planner.node.planner_node')
        bridge = node_command('bridge_node', 'fivebfive_sim_bridge.bridge_node')
        # On the bridge's simulated time, so that both read the follower's stamps alike.
        self._children.start(
            'planner',
            planner
            + ros_arguments(
                self.namespace,
                {
                    'sample_period': SAMPLE_PERIOD,
                    'use_sim_time': True,
                    **self._robot.planner_parameters(),
                },
            ),
        )
        # Stamps in simulated time, the arm resting at the first waypoint; real time while idle
        # (fast mode only for the motions, :meth:`_fast`), so the idle stream stays 100 states/s.
        self._children.start(
            'bridge',
            bridge
            + ros_arguments(
                self.namespace,
                {
                    'real_time_factor': 1.0,
                    'publish_clock': True,
                    'initial_positions': self._first,
                    'start_velocity_tolerance': BRIDGE_VELOCITY_TOLERANCE,
                    **self._robot.bridge_parameters(),
                },
                node_name=self._bridge_node,
            ),
        )
        self._client = Client(self.namespace, self._children, self._recorder)
        client = self._client
        client.status_names.update(
            (self._planner_status, self._bridge_trajectory, self._bridge_execution)
        )
        client.simulated_status_names.update((self._bridge_trajectory, self._bridge_execution))

        def ready():
            # The client's own endpoints count too: it subscribes to planned_trajectory (the plans)
            # and publishes on it (the return moves).
            return (
                client.waypoints.get_subscription_count() >= 1  # planner
                and client.trajectory.get_subscription_count() >= 2  # bridge, client
                and client.node.count_publishers(f"{self.namespace}/planned_trajectory") >= 2
                and client.node.count_publishers('/diagnostics') >= 2  # planner, bridge
                and len(client.states) > 0
            )

        client.wait_for(ready, STARTUP_TIMEOUT, "the planner and bridge nodes to come up")
        self._handshake(time.monotonic() + STARTUP_TIMEOUT)
        self.startup_seconds = time.monotonic() - started

    def _handshake(self, deadline):
        """Plan and execute a hold at the first waypoint until it works end to end.

        The client sees its own endpoints match, not whether the planner's publisher has found the
        bridge's subscription (discovery runs per pair): a plan sent before that is lost. A hold at
        the start pose is harmless, so it is simply requested again until the bridge reports
        executing one.
        """
        client = self._client
        client.set_parameters(PLANNER_NODE, METHODS['5b5'].parameters())  # plans any n >= 2
        hold = to_waypoints_msg(
            self.joint_names, [0.0, HANDSHAKE_HOLD], np.stack([self._first, self._first])
        )
        while True:
            bridge_since = client.simulated_time
            request = client.request(hold)
            try:
                client.take_answer(self._planner_status, request, HANDSHAKE_RETRY)
                client.take_status(self._bridge_execution, bridge_since, HANDSHAKE_RETRY)
                client.wait_for(
                    lambda: client.plans, HANDSHAKE_RETRY, "the hold's planned_trajectory"
                )
                return
            except ReplyTimeout:
                if time.monotonic() > deadline:
                    raise DemoError(
                        "the bridge never executed a plan from the planner: "
                        f"planner log:\n{self._children.log_tail('planner')}\n"
                        f"bridge log:\n{self._children.log_tail('bridge')}"
                    ) from None

    def execute_plan(self, method, times, positions, boundary_velocity):
        """Plan ``method`` in the planner node and execute it on the bridge.

        Parameters
        ----------
        method : Method
        times : ndarray, shape (n,)
        positions : ndarray, shape (n, dof)
        boundary_velocity : float
            Largest |v| at the start or end of the plan (rad/s): above the bridge's tolerance, the
            tolerance is raised for this run so the jump can be executed and measured.

        Returns
        -------
        outcome : dict
            ``planner`` (the planner's diagnostics values), ``bridge`` (the execution report's
            figures) or ``rejected`` (who and why), and ``bridge_start_velocity_tolerance``.
        recording : Recording or None
        """
        client = self._client
        client.set_parameters(PLANNER_NODE, method.parameters())
        tolerance = max(BRIDGE_VELOCITY_TOLERANCE, VELOCITY_TOLERANCE_HEADROOM * boundary_velocity)
        self._set_velocity_tolerance(tolerance)
        outcome = {'bridge_start_velocity_tolerance': tolerance}
        client.plans.clear()
        with self._fast():
            bridge_since = client.simulated_time
            request = client.request(to_waypoints_msg(self.joint_names, times, positions))
            _, status = client.take_answer(self._planner_status, request)
            values = {item.key: item.value for item in status.values}
            if status.level != DiagnosticStatus.OK:
                outcome['rejected'] = {'by': 'planner', 'reason': status.message}
                return outcome, None
            outcome['planner'] = values
            client.wait_for(lambda: client.plans, REPLY_TIMEOUT, "planned_trajectory")
            plan_times, plan_positions = _plan_arrays(client.plans[-1], self.joint_names)
            recording = self._run_on_bridge(plan_times, bridge_since, outcome)
        if recording is None:
            return outcome, None
        recording.plan_times, recording.plan_positions = plan_times, plan_positions
        return outcome, recording

    @contextlib.contextmanager
    def _fast(self):
        """The bridge in fast mode for a motion, back in real time after it.

        Not after an error: the demo stops then, and the error is what it reports.
        """
        self._client.set_parameters(self._bridge_node, {'real_time_factor': 0.0})
        yield
        self._client.set_parameters(self._bridge_node, {'real_time_factor': 1.0})

    def _set_velocity_tolerance(self, tolerance):
        if tolerance != self._velocity_tolerance:
            self._client.set_parameters(
                self._bridge_node, {'start_velocity_tolerance': float(tolerance)}
            )
            self._velocity_tolerance = tolerance

    def _run_on_bridge(self, sample_times, since, outcome):
        """Wait for the bridge to accept and finish the trajectory sent at ``since``.

        ``since`` is simulated time; ``sample_times`` (s, shape (m,)) are the trajectory's; the
        acceptance must name as many points.
        """
        client = self._client
        duration = float(sample_times[-1])
        start, status = client.take_status(self._bridge_trajectory, since)
        if status.level != DiagnosticStatus.OK:
            outcome['rejected'] = {'by': 'bridge', 'reason': status.message}
            return None
        accepted = {item.key: item.value for item in status.values}
        if int(accepted['points']) != sample_times.size:
            raise DemoError(
                f"the bridge accepted a trajectory of {accepted['points']} points while one of "
                f"{sample_times.size} was sent ({status.message})"
            )
        # Forget the idle stream before the start (samples after it may already be in).
        client.states[:] = [state for state in client.states if state[0] >= start]
        client.tools[:] = [tool for tool in client.tools if tool[0] >= start]
        end, status = client.take_status(
            self._bridge_execution,
            start,
            REPLY_TIMEOUT + EXECUTION_SLOWDOWN * duration,
            f"the bridge's execution report ({duration:.3g} s of motion)",
        )
        outcome['bridge'] = _report_figures(status)
        # Keep recording while the arm settles: a plan that ends moving is stopped by the bridge
        # then.
        window_end = max(end, start + duration) + SETTLE_TIME
        client.wait_past(window_end)
        return self._recording(start, window_end)

    def _recording(self, start, end):
        client = self._client
        states = [state for state in client.states if start <= state[0] <= end]
        tools = [tool for tool in client.tools if start <= tool[0] <= end]
        columns = [states[0][1].index(name) for name in self.joint_names] if states else []
        dof = len(self.joint_names)
        return Recording(
            state_times=np.array([s[0] - start for s in states]),
            state_positions=np.array([s[2][columns] for s in states]).reshape(-1, dof),
            state_efforts=np.array([s[3][columns] for s in states]).reshape(-1, dof),
            tool_positions=np.array([t[1] for t in tools]).reshape(-1, 3),
        )

    def return_to_start(self, end_positions):
        """Bring the arm back to the first waypoint with a rest-to-rest quintic within the limits.

        Parameters
        ----------
        end_positions : ndarray, shape (dof,)
            Where the last execution left the commanded position (its last sample), rad.

        Returns
        -------
        float
            Duration of the return move (s); 0 when the arm is already there.
        """
        if np.max(np.abs(end_positions - self._first)) <= AT_START_TOLERANCE:
            return 0.0
        self._set_velocity_tolerance(BRIDGE_VELOCITY_TOLERANCE)
        move = plan_5b5(None, np.stack([end_positions, self._first]), limits=self._robot.limits)
        samples = move.sample(RETURN_SAMPLE_PERIOD)
        outcome = {}
        with self._fast():
            since = self._client.simulated_time
            self._client.trajectory.publish(
                to_joint_trajectory_msg((0, 0), '', self.joint_names, samples)
            )
            recording = self._run_on_bridge(samples.times, since, outcome)
        if recording is None:
            raise DemoError(
                f"the bridge refused the return move to the first waypoint: "
                f"{outcome['rejected']['reason']}"
            )
        return move.duration
