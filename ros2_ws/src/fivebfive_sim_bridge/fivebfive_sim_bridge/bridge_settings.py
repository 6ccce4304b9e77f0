"""The bridge node's parameters: their declarations and the validated settings made from them.

Pure (no node): :data:`BRIDGE_PARAMETERS` lists every parameter with its default and descriptor,
and :func:`settings_from_parameters` turns their values into one immutable :class:`BridgeSettings`,
or refuses them naming the parameter, the value and the rule.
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

from .plant import DEFAULT_TIME_STEP

_DOUBLE = ParameterType.PARAMETER_DOUBLE
_STRING = ParameterType.PARAMETER_STRING

BRIDGE_PARAMETERS = (
    ParameterSpec(
        'urdf_path',
        '',
        "The arm's URDF; empty for the youBot's (fivebfive_planner's urdf/youbot_arm.urdf).",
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
        "Start pose: DH joint angles (rad), in arm_joint_1..5 order (default: the candle pose).",
        ParameterType.PARAMETER_DOUBLE_ARRAY,
        read_only=True,
    ),
    ParameterSpec(
        'publish_clock',
        False,
        "Publish the simulated time on /clock and stamp every message with it.",
        ParameterType.PARAMETER_BOOL,
        read_only=True,
    ),
    ParameterSpec(
        'frame_id',
        'arm_base',
        "Frame of tool_position (the arm's base).",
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


@dataclass(frozen=True)
class BridgeSettings:
    """The node's validated parameters."""

    urdf_path: object  # str, or None for the package's URDF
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
        str(values['urdf_path']) or None,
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
