"""The planner node's parameters: their declarations and the validated settings made from them.

Pure (no node): :data:`PLANNER_PARAMETERS` lists every parameter with its default and descriptor,
and :func:`settings_from_parameters` turns their values and the arm
(:mod:`~fivebfive_planner.node.robot_arm`) into one immutable :class:`PlannerSettings`, or refuses
them naming the parameter, the value and the rule.
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterValueException

from fivebfive_planner.core import METHODS, YOUBOT, AcceptanceRules, Limits
from fivebfive_planner.core.limits import UNREACHABLE_POSITION
from fivebfive_planner.node.robot_arm import PER_JOINT_PARAMETERS, arm_values, initial_arm
from fivebfive_planner.robot.joint_limits_yaml import JointLimitsFileError
from fivebfive_planner.ros.parameters import ParameterSpec

OPTIMIZE_CHOICES = ('none', 'jerk')
LIMIT_POLICIES = ('scale', 'reject')
PUBLISH_MODES = ('cdr', 'message')
LIMIT_PARAMETERS = ('max_velocity', 'max_acceleration', 'max_jerk')

_STRING = ParameterType.PARAMETER_STRING
_INTEGER = ParameterType.PARAMETER_INTEGER
_DOUBLE = ParameterType.PARAMETER_DOUBLE
_DOUBLES = ParameterType.PARAMETER_DOUBLE_ARRAY
_PER_JOINT = (
    "One value per joint, in joint_names order. At the default (the youBot's values): the robot "
    "model's."
)

PLANNER_PARAMETERS = (
    ParameterSpec(
        'robot_description',
        '',
        "The arm's URDF (XML). Empty: the arm comes from the robot_description topic when "
        "tip_link or joint_limits_file is given, else the youBot until one arrives there.",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'tip_link',
        '',
        "The last link of the planned chain. Empty: the chain's end, where the movable joints "
        "form one path (a URDF that branches needs it; the error lists the candidates).",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'joint_limits_file',
        '',
        "Path of a MoveIt joint_limits.yaml laid over the URDF's limits (acceleration and jerk "
        "limits come from it). Empty: the URDF's limits only.",
        _STRING,
        read_only=True,
    ),
    ParameterSpec(
        'method',
        '5b5',
        "Planner: 5b5 (quintic-NURBS-quintic), 353, bspline (natural cubic B-spline) or minjerk.",
        _STRING,
        constraints="one of 5b5, 353, bspline, minjerk (353 may be given as an integer)",
        dynamic_typing=True,
    ),
    ParameterSpec(
        'sample_period',
        0.01,
        "Time between points of planned_trajectory (s); the last point is exactly at the end.",
        _DOUBLE,
        float_range=(1e-4, 1.0),
    ),
    ParameterSpec(
        'nurbs_degree',
        5,
        "Degree of the 5-B-5 NURBS middle segment: 5 (the paper's quintic NURBS) or 3.",
        _INTEGER,
        integer_range=(3, 5, 2),
    ),
    ParameterSpec(
        'optimize',
        'none',
        "5-B-5 only: 'jerk' tunes the NURBS weights for the least integrated squared jerk.",
        _STRING,
        constraints="one of none, jerk",
    ),
    ParameterSpec(
        'joint_names',
        list(YOUBOT.joint_names),
        "Joints of the arm, in the order of planned_trajectory and of the per-joint parameters; "
        "waypoints must name exactly these (in any order). At the default (the youBot's): the "
        "robot model's chain joints; given, it must be those.",
        ParameterType.PARAMETER_STRING_ARRAY,
        read_only=True,
    ),
    ParameterSpec(
        'max_velocity',
        YOUBOT.max_velocity.tolist(),
        f"Velocity limit per joint (rad/s), > 0; all .inf for none. {_PER_JOINT}",
        _DOUBLES,
    ),
    ParameterSpec(
        'max_acceleration',
        YOUBOT.max_acceleration.tolist(),
        f"Acceleration limit per joint (rad/s^2), > 0; all .inf for none. {_PER_JOINT}",
        _DOUBLES,
    ),
    ParameterSpec(
        'max_jerk',
        YOUBOT.max_jerk.tolist(),
        f"Jerk limit per joint (rad/s^3), > 0; all .inf for none. {_PER_JOINT}",
        _DOUBLES,
    ),
    ParameterSpec(
        'position_lower',
        YOUBOT.position_lower.tolist(),
        f"Lowest position per joint (rad); waypoints and planned samples must stay above. "
        f"{_PER_JOINT}",
        _DOUBLES,
    ),
    ParameterSpec(
        'position_upper',
        YOUBOT.position_upper.tolist(),
        f"Highest position per joint (rad); waypoints and planned samples must stay below. "
        f"{_PER_JOINT}",
        _DOUBLES,
    ),
    ParameterSpec(
        'limit_policy',
        'scale',
        "When given times are too fast for the limits: 'scale' slows the whole plan uniformly, "
        "'reject' refuses the request.",
        _STRING,
        constraints="one of scale, reject",
    ),
    ParameterSpec(
        'max_waypoints',
        10_000,
        "Requests with more points are rejected.",
        _INTEGER,
        integer_range=(1, 1_000_000, 1),
    ),
    ParameterSpec(
        'max_samples',
        100_000,
        "Plans that need more points than this are rejected (bounds one reply's memory).",
        _INTEGER,
        integer_range=(2, 100_000_000, 1),
    ),
    ParameterSpec(
        'joint_state_timeout',
        0.5,
        "When no follower publishes commanded_trajectory: a joint_states message younger than "
        "this (s, by receipt on the node's clock) is the arm's current position; 0 never starts "
        "from joint_states.",
        _DOUBLE,
        float_range=(0.0, 3600.0),
    ),
    ParameterSpec(
        'takeover_lead',
        0.4,
        "Least time (s) from a request to the start of its plan when the plan has a header.stamp "
        "(it takes over the moving arm then, or the request's stamp was sooner): time to plan and "
        "deliver. A plan not ready in time is made again with a longer lead.",
        _DOUBLE,
        float_range=(0.01, 60.0),
    ),
    ParameterSpec(
        'heartbeat_period',
        1.0,
        "Period (s) of the node's readiness status on /diagnostics ('<node>: readiness'): a "
        "client that hears none for 2.5 periods knows the planner is gone.",
        _DOUBLE,
        read_only=True,
        float_range=(0.05, 60.0),
    ),
    ParameterSpec(
        'publish_mode',
        'cdr',
        "'cdr' publishes planned_trajectory as serialized bytes encoded with numpy (fast); "
        "'message' builds a JointTrajectory object (slow for long plans, same content).",
        _STRING,
        constraints="one of cdr, message",
    ),
)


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
    takeover_lead: float
    heartbeat_period: float
    publish_mode: str
    arm: object = None  # robot_arm.Arm, or None until the robot_description topic gives one

    def method_options(self):
        """The core planner's options for ``method`` (:func:`fivebfive_planner.core.plan`)."""
        if self.method != '5b5':
            return {}
        return {
            'degree': self.nurbs_degree,
            'optimize': None if self.optimize == 'none' else self.optimize,
        }

    @cached_property
    def acceptance_rules(self):
        """AcceptanceRules: what a follower checks until it publishes its own rules.

        The joint ranges and the velocity and acceleration limits are the planner's own, the
        tolerances, point and duration budgets the follower contract's defaults. A follower that
        publishes ``follower_contract`` (the bridge) replaces them all.
        """
        dof = len(self.joint_names)
        velocity = self.limits.max_velocity
        # A joint without a range: bounds no motion reaches (the rules hold finite numbers).
        lower, upper = (
            np.clip(bound, -UNREACHABLE_POSITION, UNREACHABLE_POSITION)
            for bound in (self.position_lower, self.position_upper)
        )
        return AcceptanceRules(
            lower,
            upper,
            # No velocity limit configured: the check cannot fail on velocity.
            np.full(dof, np.finfo(float).max) if velocity is None else velocity,
            joint_names=self.joint_names,
            max_acceleration=self.limits.max_acceleration,
        )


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


_DEFAULTS = {spec.name: spec.default for spec in PLANNER_PARAMETERS}


def _initial_arm(values):
    """:func:`~.robot_arm.initial_arm`, its errors as a refusal of the parameter to blame."""
    try:
        return initial_arm(values)
    except JointLimitsFileError as error:
        _refuse('joint_limits_file', values['joint_limits_file'], str(error))
    except ValueError as error:
        text = values['robot_description']
        _refuse('robot_description', f"<URDF of {len(text)} characters>", str(error))


def _joint_settings(values, arm):
    """The per-joint settings (``joint_names``, ``limits``, the ranges) for ``arm`` or none."""
    if arm is None:
        return {
            'joint_names': (),
            'limits': Limits(),
            'position_lower': np.zeros(0),
            'position_upper': np.zeros(0),
        }
    values = arm_values(values, arm, {name: _DEFAULTS[name] for name in PER_JOINT_PARAMETERS})
    joint_names = tuple(values['joint_names'])
    if joint_names != arm.model.joint_names:
        _refuse(
            'joint_names',
            values['joint_names'],
            f"joint_names must be the chain joints of {arm.model.name!r} "
            f"{list(arm.model.joint_names)}, got {list(joint_names)} (leave it at its default "
            "to follow the robot model)",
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
    half_open = np.flatnonzero(np.isinf(lower) != np.isinf(upper))
    if half_open.size:
        j = int(half_open[0])
        _refuse(
            'position_lower',
            values['position_lower'],
            f"position_lower and position_upper of {joint_names[j]!r} must both be finite or be "
            f"-.inf and .inf (no range), got [{lower[j]}, {upper[j]}]",
        )
    limits = Limits(
        *(_limit(values, name, dof) for name in LIMIT_PARAMETERS),
        position_lower=lower,
        position_upper=upper,
    )
    return {
        'joint_names': joint_names,
        'limits': limits,
        'position_lower': lower,
        'position_upper': upper,
    }


def settings_from_parameters(values, arm=None):
    """Validate the node's parameter values as a whole, for an arm.

    Parameters
    ----------
    values : mapping of str to parameter value
        Every parameter the node declares.
    arm : fivebfive_planner.node.robot_arm.Arm, optional
        The arm to plan for; default: the one the parameters name
        (:func:`~fivebfive_planner.node.robot_arm.initial_arm`), which is none while it must
        come from the topic. Per-joint parameters at their default follow the arm.

    Returns
    -------
    PlannerSettings
        Without an arm: no joints and no limits (the node refuses every request).

    Raises
    ------
    rclpy.exceptions.InvalidParameterValueException
        Naming the first bad parameter, its value and the rule it breaks.
    """
    if arm is None:
        arm = _initial_arm(values)
    joints = _joint_settings(values, arm)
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
    for name in ('takeover_lead', 'heartbeat_period'):
        value = float(values[name])
        if not (np.isfinite(value) and value > 0):
            _refuse(name, value, f"{name} must be > 0 s, got {value}")
    return PlannerSettings(
        method=_choice(values, 'method', METHODS),
        sample_period=sample_period,
        nurbs_degree=int(values['nurbs_degree']),
        optimize=_choice(values, 'optimize', OPTIMIZE_CHOICES),
        **joints,
        limit_policy=_choice(values, 'limit_policy', LIMIT_POLICIES),
        max_waypoints=int(values['max_waypoints']),
        max_samples=int(values['max_samples']),
        joint_state_timeout=timeout,
        takeover_lead=float(values['takeover_lead']),
        heartbeat_period=float(values['heartbeat_period']),
        publish_mode=_choice(values, 'publish_mode', PUBLISH_MODES),
        arm=arm,
    )
