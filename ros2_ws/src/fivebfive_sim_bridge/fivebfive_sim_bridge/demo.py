"""``make demo``: the paper's experiment (section 3, Fig. 5-10) on the simulated youBot.

Plans the taught waypoints with every method, executes each plan on the simulated arm, and writes
``report.md``, ``metrics.json`` and the figures to ``--out`` (default ``demo_output/``).

The planner node and the simulation bridge run as separate processes (their console scripts)
talking over DDS; this process is a client node: per method it sets the planner's parameters
through its parameter service, publishes the waypoints, records ``planned_trajectory``,
``joint_states``, ``tool_position`` and ``/diagnostics`` until the bridge reports the execution,
and then brings the arm back to the first waypoint, so every method starts from the same state.
Smoothness figures come from the core (the planner node's trajectory re-planned here with the same
settings; the recorded plan is checked against it); tracking and torque figures from the recorded
``joint_states`` against the plan (the bridge's own execution report is kept in metrics.json too).

All methods use the same waypoint times: the file's, or times assigned from the joint limits,
stretched uniformly when any method would break a limit at them (the report says by how much each
needed).

Usage::

    scripts/with-loopback .venv/bin/python -m fivebfive_sim_bridge.demo [--waypoints FILE]
        [--methods 5b5,353,...] [--out DIR] [--quick] [--plan-only]

(``fivebfive_demo`` is the same entry point as a console script.)
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.cdr import split_seconds
from fivebfive_planner.conversions import seconds, to_joint_trajectory_msg
from fivebfive_planner.core import (
    PlanningError,
    metrics,
    plan_5b5,
    plan_353,
    plan_bspline,
    plan_minjerk,
)
from fivebfive_planner.core.kinematics import YOUBOT, youbot_forward_kinematics
from fivebfive_planner.planner_node import COMMAND_QOS
from fivebfive_planner.waypoints_yaml import (
    TaughtWaypoints,
    WaypointFileError,
    default_waypoints_path,
    load_waypoints,
)
from geometry_msgs.msg import PointStamped
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from . import plots

# The youBot's default limits: the planner node's defaults too, so both plan the same trajectories.
LIMITS = YOUBOT.limits
# Stretch a hair beyond the exact factor, so rounding (e.g. times sent as nanoseconds) stays within
# limits.
TIME_SCALE_MARGIN = 1e-6
QUICK_WAYPOINTS = 4
PLOT_SAMPLES = 2000


class DemoError(RuntimeError):
    """The demo cannot go on (a process died, a reply never came).

    The message says what and why.
    """


class ReplyTimeout(DemoError):
    """A reply did not come in time."""


@dataclass(frozen=True)
class Method:
    """One planner configuration of the comparison.

    How the planner node is set up, and the same in the core.

    Attributes
    ----------
    key : str
        Short name (``--methods``, file names, metrics.json).
    label : str
        For tables and legends.
    planner : str
        The planner node's ``method`` parameter.
    nurbs_degree : int
        Its ``nurbs_degree`` parameter (5-B-5 only).
    optimize : str
        Its ``optimize`` parameter: ``'none'`` or ``'jerk'`` (5-B-5 only).
    """

    key: str
    label: str
    planner: str
    nurbs_degree: int = 3
    optimize: str = 'none'

    def parameters(self):
        """The planner node's parameters for this method, name -> value."""
        return {
            'method': self.planner,
            'nurbs_degree': self.nurbs_degree,
            'optimize': self.optimize,
        }

    def plan(self, times, positions, limits=LIMITS):
        """The core's plan with the planner node's settings: a Trajectory (see the planners' docs).

        Raises
        ------
        DemoError
            When the method cannot plan these waypoints (e.g. 3-5-3 needs at least 4), saying so.
        """
        try:
            if self.planner == '5b5':
                return plan_5b5(
                    times,
                    positions,
                    degree=self.nurbs_degree,
                    limits=limits,
                    optimize=None if self.optimize == 'none' else self.optimize,
                )
            return _BASELINES[self.planner](times, positions, limits=limits)
        except (ValueError, PlanningError) as error:
            raise DemoError(
                f"{self.label} cannot plan these waypoints: {error} (leave it out with --methods)"
            ) from error


_BASELINES = {'353': plan_353, 'bspline': plan_bspline, 'minjerk': plan_minjerk}
METHODS = {
    method.key: method
    for method in (
        Method('5b5', '5-B-5', '5b5'),
        Method('5b5-opt5', '5-B-5 opt. (quintic)', '5b5', nurbs_degree=5, optimize='jerk'),
        Method('5b5-opt3', '5-B-5 opt. (cubic)', '5b5', nurbs_degree=3, optimize='jerk'),
        Method('353', '3-5-3', '353'),
        Method('bspline', 'B-spline', 'bspline'),
        Method('minjerk', 'min-jerk (bound)', 'minjerk'),
    )
}
QUICK_METHODS = ('5b5', '353')
BOUND = METHODS['minjerk']


# -- waypoint times ------------------------------------------------------------------------------
def common_times(taught, methods, limits=LIMITS):
    """Waypoint times every method can keep within ``limits``, and what each method needed.

    Parameters
    ----------
    taught : TaughtWaypoints
    methods : sequence of Method
    limits : Limits

    Returns
    -------
    times : ndarray, shape (n,)
        s from 0: the file's times (or, when it has none, times assigned from the limits),
        stretched uniformly by the largest factor any method needs to respect the limits (1 when
        none does).
    needed : dict of str to float
        Method key -> the uniform stretch that method alone needs at the file's (assigned) times;
        <= 1 means it fits (for assigned times, < 1 means it could go faster).
    """
    assigned = taught.times is None
    times = limits.assign_times(taught.positions) if assigned else taught.times
    # The exact stretch at which each method meets its tightest limit (the planners' own rule).
    needed = {
        method.key: float(limits.scale_factor(method.plan(times, taught.positions, limits=None)))
        for method in methods
    }
    stretch = max(needed.values()) if assigned else max(1.0, max(needed.values()))
    if stretch != 1.0:
        stretch *= 1.0 + TIME_SCALE_MARGIN
    return times * stretch, needed


# -- measuring -----------------------------------------------------------------------------------
def smoothness(trajectory, times, positions, bound_jerk):
    """The core's figures of one planned trajectory, JSON-ready.

    Parameters
    ----------
    trajectory : Trajectory
    times : ndarray, shape (n,)
    positions : ndarray, shape (n, dof)
    bound_jerk : float
        ``∫||q'''||^2 dt`` of the min-jerk plan through the same waypoints (rad^2/s^5).

    Returns
    -------
    dict
        Per-joint lists (``peak_velocity`` ...; ``boundary_velocity`` rows start and end) and the
        largest over joints (``*_max``), ``jerk_squared_integral`` and ``jerk_ratio_to_minjerk``,
        the largest acceleration and jerk jumps, the waypoint error, the duration and the peak
        fraction of each limit.
    """
    figures = metrics(trajectory, (times, positions)).as_dict()
    usage = LIMITS.usage(trajectory)
    figures.update(
        boundary_velocity_max=np.max(figures['boundary_velocity'], axis=1).tolist(),
        boundary_acceleration_max=np.max(figures['boundary_acceleration'], axis=1).tolist(),
        peak_velocity_max=max(figures['peak_velocity']),
        peak_acceleration_max=max(figures['peak_acceleration']),
        peak_jerk_max=max(figures['peak_jerk']),
        jerk_ratio_to_minjerk=figures['jerk_squared_integral'] / bound_jerk,
        limit_fraction={
            kind: float(np.max(fractions)) for kind, fractions in usage._asdict().items()
        },
    )
    return figures


def timed_plan(method, times, positions):
    """The method's core plan at the common times, and the planning time (s, best of 3 runs)."""
    best, trajectory = np.inf, None
    for _ in range(3):
        started = time.perf_counter()
        trajectory = method.plan(times, positions)
        best = min(best, time.perf_counter() - started)
    return trajectory, best


# -- the simulated experiment --------------------------------------------------------------------
STARTUP_TIMEOUT = 60.0  # s of wall time for both child processes to come up on a loaded machine
REPLY_TIMEOUT = 30.0  # s for a plan, a parameter change or a bridge decision
# Wall seconds allowed per simulated second of execution, beyond REPLY_TIMEOUT (fast mode runs
# ~10x).
EXECUTION_SLOWDOWN = 2.0
STOP_TIMEOUT = 5.0  # s a child gets to exit after SIGINT, then after SIGTERM
AT_START_TOLERANCE = (
    1e-6  # rad: a plan that ends this close to the first waypoint needs no return move
)
# The bridge refuses a jump of more than this (its default start_velocity_tolerance, rad/s) ...
BRIDGE_VELOCITY_TOLERANCE = 0.05
# ... so for a plan that starts or stops moving (the B-spline) it is raised to this multiple of the
# jump.
VELOCITY_TOLERANCE_HEADROOM = 1.25
RETURN_SAMPLE_PERIOD = 0.01  # s
SETTLE_TIME = 0.5  # s of simulated time recorded after a motion ends
HANDSHAKE_HOLD = 0.2  # s: the hold at the first waypoint that proves planner -> bridge works
HANDSHAKE_RETRY = 3.0  # s before the hold is requested again
SAMPLE_PERIOD = 0.01  # s: the planner's sample_period, the bridge interpolates between samples
PLANNER_NODE, BRIDGE_NODE = 'fivebfive_planner', 'fivebfive_sim_bridge'
LOG_TAIL_LINES = 15


class ChildProcesses:
    """The demo's child processes; :meth:`close` stops each (SIGINT, then SIGTERM, then SIGKILL).

    Parameters
    ----------
    log_dir : Path
        Each child's stdout and stderr go to ``<log_dir>/<name>.log``.
    """

    def __init__(self, log_dir):
        self.log_dir = Path(log_dir)
        self._children = {}

    def start(self, name, command):
        """Start ``command`` (a list) as child ``name``, inheriting the environment."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_dir / f"{name}.log", 'wb')
        try:
            process = subprocess.Popen(
                command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
            )
        finally:
            log.close()  # the child holds its own copy
        self._children[name] = process
        return process

    def check_alive(self):
        """Raise DemoError, with the end of its log, if a child has exited."""
        for name, process in self._children.items():
            if process.poll() is not None:
                raise DemoError(
                    f"the {name} process exited with status {process.returncode}:\n"
                    f"{self.log_tail(name)}"
                )

    def log_tail(self, name):
        """The last LOG_TAIL_LINES lines of child ``name``'s log, indented for an error message."""
        path = self.log_dir / f"{name}.log"
        lines = path.read_text(errors='replace').splitlines() if path.exists() else []
        return '\n'.join(f"  | {line}" for line in lines[-LOG_TAIL_LINES:]) or '  | (no output)'

    def close(self):
        """Stop every running child: SIGINT, then SIGTERM, then SIGKILL, STOP_TIMEOUT s apart."""
        running = [process for process in self._children.values() if process.poll() is None]
        for stop in (
            lambda p: p.send_signal(signal.SIGINT),
            lambda p: p.terminate(),
            lambda p: p.kill(),
        ):
            for process in running:
                stop(process)
            deadline = time.monotonic() + STOP_TIMEOUT
            for process in running:
                try:
                    process.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
            running = [process for process in running if process.poll() is None]
            if not running:
                break
        self._children.clear()


def _node_command(script, module):
    """The command that runs a node: the venv's console script ``script`` (next to this Python).

    Without that script, ``python -m module``.
    """
    path = Path(sys.executable).parent / script
    return [str(path)] if path.exists() else [sys.executable, '-m', module]


def _ros_arguments(namespace, parameters, node_name=None):
    arguments = ['--ros-args', '-r', f'__ns:={namespace}']
    if node_name is not None:
        arguments += ['-r', f'__node:={node_name}']
    for name, value in parameters.items():
        arguments += ['-p', f'{name}:={_yaml_value(value)}']
    return arguments


def _yaml_value(value):
    """A parameter value as ``-p name:=value`` expects it (YAML)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple, np.ndarray)):
        return '[' + ', '.join(repr(float(v)) for v in value) + ']'
    return str(value)


@dataclass
class Recording:
    """What the client saw during one execution; times are simulated seconds from its start."""

    plan_times: np.ndarray = None
    plan_positions: np.ndarray = None
    state_times: np.ndarray = None
    state_positions: np.ndarray = None
    state_efforts: np.ndarray = None
    tool_positions: np.ndarray = None


class _Client:
    """The demo's ROS side.

    A node in its own context that drives the planner and bridge processes.
    """

    def __init__(self, namespace, children):
        self._children = children
        self._namespace = namespace
        self._context = Context()
        # The demo's own SIGTERM handler (and Python's SIGINT) must stay in charge of stopping:
        # rclpy's handlers would shut this context down under the running client and swallow the
        # signal.
        rclpy.init(context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node('fivebfive_demo', namespace=namespace, context=self._context)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        # State streams arrive ~10x faster than real time: a deep queue keeps every sample.
        stream_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE
        )
        self.waypoints = self.node.create_publisher(JointTrajectory, 'waypoints', COMMAND_QOS)
        self.trajectory = self.node.create_publisher(
            JointTrajectory, 'planned_trajectory', COMMAND_QOS
        )
        self.plans, self.states, self.tools, self.statuses = [], [], [], []
        self.node.create_subscription(
            JointTrajectory, 'planned_trajectory', self.plans.append, COMMAND_QOS
        )
        self.node.create_subscription(JointState, 'joint_states', self._on_state, stream_qos)
        self.node.create_subscription(PointStamped, 'tool_position', self._on_tool, stream_qos)
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, COMMAND_QOS
        )
        self._parameter_clients = {}
        self.status_names = set()
        # The bridge stamps in simulated time: the newest stamp received from it (states, tools,
        # the statuses named here). Its answer to a request sent now is stamped at or after it.
        self.simulated_status_names = set()
        self.simulated_time = 0.0

    # -- receiving -------------------------------------------------------------------------------
    def _on_state(self, msg):
        stamp = seconds(msg.header.stamp)
        self.states.append((stamp, list(msg.name), np.array(msg.position), np.array(msg.effort)))
        self.simulated_time = max(self.simulated_time, stamp)

    def _on_tool(self, msg):
        stamp = seconds(msg.header.stamp)
        self.tools.append((stamp, (msg.point.x, msg.point.y, msg.point.z)))
        self.simulated_time = max(self.simulated_time, stamp)

    def _on_diagnostics(self, msg):
        stamp = seconds(msg.header.stamp)
        for status in msg.status:
            if status.name in self.status_names:
                self.statuses.append((stamp, status))
                if status.name in self.simulated_status_names:
                    self.simulated_time = max(self.simulated_time, stamp)

    def wait_for(self, predicate, timeout, what):
        """Spin until ``predicate()`` is true.

        Raises DemoError after ``timeout`` s or when a child dies.
        """
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise ReplyTimeout(f"timed out after {timeout:.0f} s waiting for {what}")
            self._children.check_alive()
            self._executor.spin_once(timeout_sec=0.02)

    def take_status(self, name, since, timeout=REPLY_TIMEOUT, what=None):
        """Spin until a status named ``name`` stamped at or after ``since`` arrives.

        Removes and returns the oldest such ``(stamp, status)``. Statuses of other names stay
        (topics from different nodes may arrive in any order); older ones of this name are answers
        to earlier requests.
        """

        def found():
            return next(
                (
                    i
                    for i, (stamp, status) in enumerate(self.statuses)
                    if status.name == name and stamp >= since
                ),
                None,
            )

        self.wait_for(
            lambda: found() is not None, timeout, what or f"a /diagnostics status {name!r}"
        )
        return self.statuses.pop(found())

    def now(self):
        """The client's ROS time (s).

        The planner stamps its statuses on the same (system) clock.
        """
        return self.node.get_clock().now().nanoseconds * 1e-9

    def wait_past(self, stamp):
        """Spin until joint_states and tool_position stamped after ``stamp`` arrive.

        Then all earlier ones are in.
        """
        self.wait_for(
            lambda: (
                self.states
                and self.states[-1][0] > stamp
                and self.tools
                and self.tools[-1][0] > stamp
            ),
            REPLY_TIMEOUT,
            "the bridge's state after the motion",
        )

    # -- commanding ------------------------------------------------------------------------------
    def set_parameters(self, node_name, values):
        """Set parameters of ``node_name`` (in the demo's namespace) atomically.

        Raises DemoError on refusal.
        """
        client = self._parameter_clients.get(node_name)
        if client is None:
            client = self.node.create_client(
                SetParametersAtomically, f"{self._namespace}/{node_name}/set_parameters_atomically"
            )
            self._parameter_clients[node_name] = client
        self.wait_for(client.service_is_ready, REPLY_TIMEOUT, f"{node_name}'s parameter service")
        request = SetParametersAtomically.Request(
            parameters=[
                Parameter(name, value=value).to_parameter_msg() for name, value in values.items()
            ]
        )
        future = client.call_async(request)
        self.wait_for(future.done, REPLY_TIMEOUT, f"{node_name} to set {values}")
        result = future.result().result
        if not result.successful:
            raise DemoError(f"{node_name} refused the parameters {values}: {result.reason}")

    def close(self):
        self._executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self._context)


def _waypoints_msg(joint_names, times, positions):
    """The taught waypoints as the planner's request.

    ``time_from_start`` set, no header stamp (start now).
    """
    sec, nanosec = split_seconds(times)
    return JointTrajectory(
        joint_names=list(joint_names),
        points=[
            JointTrajectoryPoint(positions=q, time_from_start=Duration(sec=s, nanosec=ns))
            for q, s, ns in zip(positions.tolist(), sec.tolist(), nanosec.tolist())
        ],
    )


def _plan_arrays(msg, joint_names):
    """A received JointTrajectory as ``times`` (m,) and positions (m, dof).

    Positions are in ``joint_names`` order.
    """
    columns = [list(msg.joint_names).index(name) for name in joint_names]
    times = np.array([seconds(point.time_from_start) for point in msg.points])
    positions = np.array([point.positions for point in msg.points])[:, columns]
    return times, positions


def _report_figures(status, joint_names):
    """The bridge's execution report as lists per joint.

    Keys are ``<quantity>.<joint>`` (see its conversions). Its errors are against the bridge's
    command, which blends a start jump away; :func:`measured_execution` measures against the plan
    itself.
    """
    values = {item.key: item.value for item in status.values}
    figures = {
        'completed': values.get('completed') == 'True',
        'duration': float(values['duration']),
    }
    for quantity in (
        'rms_error',
        'max_error',
        'final_error',
        'peak_effort',
        'effort_squared_integral',
        'saturated_steps',
    ):
        figures[quantity] = [float(values[f'{quantity}.{joint}']) for joint in joint_names]
    return figures


def measured_execution(recording, trajectory):
    """Tracking and torque figures of one execution from recorded joint_states, against the plan.

    Parameters
    ----------
    recording : Recording
        joint_states of the motion and the SETTLE_TIME after it (the plan holds its end position
        then).
    trajectory : Trajectory
        The plan, time from the start of the motion.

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
        'peak_effort_fraction': float(np.max(peak_effort / YOUBOT.max_effort)),
        'samples': int(times.size),
        'window_s': float(times[-1]),
    }


class Experiment:
    """Planner and bridge processes plus the client: executes plans and records what happens.

    Use as a context manager: leaving it stops the processes, whatever happened.
    """

    def __init__(self, out_dir, first_positions):
        # DDS stays on this machine for the client and every child (scripts/with-loopback sets it
        # too).
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self._namespace = f"/fivebfive_demo_{os.getpid()}"
        self._children = ChildProcesses(Path(out_dir) / 'logs')
        self._first = np.asarray(first_positions, dtype=float)
        self._client = None
        self.joint_names = YOUBOT.joint_names
        self._planner_status = f"{self._namespace}/{PLANNER_NODE}: trajectory planning"
        # Both nodes name their statuses by their full names: this run's namespace keeps another
        # demo's nodes on the same domain from answering for them.
        self._bridge_node = BRIDGE_NODE
        self._bridge_trajectory = f"{self._namespace}/{BRIDGE_NODE}: trajectory"
        self._bridge_execution = f"{self._namespace}/{BRIDGE_NODE}: execution"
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
        planner = _node_command('planner_node', 'fivebfive_planner.planner_node')
        bridge = _node_command('bridge_node', 'fivebfive_sim_bridge.bridge_node')
        self._children.start(
            'planner', planner + _ros_arguments(self._namespace, {'sample_period': SAMPLE_PERIOD})
        )
        # Fast mode, stamps in simulated time, the arm resting at the first waypoint.
        self._children.start(
            'bridge',
            bridge
            + _ros_arguments(
                self._namespace,
                {
                    'real_time_factor': 0.0,
                    'publish_clock': True,
                    'initial_positions': self._first,
                    'start_velocity_tolerance': BRIDGE_VELOCITY_TOLERANCE,
                },
                node_name=self._bridge_node,
            ),
        )
        self._client = _Client(self._namespace, self._children)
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
                and client.node.count_publishers(f"{self._namespace}/planned_trajectory") >= 2
                and client.node.count_publishers('/diagnostics') >= 2  # planner, bridge
                and len(client.states) > 0
            )

        client.wait_for(ready, STARTUP_TIMEOUT, "the planner and bridge nodes to come up")
        self._handshake(time.monotonic() + STARTUP_TIMEOUT)
        _progress(
            f"planner and bridge processes up in {time.monotonic() - started:.1f} s "
            f"(namespace {self._namespace}, logs in {self._children.log_dir})"
        )

    def _handshake(self, deadline):
        """Plan and execute a hold at the first waypoint until it works end to end.

        The client sees its own endpoints match, not whether the planner's publisher has found the
        bridge's subscription (discovery runs per pair): a plan sent before that is lost. A hold at
        the start pose is harmless, so it is simply requested again until the bridge reports
        executing one.
        """
        client = self._client
        client.set_parameters(PLANNER_NODE, METHODS['5b5'].parameters())  # plans any n >= 2
        hold = _waypoints_msg(
            self.joint_names, [0.0, HANDSHAKE_HOLD], np.stack([self._first, self._first])
        )
        while True:
            planner_since, bridge_since = client.now(), client.simulated_time
            client.waypoints.publish(hold)
            try:
                client.take_status(self._planner_status, planner_since, HANDSHAKE_RETRY)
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
        planner_since, bridge_since = client.now(), client.simulated_time
        client.waypoints.publish(_waypoints_msg(self.joint_names, times, positions))
        _, status = client.take_status(self._planner_status, planner_since)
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
        outcome['bridge'] = _report_figures(status, self.joint_names)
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
        move = plan_5b5(None, np.stack([end_positions, self._first]), limits=LIMITS)
        samples = move.sample(RETURN_SAMPLE_PERIOD)
        since = self._client.simulated_time
        self._client.trajectory.publish(
            to_joint_trajectory_msg((0, 0), '', self.joint_names, samples)
        )
        outcome = {}
        if self._run_on_bridge(samples.times, since, outcome) is None:
            raise DemoError(
                f"the bridge refused the return move to the first waypoint: "
                f"{outcome['rejected']['reason']}"
            )
        return move.duration


# -- the report ----------------------------------------------------------------------------------
TABLE_COLUMNS = (
    ('method', ''),
    ('start/end |v|', 'rad/s'),
    ('start/end |a|', 'rad/s²'),
    ('peak |v|', 'rad/s'),
    ('peak |a|', 'rad/s²'),
    ('peak |j|', 'rad/s³'),
    ('∫jerk² dt', 'rad²/s⁵'),
    ('÷ min-jerk', ''),
    ('track RMS', 'mrad'),
    ('track max', 'mrad'),
    ('peak |τ|', 'N·m'),
    ('peak |dτ/dt|', 'N·m/s'),
    ('∫τ² dt', 'N²m²s'),
    ('plan', 'ms'),
)


# Table entries below this are rounding noise of an exact zero (end states of rest-to-rest plans).
_ZERO = 1e-9


def _number(value):
    if value is None:
        return '–'
    if abs(value) < _ZERO:
        return '0'
    if abs(value) >= 1000 or abs(value) < 0.001:
        return f"{value:.2e}"
    return f"{value:.3g}"


def table_cells(record):
    """The table cells (strings) of a method's record (see :func:`method_record`)."""
    plan = record['plan']
    execution = record.get('execution') or {}
    cells = [
        record['label'],
        '/'.join(_number(v) for v in plan['boundary_velocity_max']),
        '/'.join(_number(v) for v in plan['boundary_acceleration_max']),
        _number(plan['peak_velocity_max']),
        _number(plan['peak_acceleration_max']),
        _number(plan['peak_jerk_max']),
        _number(plan['jerk_squared_integral']),
        f"{plan['jerk_ratio_to_minjerk']:.3f}",
        _number(1e3 * execution['rms_error_max']) if 'rms_error_max' in execution else '–',
        _number(1e3 * execution['max_error_max']) if 'max_error_max' in execution else '–',
        _number(execution.get('peak_effort_max')),
        _number(execution.get('peak_effort_rate_max')),
        _number(execution.get('effort_squared_integral_total')),
        _number(record['planning_time_ms']),
    ]
    return cells


def metrics_table(records, markdown=True):
    """The per-method table, the min-jerk bound included, columns aligned.

    Parameters
    ----------
    records : list of dict
    markdown : bool
        Escape the header's ``|`` (as in ``|v|``) so Markdown renders one cell per column; False
        for the terminal.

    Returns
    -------
    str
    """
    header = [f"{name} ({unit})" if unit else name for name, unit in TABLE_COLUMNS]
    if markdown:
        header = [cell.replace('|', '\\|') for cell in header]
    rows = [header, *(table_cells(record) for record in records)]
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]

    def line(cells):
        return (
            '| '
            + ' | '.join(
                cell.ljust(width) if i == 0 else cell.rjust(width)
                for i, (cell, width) in enumerate(zip(cells, widths))
            )
            + ' |'
        )

    rule = '|' + '|'.join('-' * (w + 1) + (':' if i else '-') for i, w in enumerate(widths)) + '|'
    return (
        '\n'.join([line(header), rule, *(line(row) for row in rows[1:])])
        + f"\n\nPeaks: largest over joints; 0: below {_ZERO:g}; –: not measured."
    )


def method_record(method, trajectory, planning_seconds, times, positions, bound_jerk):
    """A method's entry of metrics.json before execution: settings, core figures, planning time."""
    return {
        'key': method.key,
        'label': method.label,
        'planner_parameters': method.parameters(),
        'plan': smoothness(trajectory, times, positions, bound_jerk),
        'planning_time_ms': 1e3 * planning_seconds,
        'planning_time_source': 'core, in the demo process (best of 3)',
        'execution': None,
    }


# -- the command line ----------------------------------------------------------------------------
def _method_list(text):
    keys = [key.strip() for key in text.split(',') if key.strip()]
    unknown = [key for key in keys if key not in METHODS]
    if unknown or not keys:
        raise argparse.ArgumentTypeError(
            f"unknown method(s) {unknown or [text]}; choose from {', '.join(METHODS)} "
            "(comma-separated)"
        )
    return tuple(dict.fromkeys(keys))


def parse_arguments(argv):
    """The command line ``argv`` (without the program name) as an argparse namespace."""
    parser = argparse.ArgumentParser(
        prog='fivebfive_demo',
        description=__doc__.split('\n\n')[0],
        epilog="Waypoint file format: see fivebfive_planner/waypoints_yaml.py or README, 'Demo'.",
    )
    parser.add_argument(
        '--waypoints',
        type=Path,
        default=None,
        help="YAML waypoint file (default: the packaged youBot pick-and-place, "
        f"{default_waypoints_path().name})",
    )
    parser.add_argument(
        '--methods',
        type=_method_list,
        default=tuple(METHODS),
        help=f"comma-separated, from {', '.join(METHODS)} (default: all; min-jerk is "
        "always computed as the bound)",
    )
    parser.add_argument(
        '--out',
        type=Path,
        default=Path('demo_output'),
        help="output directory (default: %(default)s)",
    )
    parser.add_argument(
        '--quick',
        action='store_true',
        help=f"the methods {', '.join(QUICK_METHODS)} on the first {QUICK_WAYPOINTS} "
        "waypoints only (for tests: real processes and figures, shorter run)",
    )
    parser.add_argument(
        '--plan-only',
        action='store_true',
        help="plan and measure with the core only: no ROS processes, no simulation",
    )
    return parser.parse_args(argv)


def _progress(message):
    print(f"[demo] {message}", flush=True)


def _quick_waypoints(taught):
    count = min(QUICK_WAYPOINTS, taught.positions.shape[0])
    return TaughtWaypoints(
        taught.joint_names,
        None if taught.times is None else taught.times[:count].copy(),
        taught.positions[:count].copy(),
        taught.labels[:count],
        f"{taught.name} (first {count} waypoints)",
        taught.source,
    )


def execute(experiment, methods, trajectories, records, times, positions):
    """Run every method on the simulated arm.

    Fills each record's ``execution`` (and more) in place.

    Returns
    -------
    dict of str to Recording
        The methods that were executed.
    """
    recordings = {}
    for method, record in zip(methods, records):
        boundary = max(record['plan']['boundary_velocity_max'])
        _progress(f"executing {method.label} ...")
        outcome, recording = experiment.execute_plan(method, times, positions, boundary)
        record['bridge_start_velocity_tolerance'] = outcome['bridge_start_velocity_tolerance']
        if 'planner' in outcome:
            record['planner_node'] = outcome['planner']
            record['planning_time_ms'] = float(outcome['planner']['planning_time_ms'])
            record['planning_time_source'] = 'planner node diagnostics (planning_time_ms)'
        if 'rejected' in outcome:
            record['rejected'] = outcome['rejected']
            _progress(
                f"  rejected by the {outcome['rejected']['by']}: {outcome['rejected']['reason']}"
            )
            continue
        trajectory = trajectories[method.key]
        record['bridge_report'] = outcome['bridge']
        record['execution'] = figures = measured_execution(recording, trajectory)
        record['plan_match_rad'] = float(
            np.max(np.abs(recording.plan_positions - trajectory(recording.plan_times)))
        )
        recordings[method.key] = recording
        _progress(
            f"  done: tracking RMS {1e3 * figures['rms_error_max']:.3g} mrad, max "
            f"{1e3 * figures['max_error_max']:.3g} mrad, peak torque "
            f"{figures['peak_effort_max']:.3g} N·m "
            f"({figures['peak_effort_fraction']:.0%} of a limit), "
            f"{figures['samples']} states"
        )
        back = experiment.return_to_start(recording.plan_positions[-1])
        if back:
            _progress(f"  returned to the first waypoint ({back:.2f} s)")
    return recordings


def write_figures(out, taught, times, trajectories, bound, recordings, labels):
    """The PNG figures of the paper's Fig. 5-10 (and the tracking error).

    Returns ``{name: path}``.
    """
    grid = np.linspace(times[0], times[-1], PLOT_SAMPLES)
    shown = dict(trajectories)
    shown.setdefault(BOUND.key, bound)
    files = {}
    for nu, (quantity, _) in plots.QUANTITIES.items():
        curves = {key: (grid, trajectory(grid, nu)) for key, trajectory in shown.items()}
        files[quantity] = plots.plot_joint_quantity(
            out / f"{quantity}.png",
            nu,
            curves,
            labels,
            taught.joint_names,
            times,
            waypoint_positions=taught.positions if nu == 0 else None,
        )
    planned_paths = {
        key: youbot_forward_kinematics(trajectory(grid)).positions
        for key, trajectory in shown.items()
    }
    files['tool_path'] = plots.plot_tool_paths(
        out / 'tool_path.png',
        planned_paths,
        labels,
        youbot_forward_kinematics(taught.positions).positions,
        taught.labels,
        executed={key: r.tool_positions for key, r in recordings.items()},
    )
    if recordings:
        files['torques'] = plots.plot_joint_series(
            out / 'torques.png',
            {key: (r.state_times, r.state_efforts) for key, r in recordings.items()},
            labels,
            taught.joint_names,
            times,
            'torque',
            'N·m',
            title="Joint torques applied by the simulated arm's controller",
        )
        files['tracking_error'] = plots.plot_joint_series(
            out / 'tracking_error.png',
            {
                key: (r.state_times, 1e3 * (trajectories[key](r.state_times) - r.state_positions))
                for key, r in recordings.items()
            },
            labels,
            taught.joint_names,
            times,
            'planned − measured',
            'mrad',
            title="Tracking error of the simulated arm",
        )
    return files


def reading(records):
    """A few sentences that read the table in plain words (only what the numbers say)."""
    compared = [r for r in records if r['key'] != BOUND.key]
    moving = [r for r in compared if max(r['plan']['boundary_velocity_max']) > _ZERO]
    resting = [r for r in compared if r not in moving]
    sentences = []
    if resting:
        sentences.append(f"{_names(resting)} start and end at rest (|v| = |a| = 0 at both ends).")
    for r in moving:
        start, stop = r['plan']['boundary_velocity_max']
        sentences.append(
            f"{r['label']} starts at {start:.3g} rad/s and stops from {stop:.3g} rad/s: the "
            "start–stop defect of the paper's Fig. 6."
        )
    if resting:
        ratios = ', '.join(
            f"{r['label']} {r['plan']['jerk_ratio_to_minjerk']:.3g}×" for r in resting
        )
        sentence = (
            "∫jerk² dt against the min-jerk bound (the least any rest-to-rest plan can have): "
            + ratios
        )
        if moving:
            sentence += f"; {_names(moving)} can go below 1× only because it does not come to rest"
        sentences.append(sentence + '.')
    executed = [r for r in records if r.get('execution')]
    if len(executed) > 1:

        def extremes(figure):
            ordered = sorted(executed, key=lambda r: r['execution'][figure])
            return ordered[0], ordered[-1]

        (calm, hard), (tight, loose) = extremes('peak_effort_max'), extremes('rms_error_max')
        sentences.append(
            f"On the simulated arm the peak torque ranges from "
            f"{calm['execution']['peak_effort_max']:.3g} N·m ({calm['label']}) to "
            f"{hard['execution']['peak_effort_max']:.3g} N·m ({hard['label']}), and the "
            f"RMS tracking error from {1e3 * tight['execution']['rms_error_max']:.3g} mrad "
            f"({tight['label']}) to {1e3 * loose['execution']['rms_error_max']:.3g} mrad "
            f"({loose['label']})."
        )
        calm, shock = extremes('peak_effort_rate_max')
        joint = shock['execution']['peak_effort_rate_joint']
        sentences.append(
            f"The fastest torque change, a shock, is {shock['label']}'s: "
            f"{shock['execution']['peak_effort_rate_max']:.3g} N·m/s on "
            f"{YOUBOT.joint_names[joint]}, where "
            f"{calm['label']} needs {calm['execution']['peak_effort_rate'][joint]:.3g} N·m/s."
        )
    return ' '.join(sentences)


def _names(records):
    return ', '.join(r['label'] for r in records)


MEASUREMENT_NOTES = (
    "Plan columns come from the core (`fivebfive_planner.core.metrics`) on the plan the planner "
    "node published (re-planned here with the same settings; the two agree to `plan_match_rad` in "
    "metrics.json). Tracking and torque columns come from the recorded `joint_states` (100 Hz of "
    "simulated time) over the motion and the {settle:g} s after it, tracking error against the "
    "plan itself; the bridge's own execution report (errors against its command, every 1 ms step) "
    "is in metrics.json as `bridge_report`. `plan`: the planner node's planning_time_ms (from its "
    "diagnostics)."
)


def write_report(out, document, files, table):
    """report.md: the set-up, the table, its reading, notes and the figures."""
    waypoints = document['waypoints']
    records = document['methods']
    tool = youbot_forward_kinematics(np.array(waypoints['positions'])).positions
    how = (
        "Executed on the simulated youBot: planner node and PyBullet bridge as separate ROS "
        "processes."
        if document['simulated']
        else "Planned with the core only (`--plan-only`): no execution figures."
    )
    lines = [
        f"# fivebfive demo: {waypoints['name']}",
        '',
        f"Waypoints from `{waypoints['source']}`; every method uses the same times. {how}",
        '',
        '| waypoint | time (s) | '
        + ' | '.join(f"{name} (rad)" for name in waypoints['joint_names'])
        + ' | tool x, y, z (mm) |',
        '|---|---:|' + '---:|' * len(waypoints['joint_names']) + '---:|',
    ]
    for label, t, q, p in zip(
        waypoints['labels'], waypoints['times'], waypoints['positions'], tool
    ):
        lines.append(
            f"| {label} | {t:.3f} | "
            + ' | '.join(f"{v:.3f}" for v in q)
            + f" | {', '.join(f'{1e3 * c:.0f}' for c in p)} |"
        )
    stretched = {
        key: scale for key, scale in waypoints['time_stretch_needed'].items() if scale > 1
    }
    if stretched:
        lines += [
            '',
            "Stretch of the file's times each method needs to stay within the limits: "
            + ', '.join(f"{key} {scale:.3g}×" for key, scale in stretched.items())
            + " (all methods use the largest).",
        ]
    lines += [
        '',
        '## Metrics',
        '',
        table,
        '',
        reading(records),
        '',
        MEASUREMENT_NOTES.format(settle=SETTLE_TIME),
        '',
    ]
    for record in records:
        if record.get('rejected'):
            rejection = record['rejected']
            lines.append(
                f"- {record['label']}: rejected by the {rejection['by']}: {rejection['reason']}"
            )
        if record.get('bridge_start_velocity_tolerance', 0) > BRIDGE_VELOCITY_TOLERANCE:
            lines.append(
                f"- {record['label']}: the bridge refuses to start or stop faster than "
                f"{BRIDGE_VELOCITY_TOLERANCE} rad/s (a jump); for this method its "
                f"start_velocity_tolerance was raised to "
                f"{record['bridge_start_velocity_tolerance']:.3g} rad/s so the jump could be "
                "executed and measured."
            )
    lines += ['', '## Figures', '']
    for name, path in files.items():
        lines += [f"### {name.replace('_', ' ')}", '', f"![{name}]({Path(path).name})", '']
    (out / 'report.md').write_text('\n'.join(lines), encoding='utf-8')


def run(args):
    """The demo; returns the metrics document (also written to ``args.out``)."""
    started = time.monotonic()
    taught = load_waypoints(args.waypoints or default_waypoints_path())
    methods = [METHODS[key] for key in args.methods]
    if args.quick:
        taught = _quick_waypoints(taught)
        methods = [METHODS[key] for key in QUICK_METHODS]
    _progress(f"waypoints: {taught.name} ({taught.positions.shape[0]} waypoints, {taught.source})")
    times, needed = common_times(taught, [*methods, BOUND])
    for key, scale in needed.items():
        if scale > 1.0:
            _progress(
                f"{METHODS[key].label} needs the times stretched {scale:.3g}x to stay within "
                "the limits"
            )
    if taught.times is None or not np.array_equal(times, taught.times):
        _progress(f"every method uses the same times: {np.array2string(times, precision=3)} s")
    positions = taught.positions

    bound_trajectory = BOUND.plan(times, positions)
    bound_jerk = metrics(bound_trajectory).jerk_squared_integral
    trajectories, records = {}, []
    for method in methods:
        trajectory, planning_seconds = timed_plan(method, times, positions)
        trajectories[method.key] = trajectory
        records.append(
            method_record(method, trajectory, planning_seconds, times, positions, bound_jerk)
        )
        _progress(
            f"planned {method.label}: {trajectory.duration:.3g} s, ∫jerk² "
            f"{records[-1]['plan']['jerk_ratio_to_minjerk']:.3g}x the min-jerk bound"
        )

    recordings = {}
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.plan_only:
        with Experiment(args.out, positions[0]) as experiment:
            recordings = execute(experiment, methods, trajectories, records, times, positions)
    if BOUND.key not in trajectories:
        records.append(
            method_record(BOUND, bound_trajectory, 0.0, times, positions, bound_jerk)
            | {'planning_time_ms': None, 'role': 'bound only (not executed)'}
        )

    document = {
        'waypoints': {
            'name': taught.name,
            'source': taught.source,
            'labels': list(taught.labels),
            'joint_names': list(taught.joint_names),
            'times': times.tolist(),
            'positions': positions.tolist(),
            'file_times': None if taught.times is None else taught.times.tolist(),
            'time_stretch_needed': needed,
        },
        'limits': {
            'max_velocity': YOUBOT.max_velocity.tolist(),
            'max_acceleration': YOUBOT.max_acceleration.tolist(),
            'max_jerk': YOUBOT.max_jerk.tolist(),
            'max_effort': YOUBOT.max_effort.tolist(),
        },
        'simulated': not args.plan_only,
        'methods': records,
    }
    _progress("drawing the figures ...")
    labels = {method.key: method.label for method in METHODS.values()}
    files = write_figures(
        args.out, taught, times, trajectories, bound_trajectory, recordings, labels
    )
    document['figures'] = {name: Path(path).name for name, path in files.items()}
    document['wall_time_s'] = time.monotonic() - started
    with open(args.out / 'metrics.json', 'w', encoding='utf-8') as stream:
        json.dump(document, stream, indent=1, allow_nan=False)
    write_report(args.out, document, files, metrics_table(records))
    print(f"\n{metrics_table(records, markdown=False)}\n\n{reading(records)}\n", flush=True)
    _progress(
        f"wrote {args.out / 'report.md'}, metrics.json and {len(files)} figures in "
        f"{document['wall_time_s']:.1f} s"
    )
    return document


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)  # runs every finally: the child processes are stopped


def main(argv=None):
    """Entry point of ``python -m fivebfive_sim_bridge.demo``.

    Also of the ``fivebfive_demo`` console script.
    """
    args = parse_arguments(sys.argv[1:] if argv is None else argv)
    previous = signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        run(args)
    except WaypointFileError as error:
        print(f"fivebfive_demo: bad waypoint file: {error}", file=sys.stderr)
        return 2
    except DemoError as error:
        print(f"fivebfive_demo: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("fivebfive_demo: interrupted", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == '__main__':
    sys.exit(main())
