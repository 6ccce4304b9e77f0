"""The simulation bridge node: ``planned_trajectory`` in, the simulated youBot's state out.

A thin adapter around :class:`fivebfive_sim_bridge.sim.YoubotSim`: message -> numpy
(:mod:`fivebfive_sim_bridge.conversions`) -> simulator -> messages. A steady-clock timer advances
the simulation one state period per tick and publishes the state after each.
"""

import time
import traceback
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node_main import spin_node
from fivebfive_planner.planner_node import COMMAND_QOS
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .conversions import (
    accepted_diagnostics,
    clock_msg,
    joint_state_msg,
    point_stamped_msg,
    rejected_diagnostics,
    report_diagnostics,
    time_msg,
    trajectory_from_msg,
)
from .sim import (
    DEFAULT_START_TOLERANCE,
    DEFAULT_START_VELOCITY_TOLERANCE,
    DEFAULT_TIME_STEP,
    YoubotSim,
    default_urdf_path,
)

# Commands (planned_trajectory) use the planner's COMMAND_QOS: reliable, keep last 10, volatile.
# State streams: reliable so that reliable subscribers (robot_state_publisher, recorders) can
# connect; best-effort subscribers (sensor-data QoS, like the planner's) are compatible too.
STATE_QOS = COMMAND_QOS
# /clock: only the newest time matters.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
DIAGNOSTICS_QOS = COMMAND_QOS
# One trajectory message's cost is bounded by these (defaults: the planner's largest plan,
# max_samples 100 000 points, fits; an hour is far beyond any single motion of the arm).
DEFAULT_MAX_POINTS = 100_000
DEFAULT_MAX_DURATION = 3600.0


@dataclass(frozen=True)
class BridgeSettings:
    """The node's validated parameters."""

    urdf_path: str
    time_step: float
    real_time_factor: float
    state_rate: float
    initial_positions: tuple
    publish_clock: bool
    frame_id: str
    start_tolerance: float
    start_velocity_tolerance: float
    max_points: int
    max_duration: float

    @property
    def steps_per_state(self):
        """int: physics steps per published state."""
        return max(1, int(round(1.0 / (self.state_rate * self.time_step))))


def _descriptor(description, kind, read_only=False, float_range=None, integer_range=None):
    descriptor = ParameterDescriptor(description=description, type=kind, read_only=read_only)
    if float_range is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=float_range[0], to_value=float_range[1], step=0.0)
        ]
    if integer_range is not None:
        descriptor.integer_range = [
            IntegerRange(from_value=integer_range[0], to_value=integer_range[1], step=1)
        ]
    return descriptor


def _parameter_declarations():
    """``(name, default, descriptor)`` of every parameter."""
    double, string = ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING
    return [
        (
            'urdf_path',
            str(default_urdf_path()),
            _descriptor(
                "The arm's URDF (default: the package's youbot_arm.urdf).", string, read_only=True
            ),
        ),
        (
            'time_step',
            DEFAULT_TIME_STEP,
            _descriptor(
                "Physics and control step (s).", double, read_only=True, float_range=(1e-4, 1e-2)
            ),
        ),
        (
            'real_time_factor',
            1.0,
            _descriptor(
                "Simulated seconds per wall-clock second; 0 runs as fast as possible.",
                double,
                float_range=(0.0, 100.0),
            ),
        ),
        (
            'state_rate',
            100.0,
            _descriptor(
                "joint_states, tool_position (and /clock) per simulated second (Hz); at most "
                "1 / time_step.",
                double,
                read_only=True,
                float_range=(1.0, 1000.0),
            ),
        ),
        (
            'initial_positions',
            YOUBOT.candle_positions.tolist(),
            _descriptor(
                "Start pose: DH joint angles (rad), in arm_joint_1..5 order "
                "(default: the candle pose).",
                ParameterType.PARAMETER_DOUBLE_ARRAY,
                read_only=True,
            ),
        ),
        (
            'publish_clock',
            False,
            _descriptor(
                "Publish the simulated time on /clock and stamp every message with it.",
                ParameterType.PARAMETER_BOOL,
                read_only=True,
            ),
        ),
        (
            'frame_id',
            'arm_base',
            _descriptor("Frame of tool_position (the arm's base).", string, read_only=True),
        ),
        (
            'start_tolerance',
            DEFAULT_START_TOLERANCE,
            _descriptor(
                "A trajectory's first point (at any time_from_start) must be this close (rad) "
                "to the commanded position.",
                double,
                float_range=(1e-6, 1.0),
            ),
        ),
        (
            'start_velocity_tolerance',
            DEFAULT_START_VELOCITY_TOLERANCE,
            _descriptor(
                "...and this close (rad/s) to the commanded velocity; "
                "also the largest final velocity.",
                double,
                float_range=(1e-6, 10.0),
            ),
        ),
        (
            'max_points',
            DEFAULT_MAX_POINTS,
            _descriptor(
                "Largest number of points a planned_trajectory may hold.",
                ParameterType.PARAMETER_INTEGER,
                integer_range=(1, 10_000_000),
            ),
        ),
        (
            'max_duration',
            DEFAULT_MAX_DURATION,
            _descriptor(
                "Latest time_from_start (s) a planned_trajectory may reach, and farthest "
                "(s of simulated time) its header.stamp may lie ahead.",
                double,
                float_range=(0.001, 1e6),
            ),
        ),
    ]


def settings_from_parameters(values):
    """Validate parameter values; raise InvalidParameterValueException naming the first bad one."""

    def invalid(name, reason):
        return InvalidParameterValueException(name, values[name], reason)

    rate, step = float(values['state_rate']), float(values['time_step'])
    if rate * step > 1.0 + 1e-9:
        raise invalid(
            'state_rate', f"at most 1 / time_step = {1 / step:g} Hz (one state per step)"
        )
    factor = float(values['real_time_factor'])
    if not (np.isfinite(factor) and factor >= 0):
        raise invalid('real_time_factor', "must be finite and >= 0")
    positions = tuple(float(v) for v in values['initial_positions'])
    if len(positions) != len(YOUBOT.joint_names):
        raise invalid(
            'initial_positions', f"needs {len(YOUBOT.joint_names)} values, got {len(positions)}"
        )
    for name in ('start_tolerance', 'start_velocity_tolerance', 'max_duration'):
        if not (np.isfinite(float(values[name])) and float(values[name]) > 0):
            raise invalid(name, "must be finite and > 0")
    if int(values['max_points']) < 1:
        raise invalid('max_points', "must be >= 1")
    return BridgeSettings(
        str(values['urdf_path']),
        step,
        factor,
        rate,
        positions,
        bool(values['publish_clock']),
        str(values['frame_id']),
        float(values['start_tolerance']),
        float(values['start_velocity_tolerance']),
        int(values['max_points']),
        float(values['max_duration']),
    )


def _make_sim(settings):
    """The simulator for ``settings``.

    A bad URDF or start pose raises InvalidParameterValueException.
    """
    try:
        sim = YoubotSim(
            settings.urdf_path,
            settings.time_step,
            start_tolerance=settings.start_tolerance,
            start_velocity_tolerance=settings.start_velocity_tolerance,
        )
    except (ValueError, OSError) as error:
        raise InvalidParameterValueException(
            'urdf_path', settings.urdf_path, str(error)
        ) from error
    try:
        sim.reset(settings.initial_positions)
    except ValueError as error:
        sim.close()
        raise InvalidParameterValueException(
            'initial_positions', list(settings.initial_positions), str(error)
        ) from error
    return sim


class SimBridgeNode(Node):
    """Executes ``planned_trajectory`` on the simulated youBot arm and publishes its state.

    Topics (relative names, so namespaces and remapping apply, except the global ones):

    * ``planned_trajectory`` (sub, trajectory_msgs/JointTrajectory, reliable, depth 10): joints by
      name in any order; velocities and accelerations optional; at most ``max_points`` points up to
      ``max_duration``. ``time_from_start`` counts from ``header.stamp``, in the time base of the
      bridge's own stamps (README, "Simulation bridge"): zero starts on receipt; a future stamp
      waits, at most ``max_duration`` ahead, while the running trajectory carries on until then; a
      stamp more than one state period past, or a trajectory already over, is rejected.
    * ``joint_states`` (pub, sensor_msgs/JointState, reliable, depth 10): position, velocity,
      applied effort, ``state_rate`` times per simulated second, also while idle.
    * ``tool_position`` (pub, geometry_msgs/PointStamped, same QoS and rate): tool in ``frame_id``.
    * ``/clock`` (pub, rosgraph_msgs/Clock, reliable, depth 1) when ``publish_clock``.
    * ``/diagnostics`` (pub, diagnostic_msgs/DiagnosticArray, reliable, depth 10):
      ``<node>: trajectory`` on acceptance (OK) or rejection (ERROR, with the reason);
      ``<node>: execution`` when a trajectory ends (OK) or is preempted (WARN), with the execution
      report.

    Parameters
    ----------
    node_name : str
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ``parameter_overrides``,
        ...).

    Raises
    ------
    rclpy.exceptions.ParameterException
        When a parameter override is invalid.
    """

    def __init__(self, node_name='fivebfive_sim_bridge', **kwargs):
        super().__init__(node_name, **kwargs)
        declarations = _parameter_declarations()
        self._parameter_names = [name for name, _, _ in declarations]
        try:
            for name, default, descriptor in declarations:
                self.declare_parameter(name, default, descriptor)
            settings = settings_from_parameters(self._parameter_values())
            self._sim = _make_sim(settings)
        except ParameterException:
            super().destroy_node()
            raise
        self._settings = settings
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._status_prefix = self.get_name()
        self._joint_state_publisher = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self._tool_publisher = self.create_publisher(PointStamped, 'tool_position', STATE_QOS)
        self._diagnostics_publisher = self.create_publisher(
            DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS
        )
        self._clock_publisher = (
            self.create_publisher(ClockMsg, '/clock', CLOCK_QOS)
            if settings.publish_clock
            else None
        )
        self.create_subscription(
            JointTrajectory, 'planned_trajectory', self._on_trajectory, COMMAND_QOS
        )
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = None
        self._wall_start = None
        self._sim_start = 0.0
        self._start_timer()
        self._publish_state()
        self.get_logger().info(
            f"ready: {settings.urdf_path}, step {settings.time_step} s, real-time factor "
            f"{settings.real_time_factor}, {self.resolve_topic_name('planned_trajectory')} -> "
            f"{self.resolve_topic_name('joint_states')}"
        )

    # -- parameters ------------------------------------------------------------------------------
    def _parameter_values(self, changes=()):
        values = {name: self.get_parameter(name).value for name in self._parameter_names}
        values.update({parameter.name: parameter.value for parameter in changes})
        return values

    def _on_set_parameters(self, parameters):
        try:
            settings_from_parameters(self._parameter_values(parameters))
        except ParameterException as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, parameters):
        previous = self._settings
        self._settings = settings_from_parameters(self._parameter_values())
        self._sim.start_tolerance = self._settings.start_tolerance
        self._sim.start_velocity_tolerance = self._settings.start_velocity_tolerance
        if self._settings.real_time_factor != previous.real_time_factor:
            self._start_timer()

    @property
    def settings(self):
        """BridgeSettings: the parameters in force."""
        return self._settings

    @property
    def sim(self):
        """YoubotSim: the simulated arm (for in-process inspection)."""
        return self._sim

    @property
    def achieved_real_time_factor(self):
        """float: simulated seconds per wall second since the timer (re)started.

        nan before a tick.
        """
        if self._wall_start is None:
            return float('nan')
        elapsed = time.perf_counter() - self._wall_start
        return (self._sim.time - self._sim_start) / elapsed if elapsed > 0 else float('nan')

    # -- stepping --------------------------------------------------------------------------------
    def _start_timer(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
        settings = self._settings
        state_period = settings.steps_per_state * settings.time_step
        # Fast mode: a zero period fires on every executor turn, still serving subscriptions
        # between.
        period = (
            0.0 if settings.real_time_factor == 0 else state_period / settings.real_time_factor
        )
        self._wall_start = None
        self._timer = self.create_timer(period, self._on_tick, clock=self._steady)

    def _on_tick(self):
        if self._wall_start is None:
            self._wall_start, self._sim_start = time.perf_counter(), self._sim.time
        # One state period per tick, also in fast mode: rclpy takes one message per subscription
        # per executor turn, so a burst of states would overrun an in-process subscriber's queue.
        self._sim.step(self._settings.steps_per_state)
        try:
            self._publish_state()
            self._publish_reports()
        except Exception:
            # SIGINT shuts the context down from the signal handler, possibly in the middle of a
            # tick (likely in fast mode); publishing then fails, and the executor stops right
            # after.
            if self.context.ok():
                raise

    def _stamp(self):
        if self._settings.publish_clock:
            return time_msg(self._sim.time)
        return self.get_clock().now().to_msg()

    def _start_time(self, stamp, duration):
        """Simulated time (s) at which a trajectory stamped ``stamp``, ``duration`` s long, starts.

        ``stamp`` is in the base of the bridge's own stamps: simulated time with ``publish_clock``,
        else the node's clock, whose seconds are ``real_time_factor`` simulated ones (the timer's
        pace). Zero means now; a stamp within one state period in the past starts now too, since
        the trajectory cannot start between two ticks.

        Raises
        ------
        ValueError
            The trajectory is already over; it started more than one state period ago (starting in
            its middle would be a jump); it starts more than ``max_duration`` ahead; or a non-zero
            stamp in fast mode without ``publish_clock``, where simulated time does not follow the
            clock.
        """
        settings, sim_now = self._settings, self._sim.time
        if stamp.sec == 0 and stamp.nanosec == 0:
            return sim_now
        start = stamp.sec + stamp.nanosec * 1e-9
        if settings.publish_clock:
            now_ns, sim_per_second = round(sim_now * 1e9), 1.0
        elif settings.real_time_factor > 0:
            now_ns, sim_per_second = self.get_clock().now().nanoseconds, settings.real_time_factor
        else:
            raise ValueError(
                f"header.stamp = {start:.9f} s cannot be honoured in fast mode "
                "(real_time_factor 0) without publish_clock: simulated time does not follow the "
                "node's clock (send a zero stamp to start on receipt)"
            )
        now = now_ns * 1e-9
        # Simulated seconds from now to the trajectory's t = 0 (integer nanoseconds: stamps are
        # ~1e9 s).
        lead = (stamp.sec * 1_000_000_000 + stamp.nanosec - now_ns) * 1e-9 * sim_per_second
        state_period = settings.steps_per_state * settings.time_step
        if lead + duration < 0:
            raise ValueError(
                f"header.stamp = {start:.9f} s plus the trajectory's {duration:.6g} s is before "
                f"now ({now:.9f} s): the whole trajectory is over"
            )
        if lead < -state_period:
            raise ValueError(
                f"header.stamp = {start:.9f} s is {-lead:.6g} s before now ({now:.9f} s), more "
                f"than one state period ({state_period:g} s): starting in the middle of the "
                "trajectory would be a jump"
            )
        if lead > settings.max_duration:
            raise ValueError(
                f"header.stamp = {start:.9f} s is {lead:.6g} s after now ({now:.9f} s), beyond "
                f"max_duration = {settings.max_duration:g} s"
            )
        return sim_now + max(lead, 0.0)

    def _publish_state(self):
        stamp = self._stamp()
        if self._clock_publisher is not None:
            self._clock_publisher.publish(clock_msg(stamp))
        states = self._sim.joint_states()
        self._joint_state_publisher.publish(joint_state_msg(stamp, self._sim.joint_names, *states))
        self._tool_publisher.publish(
            point_stamped_msg(stamp, self._settings.frame_id, self._sim.tool_position())
        )

    def _publish_reports(self):
        for report in self._sim.take_reports():
            self._diagnostics_publisher.publish(
                report_diagnostics(self._stamp(), f"{self._status_prefix}: execution", report)
            )
            state = 'completed' if report.completed else 'preempted'
            self.get_logger().info(
                f"trajectory {state} after {report.duration:.3f} s, RMS error "
                f"{np.array2string(report.rms_error, precision=6)} rad"
            )

    # -- commands --------------------------------------------------------------------------------
    def _on_trajectory(self, msg):
        name = f"{self._status_prefix}: trajectory"
        settings = self._settings
        try:
            samples = trajectory_from_msg(
                msg, self._sim.joint_names, settings.max_points, settings.max_duration
            )
            start_time = self._start_time(msg.header.stamp, float(samples.times[-1]))
            self._sim.follow(*samples, start_time=start_time)
        except ValueError as error:
            self._diagnostics_publisher.publish(
                rejected_diagnostics(self._stamp(), name, str(error))
            )
            self.get_logger().warning(f"rejected planned_trajectory: {error}")
            return
        except Exception as error:  # noqa: BLE001 - a bug must not take the node down with it
            # follow() changes nothing before it accepts, so the running trajectory carries on.
            self.get_logger().error(
                f"internal error on planned_trajectory:\n{traceback.format_exc()}"
            )
            reason = f"internal error: {type(error).__name__}: {error}"
            self._diagnostics_publisher.publish(rejected_diagnostics(self._stamp(), name, reason))
            return
        self._publish_reports()
        duration = float(samples.times[-1])
        self._diagnostics_publisher.publish(
            accepted_diagnostics(self._stamp(), name, len(samples.times), duration)
        )
        self.get_logger().info(
            f"executing {len(samples.times)} points over {duration:.3f} s from simulated "
            f"time {start_time:.3f} s"
        )

    def destroy_node(self):
        """Release the physics server with the node."""
        self._sim.close()
        return super().destroy_node()


def measure_real_time_factor(sim_duration=5.0, domain_id=None):
    """Simulated seconds per wall second of the bridge node in fast mode (``real_time_factor`` 0).

    Starts rclpy on a private Context, a :class:`SimBridgeNode` and a client node that sends
    :func:`~fivebfive_sim_bridge.sim.benchmark_motion` over DDS and subscribes to ``joint_states``;
    the clock runs from the trajectory's acceptance until its execution report arrives, so the
    figure includes receiving, stepping, publishing at 100 Hz of simulated time and delivering the
    states. Run it on loopback (``scripts/with-loopback``) like every rclpy process of the project.

    Parameters
    ----------
    sim_duration : float
        Length of the executed motion (s of simulated time), > 0.
    domain_id : int, optional
        ROS domain for the private context (default: ``ROS_DOMAIN_ID``).

    Returns
    -------
    float

    Raises
    ------
    RuntimeError
        When the client does not connect, the bridge rejects the motion or does not start or finish
        it within ``30 + 10 * sim_duration`` s of wall time.
    """
    from fivebfive_planner.conversions import to_joint_trajectory_msg
    from fivebfive_planner.core import Samples
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from .sim import benchmark_motion

    motion = Samples(*benchmark_motion(sim_duration))
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes = []
    try:
        bridge = SimBridgeNode(
            context=context, parameter_overrides=[Parameter('real_time_factor', value=0.0)]
        )
        client = rclpy.create_node('bridge_benchmark_client', context=context)
        nodes = [bridge, client]
        reports, rejections, states = [], [], []

        def on_diagnostics(msg):
            reports.extend(s for s in msg.status if s.name.endswith(': execution'))
            rejections.extend(
                s.message
                for s in msg.status
                if s.name.endswith(': trajectory') and s.level == DiagnosticStatus.ERROR
            )

        client.create_subscription(
            DiagnosticArray, '/diagnostics', on_diagnostics, DIAGNOSTICS_QOS
        )
        client.create_subscription(JointState, 'joint_states', states.append, STATE_QOS)
        publisher = client.create_publisher(JointTrajectory, 'planned_trajectory', COMMAND_QOS)
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + 30.0 + 10 * sim_duration
        while not (publisher.get_subscription_count() and states):
            if time.monotonic() > deadline:
                raise RuntimeError("the benchmark client never connected to the bridge")
            executor.spin_once(timeout_sec=0.01)
        publisher.publish(to_joint_trajectory_msg((0, 0), '', bridge.sim.joint_names, motion))
        while not bridge.sim.is_executing:
            if rejections:
                raise RuntimeError(f"the bridge rejected the benchmark motion: {rejections[0]}")
            if time.monotonic() > deadline:
                raise RuntimeError("the bridge did not start the benchmark motion in time")
            executor.spin_once(timeout_sec=0.01)
        start_wall, start_sim = time.perf_counter(), bridge.sim.time
        while not reports:
            if time.monotonic() > deadline:
                raise RuntimeError("the bridge did not finish the benchmark motion in time")
            executor.spin_once(timeout_sec=0.01)
        return (bridge.sim.time - start_sim) / (time.perf_counter() - start_wall)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def main(args=None):
    """Entry point of the ``bridge_node`` console script.

    ``ros2 run fivebfive_sim_bridge bridge_node`` runs it.
    """
    return spin_node(SimBridgeNode, 'fivebfive_sim_bridge', args)


if __name__ == '__main__':
    raise SystemExit(main())
