"""The bridge node's parameters: their declarations and the validated settings made from them.

Pure (no node): :data:`BRIDGE_PARAMETERS` lists every parameter with its default and descriptor,
and :func:`settings_from_parameters` turns their values into one immutable :class:`BridgeSettings`,
or refuses them naming the parameter, the value and the rule. The arm is read here, once
(:func:`~fivebfive_sim_bridge.bridge_robot.load_robot`): its joints decide what
``initial_positions`` must hold.
"""

from dataclasses import dataclass

import numpy as np
from fivebfive_planner.core import (
    DEFAULT_MAX_DURATION,
    DEFAULT_MAX_POINTS,
    DEFAULT_START_TOLERANCE,
    DEFAULT_START_VELOCITY_TOLERANCE,
    YOUBOT,
)
from fivebfive_planner.ros.parameters import ParameterSpec
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterValueException

from .bridge_robot import RobotSetupError, SimulatedRobot, load_robot, rest_positions
from .scheduling import DEFAULT_TIME_STEP

_DOUBLE = ParameterType.PARAMETER_DOUBLE
_STRING = ParameterType.PARAMETER_STRING

# publish_clock's default: /clock exactly when the bridge does not run in real time.
CLOCK_AUTO = 'auto'
BRIDGE_PARAMETERS = (
    ParameterSpec(
        'urdf_path',
        '',
        "The arm's URDF file; empty for robot_description, or with both empty the youBot's "
        "(fivebfive_planner's urdf/youbot_arm.urdf).",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'robot_description',
        '',
        "The arm's URDF (XML) instead of urdf_path (not both); published on robot_description.",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'tip_link',
        '',
        "The chain's last link (tool_position is its origin). Empty: the chain's end, where the "
        "movable joints form one path; otherwise required.",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'joint_limits_file',
        '',
        "Path of a MoveIt joint_limits.yaml laid over the URDF's limits (acceleration limits "
        "are checked only with it). Empty: the URDF's limits (the youBot: its shipped file).",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'time_step',
        DEFAULT_TIME_STEP,
        "Physics and control step (s).",
        _DOUBLE,
        read_only=True,
        float_range=(1e-4, 1e-2),
    ),
    ParameterSpec(
        'real_time_factor',
        1.0,
        "Simulated seconds per wall-clock second; 0 runs as fast as possible.",
        _DOUBLE,
        float_range=(0.0, 100.0),
    ),
    ParameterSpec(
        'state_rate',
        100.0,
        "joint_states, tool_position (and /clock) per simulated second (Hz); at most "
        "1 / time_step.",
        _DOUBLE,
        read_only=True,
        float_range=(1.0, 1000.0),
    ),
    ParameterSpec(
        'initial_positions',
        YOUBOT.candle_positions.tolist(),
        "Start pose of the chain joints (rad or m), in chain order. At this default (the youBot's "
        "candle pose): the youBot's candle pose, any other arm 0 clipped into each range.",
        ParameterType.PARAMETER_DOUBLE_ARRAY,
        read_only=True,
    ),
    ParameterSpec(
        'publish_clock',
        CLOCK_AUTO,
        "Publish the simulated time on /clock and stamp every message with it: true, false, or "
        "'auto', on exactly when real_time_factor at start-up is not 1 (a bridge not in real time "
        "then never stamps with a clock its motion does not follow).",
        ParameterType.PARAMETER_STRING,
        dynamic_typing=True,
        read_only=True,
    ),
    ParameterSpec(
        'frame_id',
        '',
        "Frame of tool_position; empty: the URDF's root link (the youBot's arm_base).",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'start_tolerance',
        DEFAULT_START_TOLERANCE,
        "A trajectory's first point (at any time_from_start) must be this close (rad) to the "
        "commanded position.",
        _DOUBLE,
        float_range=(1e-6, 1.0),
    ),
    ParameterSpec(
        'start_velocity_tolerance',
        DEFAULT_START_VELOCITY_TOLERANCE,
        "...and this close (rad/s) to the commanded velocity; also the largest final velocity.",
        _DOUBLE,
        float_range=(1e-6, 10.0),
    ),
    ParameterSpec(
        'max_points',
        DEFAULT_MAX_POINTS,
        "Largest number of points a planned_trajectory may hold.",
        ParameterType.PARAMETER_INTEGER,
        integer_range=(1, 10_000_000, 1),
    ),
    ParameterSpec(
        'max_duration',
        DEFAULT_MAX_DURATION,
        "Latest time_from_start (s) a planned_trajectory may reach, and farthest (s of simulated "
        "time) its header.stamp may lie ahead.",
        _DOUBLE,
        float_range=(0.001, 1e6),
    ),
)

ROBOT_PARAMETERS = ('urdf_path', 'robot_description', 'tip_link', 'joint_limits_file')
RULE_PARAMETERS = ('start_tolerance', 'start_velocity_tolerance', 'max_points', 'max_duration')
_DEFAULT_POSITIONS = YOUBOT.candle_positions.tolist()


@dataclass(frozen=True)
class BridgeSettings:
    """The node's validated parameters."""

    robot: SimulatedRobot
    urdf_path: str
    robot_description: str
    tip_link: str
    joint_limits_file: str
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
    def robot_parameters(self):
        """dict: the arguments of :func:`~.bridge_robot.load_robot` (the worker reads the arm)."""
        return {name: getattr(self, name) for name in ROBOT_PARAMETERS}

    @property
    def rule_parameters(self):
        """dict: the acceptance rules the parameters set (the ranges and limits are the arm's)."""
        return {name: getattr(self, name) for name in RULE_PARAMETERS}

    @property
    def steps_per_state(self):
        """int: physics steps per published state."""
        return max(1, int(round(1.0 / (self.state_rate * self.time_step))))


def settings_from_parameters(values, robot=None, publish_clock=None):
    """Validate parameter values; raise InvalidParameterValueException naming the first bad one.

    ``robot`` (a SimulatedRobot) is the arm already read from the same robot parameters (they are
    read-only); None reads it. ``publish_clock`` (bool) is the choice an ``'auto'``
    ``publish_clock`` made at start-up, kept when ``real_time_factor`` changes later; None chooses
    by ``real_time_factor``.
    """

    def invalid(name, reason):
        return InvalidParameterValueException(name, values[name], reason)

    if robot is None:
        try:
            robot = load_robot(**{name: str(values[name]) for name in ROBOT_PARAMETERS})
        except RobotSetupError as error:
            raise invalid(error.parameter, str(error)) from error

    rate, step = float(values['state_rate']), float(values['time_step'])
    if rate * step > 1.0 + 1e-9:
        raise invalid(
            'state_rate', f"at most 1 / time_step = {1 / step:g} Hz (one state per step)"
        )
    factor = float(values['real_time_factor'])
    if not (np.isfinite(factor) and factor >= 0):
        raise invalid('real_time_factor', "must be finite and >= 0")
    positions = tuple(float(v) for v in values['initial_positions'])
    if list(positions) == _DEFAULT_POSITIONS:
        positions = tuple(rest_positions(robot).tolist())
    names = list(robot.model.joint_names)
    if len(positions) != len(names):
        raise invalid(
            'initial_positions',
            f"needs {len(names)} values, one per joint of {names}, got {len(positions)}",
        )
    for name in ('start_tolerance', 'start_velocity_tolerance', 'max_duration'):
        if not (np.isfinite(float(values[name])) and float(values[name]) > 0):
            raise invalid(name, "must be finite and > 0")
    if int(values['max_points']) < 1:
        raise invalid('max_points', "must be >= 1")
    clock = values['publish_clock']
    if not (isinstance(clock, bool) or clock == CLOCK_AUTO):
        raise invalid('publish_clock', f"must be true, false or {CLOCK_AUTO!r}")
    if clock == CLOCK_AUTO:
        clock = factor != 1.0 if publish_clock is None else publish_clock
    return BridgeSettings(
        robot,
        *(str(values[name]) for name in ROBOT_PARAMETERS),
        step,
        factor,
        rate,
        positions,
        clock,
        str(values['frame_id']) or robot.model.root_link,
        float(values['start_tolerance']),
        float(values['start_velocity_tolerance']),
        int(values['max_points']),
        float(values['max_duration']),
    )
