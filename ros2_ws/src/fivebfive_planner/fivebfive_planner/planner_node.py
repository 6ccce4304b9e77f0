"""The planner node: taught waypoints in, a sampled 5-B-5 trajectory out on ``planned_trajectory``.

A thin adapter: message -> numpy (:mod:`fivebfive_planner.conversions`) -> core planner -> CDR
bytes or message. Every request gets one status on ``/diagnostics``; a rejected request publishes
no trajectory and the node keeps serving.
"""

import time
import traceback
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .conversions import (
    diagnostic_array,
    joint_positions_from_msg,
    seconds,
    to_joint_trajectory_cdr,
    to_joint_trajectory_msg,
    waypoints_from_msg,
)
from .core import (
    Limits,
    PlanningError,
    Trajectory,
    plan_5b5,
    plan_353,
    plan_bspline,
    plan_minjerk,
    quintic_segment,
)
from .core.kinematics import YOUBOT
from .node_main import spin_node

PLANNERS = {'5b5': plan_5b5, '353': plan_353, 'bspline': plan_bspline, 'minjerk': plan_minjerk}
OPTIMIZE_CHOICES = ('none', 'jerk')
LIMIT_POLICIES = ('scale', 'reject')
PUBLISH_MODES = ('cdr', 'message')
LIMIT_PARAMETERS = ('max_velocity', 'max_acceleration', 'max_jerk')
# A plan may touch a limit to rounding error (the core scales onto it exactly); beyond this it
# breaks it.
LIMIT_TOLERANCE = 1e-6
POSITION_TOLERANCE = 1e-9  # rad; samples within this of a range end count as inside

# Commands: every message matters, a short queue is enough (the ROS convention for commands).
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
DIAGNOSTICS_QOS = COMMAND_QOS


@dataclass(frozen=True)
class PlannerSettings:
    """The node's validated parameters (one immutable snapshot per request)."""

    method: str
    sample_period: float
    nurbs_degree: int
    optimize: str
    joint_names: tuple
    limits: Limits
    position_lower: np.ndarray
    position_upper: np.ndarray
    limit_policy: str
    max_waypoints: int
    max_samples: int
    joint_state_timeout: float
    publish_mode: str


def _refuse(name, value, reason):
    raise InvalidParameterValueException(name, value, reason)


def _choice(values, name, choices):
    value = values[name]
    # '-p method:=353' arrives as the integer 353: accept it as the name it spells.
    if isinstance(value, int) and not isinstance(value, bool):
        value = str(value)
    if value not in choices:
        _refuse(name, values[name], f"{name} must be one of {list(choices)}, got {values[name]!r}")
    return value


def _per_joint(values, name, dof):
    array = np.asarray(values[name], dtype=float)
    if array.shape != (dof,):
        _refuse(name, values[name], f"{name} needs one value per joint ({dof}), got {array.size}")
    if np.isnan(array).any():
        _refuse(name, values[name], f"{name} must not contain NaN, got {array.tolist()}")
    return array


def _limit(values, name, dof):
    """A per-joint limit, or None when every entry is inf (that limit switched off)."""
    array = _per_joint(values, name, dof)
    if np.any(array <= 0):
        _refuse(name, values[name], f"{name} must be > 0 for every joint, got {array.tolist()}")
    if np.isinf(array).all():
        return None
    if np.isinf(array).any():
        _refuse(
            name,
            values[name],
            f"{name} must be finite for every joint, or .inf for all (no limit), "
            f"got {array.tolist()}",
        )
    return array


def settings_from_parameters(values):
    """Validate the node's parameter values as a whole.

    Parameters
    ----------
    values : mapping of str to parameter value
        Every parameter the node declares.

    Returns
    -------
    PlannerSettings

    Raises
    ------
    rclpy.exceptions.InvalidParameterValueException
        Naming the first bad parameter, its value and the rule it breaks.
    """
    joint_names = tuple(values['joint_names'])
    if not joint_names or len(set(joint_names)) != len(joint_names) or '' in joint_names:
        _refuse(
            'joint_names',
            values['joint_names'],
            f"joint_names must be distinct, non-empty names, got {list(joint_names)}",
        )
    dof = len(joint_names)
    lower = _per_joint(values, 'position_lower', dof)
    upper = _per_joint(values, 'position_upper', dof)
    crossed = np.flatnonzero(~(lower < upper))
    if crossed.size:
        j = int(crossed[0])
        _refuse(
            'position_upper',
            values['position_upper'],
            f"position_lower must be below position_upper for every joint, got "
            f"{lower[j]} >= {upper[j]} for {joint_names[j]!r}",
        )
    sample_period = float(values['sample_period'])
    if not (np.isfinite(sample_period) and sample_period > 0):
        _refuse(
            'sample_period', sample_period, f"sample_period must be > 0 s, got {sample_period}"
        )
    if values['nurbs_degree'] not in (3, 5):
        _refuse(
            'nurbs_degree',
            values['nurbs_degree'],
            f"nurbs_degree must be 3 or 5, got {values['nurbs_degree']}",
        )
    for name, smallest in (('max_waypoints', 1), ('max_samples', 2)):
        if values[name] < smallest:
            _refuse(name, values[name], f"{name} must be >= {smallest}, got {values[name]}")
    timeout = float(values['joint_state_timeout'])
    if not (np.isfinite(timeout) and timeout >= 0):
        _refuse(
            'joint_state_timeout', timeout, f"joint_state_timeout must be >= 0 s, got {timeout}"
        )
    limits = Limits(*(_limit(values, name, dof) for name in LIMIT_PARAMETERS))
    return PlannerSettings(
        method=_choice(values, 'method', PLANNERS),
        sample_period=sample_period,
        nurbs_degree=int(values['nurbs_degree']),
        optimize=_choice(values, 'optimize', OPTIMIZE_CHOICES),
        joint_names=joint_names,
        limits=limits,
        position_lower=lower,
        position_upper=upper,
        limit_policy=_choice(values, 'limit_policy', LIMIT_POLICIES),
        max_waypoints=int(values['max_waypoints']),
        max_samples=int(values['max_samples']),
        joint_state_timeout=timeout,
        publish_mode=_choice(values, 'publish_mode', PUBLISH_MODES),
    )


def _descriptor(
    description,
    type_,
    *,
    read_only=False,
    constraints='',
    float_range=None,
    integer_range=None,
    dynamic_typing=False,
):
    descriptor = ParameterDescriptor(
        description=description,
        type=type_,
        read_only=read_only,
        additional_constraints=constraints,
        dynamic_typing=dynamic_typing,
    )
    if float_range is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=float_range[0], to_value=float_range[1], step=0.0)
        ]
    if integer_range is not None:
        descriptor.integer_range = [
            IntegerRange(
                from_value=integer_range[0], to_value=integer_range[1], step=integer_range[2]
            )
        ]
    return descriptor


def _parameter_declarations():
    """``(name, default, descriptor)`` of every parameter; defaults from the youBot model."""
    string, integer, double = (
        ParameterType.PARAMETER_STRING,
        ParameterType.PARAMETER_INTEGER,
        ParameterType.PARAMETER_DOUBLE,
    )
    doubles = ParameterType.PARAMETER_DOUBLE_ARRAY
    per_joint = "One value per joint, in joint_names order."
    return [
        (
            'method',
            '5b5',
            _descriptor(
                "Planner: 5b5 (quintic-NURBS-quintic), 353, bspline (natural cubic B-spline) "
                "or minjerk.",
                string,
                constraints="one of 5b5, 353, bspline, minjerk (353 may be given as an integer)",
                dynamic_typing=True,
            ),
        ),
        (
            'sample_period',
            0.01,
            _descriptor(
                "Time between points of planned_trajectory (s); "
                "the last point is exactly at the end.",
                double,
                float_range=(1e-4, 1.0),
            ),
        ),
        (
            'nurbs_degree',
            3,
            _descriptor(
                "Degree of the 5-B-5 NURBS middle segment.", integer, integer_range=(3, 5, 2)
            ),
        ),
        (
            'optimize',
            'none',
            _descriptor(
                "5-B-5 only: 'jerk' tunes the NURBS weights "
                "for the least integrated squared jerk.",
                string,
                constraints="one of none, jerk",
            ),
        ),
        (
            'joint_names',
            list(YOUBOT.joint_names),
            _descriptor(
                "Joints of the arm, in the order of planned_trajectory and of the per-joint "
                "parameters; waypoints must name exactly these (in any order).",
                ParameterType.PARAMETER_STRING_ARRAY,
                read_only=True,
            ),
        ),
        (
            'max_velocity',
            YOUBOT.max_velocity.tolist(),
            _descriptor(
                f"Velocity limit per joint (rad/s), > 0; all .inf for none. {per_joint}", doubles
            ),
        ),
        (
            'max_acceleration',
            YOUBOT.max_acceleration.tolist(),
            _descriptor(
                f"Acceleration limit per joint (rad/s^2), > 0; all .inf for none. {per_joint}",
                doubles,
            ),
        ),
        (
            'max_jerk',
            YOUBOT.max_jerk.tolist(),
            _descriptor(
                f"Jerk limit per joint (rad/s^3), > 0; all .inf for none. {per_joint}", doubles
            ),
        ),
        (
            'position_lower',
            YOUBOT.position_lower.tolist(),
            _descriptor(
                f"Lowest position per joint (rad); waypoints and planned samples "
                f"must stay above. {per_joint}",
                doubles,
            ),
        ),
        (
            'position_upper',
            YOUBOT.position_upper.tolist(),
            _descriptor(
                f"Highest position per joint (rad); waypoints and planned samples "
                f"must stay below. {per_joint}",
                doubles,
            ),
        ),
        (
            'limit_policy',
            'scale',
            _descriptor(
                "When given times are too fast for the limits: "
                "'scale' slows the whole plan uniformly, 'reject' refuses the request.",
                string,
                constraints="one of scale, reject",
            ),
        ),
        (
            'max_waypoints',
            10_000,
            _descriptor(
                "Requests with more points are rejected.", integer, integer_range=(1, 1_000_000, 1)
            ),
        ),
        (
            'max_samples',
            100_000,
            _descriptor(
                "Plans that need more points than this are rejected (bounds one reply's memory).",
                integer,
                integer_range=(2, 100_000_000, 1),
            ),
        ),
        (
            'joint_state_timeout',
            0.5,
            _descriptor(
                "A joint_states message younger than this (s, by receipt on the node's clock) "
                "is the arm's current position; 0 never starts from joint_states.",
                double,
                float_range=(0.0, 3600.0),
            ),
        ),
        (
            'publish_mode',
            'cdr',
            _descriptor(
                "'cdr' publishes planned_trajectory as serialized bytes encoded with numpy "
                "(fast); 'message' builds a JointTrajectory object "
                "(slow for long plans, same content).",
                string,
                constraints="one of cdr, message",
            ),
        ),
    ]


@dataclass(frozen=True)
class Plan:
    """A planned, sampled request ready to publish."""

    trajectory: Trajectory
    samples: object
    start: str  # where the motion starts, for the diagnostics
    waypoint_count: int


class PlannerNode(Node):
    """Plans a 5-B-5 (or baseline) joint trajectory for every ``JointTrajectory`` on ``waypoints``.

    Topics (relative, so namespaces and remapping apply):

    * ``waypoints`` (sub, trajectory_msgs/JointTrajectory, reliable, depth 10)
    * ``joint_states`` (sub, sensor_msgs/JointState, sensor-data QoS: best effort, depth 5)
    * ``planned_trajectory`` (pub, trajectory_msgs/JointTrajectory, reliable, depth 10)
    * ``/diagnostics`` (pub, diagnostic_msgs/DiagnosticArray, reliable, depth 10)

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

    def __init__(self, node_name='fivebfive_planner', **kwargs):
        super().__init__(node_name, **kwargs)
        declarations = _parameter_declarations()
        for name, default, descriptor in declarations:
            self.declare_parameter(name, default, descriptor)
        self._parameter_names = [name for name, _, _ in declarations]
        self._settings = settings_from_parameters(self._parameter_values())
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._joint_state = None  # (positions shape (dof,), receipt Time)
        self._reported_ignored = set()
        self._trajectory_publisher = self.create_publisher(
            JointTrajectory, 'planned_trajectory', COMMAND_QOS
        )
        self._diagnostics_publisher = self.create_publisher(
            DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS
        )
        waypoints = self.create_subscription(
            JointTrajectory, 'waypoints', self._on_waypoints, COMMAND_QOS
        )
        self.create_subscription(
            JointState, 'joint_states', self._on_joint_state, qos_profile_sensor_data
        )
        self.last_publish_latency = None  # s, from waypoint callback entry to publish() return
        self.get_logger().info(
            f"ready: method {self._settings.method}, joints {list(self._settings.joint_names)}, "
            f"{waypoints.topic_name} -> {self._trajectory_publisher.topic_name}"
        )

    # -- parameters ------------------------------------------------------------------------------
    def _parameter_values(self, changes=()):
        values = {name: self.get_parameter(name).value for name in self._parameter_names}
        values.update({parameter.name: parameter.value for parameter in changes})
        return values

    def _on_set_parameters(self, parameters):
        try:
            settings = settings_from_parameters(self._parameter_values(parameters))
        except ParameterException as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._settings = settings
        return SetParametersResult(successful=True)

    @property
    def settings(self):
        """PlannerSettings: the parameters the next request is planned with."""
        return self._settings

    # -- callbacks -------------------------------------------------------------------------------
    def _on_joint_state(self, msg):
        try:
            positions = joint_positions_from_msg(msg, self._settings.joint_names)
        except ValueError as error:
            self.get_logger().warning(f"ignoring joint_states: {error}", throttle_duration_sec=5.0)
            return
        self._joint_state = (positions, self.get_clock().now())

    def _on_waypoints(self, msg):
        entry = time.perf_counter()
        settings = self._settings
        try:
            request = waypoints_from_msg(
                msg,
                settings.joint_names,
                settings.position_lower,
                settings.position_upper,
                settings.max_waypoints,
            )
            plan = self._plan(request, settings)
            planning_seconds = time.perf_counter() - entry
        except (ValueError, PlanningError) as error:
            self._reject(str(error))
            return
        except Exception as error:  # noqa: BLE001 - a bug must not take the node down with it
            self.get_logger().error(f"internal error while planning:\n{traceback.format_exc()}")
            self._reject(f"internal error while planning: {type(error).__name__}: {error}")
            return
        self._trajectory_publisher.publish(
            self._trajectory_payload(request, plan.samples, settings)
        )
        self.last_publish_latency = time.perf_counter() - entry
        self._report_planned(plan, request, settings, planning_seconds)

    @staticmethod
    def _trajectory_payload(request, samples, settings):
        """``planned_trajectory`` as CDR bytes or as a message object, by ``publish_mode``."""
        convert = (
            to_joint_trajectory_cdr if settings.publish_mode == 'cdr' else to_joint_trajectory_msg
        )
        return convert(request.stamp, request.frame_id, settings.joint_names, samples)

    # -- planning --------------------------------------------------------------------------------
    def _recent_joint_positions(self, settings):
        if self._joint_state is None or settings.joint_state_timeout == 0:
            return None
        positions, received = self._joint_state
        age = (self.get_clock().now() - received).nanoseconds * 1e-9
        return positions if age <= settings.joint_state_timeout else None

    def _plan(self, request, settings):
        """Plan and sample one validated request; ValueError/PlanningError reject it."""
        times, positions, start = request.times, request.positions, 'first waypoint'
        if times is not None and times[0] > 0:
            current = self._recent_joint_positions(settings)
            if current is not None:
                self._check_current_position(current, settings)
                times, positions = np.concatenate([[0.0], times]), np.vstack([current, positions])
                start = 'joint_states'
            else:
                start = (
                    f"first waypoint (no joint_states within {settings.joint_state_timeout} s): "
                    f"held there until its time_from_start {times[0]:.9g} s"
                )
        if positions.shape[0] < 2:
            raise ValueError(
                "points has 1 waypoint and there is no current position to start from: "
                "need at least 2 waypoints, or 1 with time_from_start > 0 "
                "and joint_states received within "
                f"joint_state_timeout = {settings.joint_state_timeout} s"
            )
        self._report_ignored_fields(request, settings)

        check_limits_after = settings.limit_policy == 'reject' and times is not None
        trajectory = self._call_planner(
            times, positions, settings, None if check_limits_after else settings.limits
        )
        if check_limits_after:
            self._check_limits(trajectory, settings)
        if trajectory.start_time > 0:
            # No current state: hold the first waypoint from t = 0, so every waypoint keeps its
            # time.
            hold = quintic_segment(
                positions[0], 0.0, 0.0, positions[0], 0.0, 0.0, trajectory.start_time
            )
            trajectory = Trajectory.concatenate([hold, trajectory], info=trajectory.info)
        self._check_stamp(request, trajectory)
        # Checked before sampling, so a huge plan is refused without allocating it.
        sample_count = int(np.ceil(trajectory.end_time / settings.sample_period - 1e-9)) + 1
        if sample_count > settings.max_samples:
            raise ValueError(
                f"the plan lasts {trajectory.end_time:.9g} s and needs {sample_count} points at "
                f"sample_period = {settings.sample_period} s, "
                f"more than max_samples = {settings.max_samples}"
            )
        samples = trajectory.sample(settings.sample_period)
        self._check_positions(samples, settings)
        return Plan(trajectory, samples, start, positions.shape[0])

    @staticmethod
    def _check_current_position(current, settings):
        outside = np.flatnonzero(
            (current < settings.position_lower) | (current > settings.position_upper)
        )
        if outside.size:
            j = int(outside[0])
            raise ValueError(
                f"the current position from joint_states, {current[j]:.9g} rad for "
                f"{settings.joint_names[j]!r}, is outside the range "
                f"[{settings.position_lower[j]:.9g}, {settings.position_upper[j]:.9g}] rad: "
                "cannot start a plan there"
            )

    @staticmethod
    def _call_planner(times, positions, settings, limits):
        planner = PLANNERS[settings.method]
        if settings.method == '5b5':
            optimize = None if settings.optimize == 'none' else settings.optimize
            return planner(
                times, positions, degree=settings.nurbs_degree, limits=limits, optimize=optimize
            )
        return planner(times, positions, limits=limits)

    @staticmethod
    def _check_limits(trajectory, settings):
        usage = settings.limits.usage(trajectory)
        for kind, fractions in zip(('velocity', 'acceleration', 'jerk'), usage):
            j = int(np.argmax(fractions))
            if fractions[j] > 1 + LIMIT_TOLERANCE:
                limit = getattr(settings.limits, f'max_{kind}')[j]
                raise ValueError(
                    f"the plan for the given times breaks max_{kind} of "
                    f"{settings.joint_names[j]!r}: peak {fractions[j] * limit:.6g} > {limit:.6g} "
                    f"({fractions[j]:.0%} of the limit) and limit_policy is 'reject' "
                    "(use 'scale' to slow the plan, or give slower times)"
                )

    def _check_stamp(self, request, trajectory):
        if request.stamp == (0, 0):
            return
        start = seconds(request.stamp)
        now = self.get_clock().now().nanoseconds * 1e-9
        if start + trajectory.end_time < now:
            raise ValueError(
                f"header.stamp = {start:.9f} s plus the plan's {trajectory.end_time:.6g} s ends "
                f"{now - start - trajectory.end_time:.6g} s in the past (now {now:.9f} s)"
            )

    @staticmethod
    def _check_positions(samples, settings):
        below = samples.positions < settings.position_lower - POSITION_TOLERANCE
        above = samples.positions > settings.position_upper + POSITION_TOLERANCE
        outside = below | above
        if outside.any():
            k, j = (int(i) for i in np.argwhere(outside)[0])
            bound, value = (
                ('position_lower', settings.position_lower[j])
                if below[k, j]
                else ('position_upper', settings.position_upper[j])
            )
            raise ValueError(
                f"the planned trajectory leaves the range of {settings.joint_names[j]!r} at "
                f"t = {samples.times[k]:.6g} s: {samples.positions[k, j]:.6g} rad "
                f"beyond {bound} = {value:.6g} rad (the spline overshoots between waypoints; "
                "move waypoints away from the limit or add one where it overshoots)"
            )

    # -- reporting -------------------------------------------------------------------------------
    def _report_ignored_fields(self, request, settings):
        new = [field for field in request.ignored_fields if field not in self._reported_ignored]
        if new:
            self._reported_ignored.update(new)
            self.get_logger().info(
                f"waypoint {', '.join(new)} given: method {settings.method} plans "
                "through positions and times only and does not use them (logged once)"
            )

    def _status_name(self):
        return f"{self.get_fully_qualified_name()}: trajectory planning"

    def _reject(self, reason):
        self.get_logger().error(f"rejected waypoints: {reason}")
        self._diagnostics_publisher.publish(
            diagnostic_array(
                self.get_clock().now().to_msg(),
                self._status_name(),
                DiagnosticStatus.ERROR,
                reason,
                {},
            )
        )

    def _report_planned(self, plan, request, settings, planning_seconds):
        trajectory = plan.trajectory
        usage = settings.limits.usage(trajectory)
        values = {
            'method': settings.method,
            'waypoints': plan.waypoint_count,
            'duration_s': f"{trajectory.end_time:.6g}",
            'points': len(plan.samples.times),
            'start': plan.start,
            'time_scale': f"{trajectory.info.get('time_scale', 1.0):.6g}",
            'planning_time_ms': f"{planning_seconds * 1e3:.3f}",
            'callback_to_publish_ms': f"{self.last_publish_latency * 1e3:.3f}",
            'unused_waypoint_fields': ' '.join(request.ignored_fields),
        }
        if settings.method == '5b5':
            values.update(nurbs_degree=settings.nurbs_degree, optimize=settings.optimize)
        summary = []
        for kind, fractions in zip(('velocity', 'acceleration', 'jerk'), usage):
            values[f'peak_{kind}_fraction'] = f"{fractions.max():.4f}"
            values[f'peak_{kind}_fraction_per_joint'] = ' '.join(f"{f:.4f}" for f in fractions)
            summary.append(f"{kind[0]} {fractions.max():.0%}")
        message = (
            f"{settings.method}: {plan.waypoint_count} waypoints, {trajectory.end_time:.3f} s, "
            f"{len(plan.samples.times)} points; peak of limit {', '.join(summary)}"
        )
        self.get_logger().info(f"planned {message}")
        self._diagnostics_publisher.publish(
            diagnostic_array(
                self.get_clock().now().to_msg(),
                self._status_name(),
                DiagnosticStatus.OK,
                message,
                values,
            )
        )


def main(args=None):
    """Entry point of the ``planner_node`` console script.

    Run it with ``ros2 run fivebfive_planner planner_node``.
    """
    return spin_node(PlannerNode, 'fivebfive_planner', args)


if __name__ == '__main__':
    raise SystemExit(main())
