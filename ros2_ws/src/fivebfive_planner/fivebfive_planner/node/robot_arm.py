"""Which arm the planner node plans for, and the per-joint values it takes from it: pure, no ROS.

The arm is a :class:`~fivebfive_planner.robot.urdf_model.RobotModel` from a URDF, with MoveIt's
joint_limits.yaml laid over it (``joint_limits_file``) and the chain ending at ``tip_link``:

* ``robot_description`` given (URDF XML): that arm, for good; the topic is not read.
* ``robot_description`` empty and ``tip_link`` or ``joint_limits_file`` given: the arm comes from
  the ``robot_description`` topic (what robot_state_publisher or the bridge publishes), with
  them; until it does there is none (:func:`initial_arm` gives None) and every request is
  refused, saying so.
* None of the three given: the youBot of the paper (its URDF and shipped joint_limits.yaml), until
  a ``robot_description`` arrives on the topic; that arm then replaces it, with the URDF's limits
  only (give ``joint_limits_file`` for its acceleration and jerk limits).
* Without ``joint_limits_file``, the shipped youBot URDF itself (byte for byte, as the bridge
  publishes it by default) keeps its shipped joint_limits.yaml, so the paper's experiment plans
  with the same limits whether the arm came from the topic or not.

A per-joint parameter (``joint_names``, ``max_velocity``, ``max_acceleration``, ``max_jerk``,
``position_lower``, ``position_upper``) at its declared default (the youBot's values) follows the
arm; given another value, it overrides the arm, one value per arm joint (:func:`arm_values`).
"""

from dataclasses import dataclass

import numpy as np

from fivebfive_planner.robot.files import shipped_joint_limits, youbot_model, youbot_urdf_path
from fivebfive_planner.robot.joint_limits_yaml import load_joint_limits, model_limits
from fivebfive_planner.robot.urdf_model import RobotModel, parse_urdf

FROM_PARAMETER = 'the robot_description parameter'
FROM_TOPIC = 'robot_description topic'
DEFAULT_YOUBOT = 'the default youBot, until a robot_description arrives'
ROBOT_PARAMETERS = ('robot_description', 'tip_link', 'joint_limits_file')
PER_JOINT_PARAMETERS = (
    'joint_names',
    'max_velocity',
    'max_acceleration',
    'max_jerk',
    'position_lower',
    'position_upper',
)


@dataclass(frozen=True, eq=False)
class Arm:
    """The robot the node plans for and where it came from.

    Attributes
    ----------
    model : RobotModel
        Its chain, limits overlaid.
    source : str
        :data:`FROM_PARAMETER`, :data:`DEFAULT_YOUBOT`, or the topic's full name.
    """

    model: RobotModel
    source: str

    def describe(self):
        """The arm in words: robot, where it came from, tip and joints (str)."""
        return (
            f"{self.model.name} from {self.source}, tip {self.model.tip_link}, "
            f"joints {list(self.model.joint_names)}"
        )


def reads_topic(values):
    """Whether the node takes its arm from the ``robot_description`` topic (bool)."""
    return values['robot_description'] == ''


def initial_arm(values):
    """The arm the parameters name at start-up, or None while it must come from the topic.

    Parameters
    ----------
    values : mapping of str to parameter value
        At least :data:`ROBOT_PARAMETERS`.

    Returns
    -------
    Arm or None

    Raises
    ------
    ValueError
        If the URDF, the tip link or the joint limits file break a rule
        (``UrdfError``, ``JointLimitsFileError``, or a limit on some joints only).
    """
    if not reads_topic(values):
        return arm_from_description(values['robot_description'], values, FROM_PARAMETER)
    if values['tip_link'] or values['joint_limits_file']:
        return None
    return checked_arm(youbot_model(), DEFAULT_YOUBOT)


def arm_from_description(text, values, source):
    """The arm of a URDF document with the node's ``tip_link`` and ``joint_limits_file``.

    Parameters
    ----------
    text : str
        URDF XML.
    values : mapping of str to parameter value
        At least ``tip_link`` and ``joint_limits_file``.
    source : str
        The document's name in messages (the parameter, or the topic's full name).

    Returns
    -------
    Arm

    Raises
    ------
    ValueError
        As :func:`initial_arm`.
    """
    model = parse_urdf(text, values['tip_link'], source)
    limits_file = values['joint_limits_file']
    if not limits_file and text == youbot_urdf_path().read_text(encoding='utf-8'):
        limits_file = shipped_joint_limits('youbot')
    if limits_file:
        model = load_joint_limits(model, limits_file)
    return checked_arm(model, source)


def checked_arm(model, source):
    """``Arm(model, source)`` once its limits make the core's ``Limits`` (else ValueError)."""
    model_limits(model)
    return Arm(model, source)


def arm_values(values, arm, defaults):
    """``values`` with the per-joint parameters at their default replaced by the arm's own.

    Parameters
    ----------
    values : mapping of str to parameter value
    arm : Arm
    defaults : mapping of str to parameter value
        The declared defaults of :data:`PER_JOINT_PARAMETERS`.

    Returns
    -------
    dict
        The arm's joint names; its limits, ``.inf`` for every joint where it has none; its
        ranges, ``-.inf`` / ``.inf`` for a joint without one. Parameters given another value than
        their default are kept as given.
    """
    model = arm.model
    limits = model_limits(model)
    dof = model.dof
    lower, upper = (
        (np.full(dof, -np.inf), np.full(dof, np.inf))
        if limits.position_lower is None
        else (limits.position_lower, limits.position_upper)
    )
    own = {
        'joint_names': list(model.joint_names),
        'position_lower': lower.tolist(),
        'position_upper': upper.tolist(),
    }
    for name in ('max_velocity', 'max_acceleration', 'max_jerk'):
        limit = getattr(limits, name)
        own[name] = [np.inf] * dof if limit is None else limit.tolist()
    result = dict(values)
    for name in PER_JOINT_PARAMETERS:
        if list(values[name]) == list(defaults[name]):
            result[name] = own[name]
    return result
