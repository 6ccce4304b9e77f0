"""MoveIt's joint_limits.yaml laid over a robot model: the acceleration and jerk limits, and more.

The format (``config/robots/panda/joint_limits.yaml`` is an example)::

    default_velocity_scaling_factor: 0.1      # optional, accepted and not applied
    default_acceleration_scaling_factor: 0.1  # optional, accepted and not applied
    joint_limits:
      panda_joint1:
        has_position_limits: true
        min_position: -2.9671
        max_position: 2.9671
        has_velocity_limits: true
        max_velocity: 2.175
        has_acceleration_limits: true
        max_acceleration: 3.75
        has_jerk_limits: true
        max_jerk: 300.0

* ``joint_limits`` may also sit under ``robot_description_planning:``, as MoveIt 2's own configs
  write it.
* Every key is optional. A value replaces the URDF's; ``has_*: false`` removes that limit (its
  value, if given, is ignored, as MoveIt does); ``has_*: true`` keeps the URDF's limit or needs
  the value where the URDF has none. No acceleration or jerk limit means none.
* A joint is a movable joint of the URDF: on the chain, or off it (a gripper's fingers, whose
  limits the model keeps for the simulator).
* The two scaling factors are MoveIt's defaults for scaling a request down; this planner plans at
  the limits themselves, so they are checked (a number in (0, 1]) and not applied.
* Unknown keys, joints not in the URDF, non-positive limits, ``min_position >= max_position`` and
  non-numbers are errors naming the file, the line, the joint, the key and the value.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from ..core import Limits
from ..yaml_document import FileFormatError, YamlDocument

SCALING_KEYS = ('default_velocity_scaling_factor', 'default_acceleration_scaling_factor')
TOP_LEVEL_KEYS = ('joint_limits',) + SCALING_KEYS
MOVEIT_2_WRAPPER = 'robot_description_planning'
# has_* key -> its value's key, which is also the JointModel field it sets.
LIMIT_KEYS = {
    'has_velocity_limits': 'max_velocity',
    'has_acceleration_limits': 'max_acceleration',
    'has_jerk_limits': 'max_jerk',
}
POSITION_KEYS = ('has_position_limits', 'min_position', 'max_position')
JOINT_KEYS = POSITION_KEYS + tuple(key for pair in LIMIT_KEYS.items() for key in pair)


class JointLimitsFileError(FileFormatError):
    """A joint_limits.yaml breaks a rule of its format (``field`` e.g. ``'joint_limits.j1'``)."""


def load_joint_limits(model, path):
    """``model`` with the joint limits of the file at ``path`` laid over it.

    Parameters
    ----------
    model : RobotModel
    path : str or pathlib.Path

    Returns
    -------
    RobotModel

    Raises
    ------
    JointLimitsFileError
        If the file cannot be read or breaks a rule of the module notes.
    """
    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as error:
        raise JointLimitsFileError(
            str(path), None, 'document', f"cannot be read: {error}"
        ) from error
    return apply_joint_limits(model, text, str(path))


def apply_joint_limits(model, text, source='<string>'):
    """``model`` with the joint limits of a joint_limits.yaml document laid over it.

    Parameters
    ----------
    model : RobotModel
    text : str
        The YAML document.
    source : str
        Its name in error messages.

    Returns
    -------
    RobotModel

    Raises
    ------
    JointLimitsFileError
        If the document breaks a rule of the module notes.
    """
    document = YamlDocument(text, source, JointLimitsFileError)
    if document.root is None:
        document.fail(None, 'document', f"is empty; expected the keys {list(TOP_LEVEL_KEYS)}")
    top = document.mapping(document.root, '', TOP_LEVEL_KEYS + (MOVEIT_2_WRAPPER,))
    prefix = ''
    if MOVEIT_2_WRAPPER in top:
        if len(top) > 1:
            document.fail(
                document.root,
                MOVEIT_2_WRAPPER,
                f"holds joint_limits, so no other top-level key may be given, got {list(top)}",
            )
        prefix = MOVEIT_2_WRAPPER + '.'
        top = document.mapping(top[MOVEIT_2_WRAPPER], MOVEIT_2_WRAPPER, TOP_LEVEL_KEYS)
    for key in SCALING_KEYS:
        if key in top:
            factor = document.number(top[key], prefix + key)
            if not 0.0 < factor <= 1.0:
                document.fail(top[key], prefix + key, f"must be in (0, 1], got {factor}")
    if 'joint_limits' not in top:
        return model
    field = prefix + 'joint_limits'
    by_name = {joint.name: joint for joint in model.joints + model.other_joints}
    node = top['joint_limits']
    if isinstance(node, yaml.ScalarNode) and document.scalar(node) is None:
        return model
    if isinstance(node, yaml.MappingNode):
        for key_node, _ in node.value:
            name = document.scalar(key_node) if isinstance(key_node, yaml.ScalarNode) else None
            if name not in by_name:
                document.fail(
                    key_node,
                    f"{field}.{name}",
                    f"joint {name!r} is not a movable joint of {model.name!r} "
                    f"({model.source}); its movable joints are {list(by_name)}",
                )
    entries = document.mapping(node, field, tuple(by_name))
    overlaid = dict(by_name)
    for name, entry in entries.items():
        overlaid[name] = _overlay(document, by_name[name], entry, f"{field}.{name}")
    return model.with_joints(
        [overlaid[joint.name] for joint in model.joints],
        [overlaid[joint.name] for joint in model.other_joints],
    )


def _overlay(document, joint, node, field):
    """One joint's entry laid over its JointModel."""
    items = document.mapping(node, field, JOINT_KEYS)
    changes = {}
    for flag, key in LIMIT_KEYS.items():
        enabled = document.boolean(items[flag], f"{field}.{flag}") if flag in items else True
        value = document.number(items[key], f"{field}.{key}") if key in items else None
        if not enabled:
            changes[key] = None
        elif value is not None:
            if not value > 0:
                document.fail(items[key], f"{field}.{key}", f"must be > 0, got {value}")
            changes[key] = value
        elif flag in items and getattr(joint, key) is None:
            document.fail(items[flag], f"{field}.{flag}", f"is true but {key} is not given")
    changes.update(_position_overlay(document, joint, items, field))
    return replace(joint, **changes)


def _position_overlay(document, joint, items, field):
    """The range fields an entry sets (an empty dict when it sets none)."""
    enabled = True
    if 'has_position_limits' in items:
        enabled = document.boolean(items['has_position_limits'], f"{field}.has_position_limits")
    values = {
        key: document.number(items[key], f"{field}.{key}")
        for key in ('min_position', 'max_position')
        if key in items
    }
    if not enabled:
        return {'position_lower': None, 'position_upper': None}
    lower = values.get('min_position', joint.position_lower)
    upper = values.get('max_position', joint.position_upper)
    if (lower is None) != (upper is None):
        missing = 'max_position' if upper is None else 'min_position'
        document.fail(
            items.get('min_position', items.get('max_position')),
            f"{field}.{missing}",
            f"is needed: joint {joint.name!r} ({joint.type}) has no range in the URDF",
        )
    if lower is None and 'has_position_limits' in items:
        document.fail(
            items['has_position_limits'],
            f"{field}.has_position_limits",
            "is true but min_position and max_position are not given "
            f"(joint {joint.name!r} has no range in the URDF)",
        )
    if lower is not None and not lower < upper:
        key = 'min_position' if 'min_position' in items else 'max_position'
        document.fail(
            items[key],
            f"{field}.{key}",
            f"min_position must be below max_position, got {lower} >= {upper}",
        )
    return {'position_lower': lower, 'position_upper': upper}


def model_limits(model):
    """The core's :class:`~fivebfive_planner.core.Limits` of the model's chain joints.

    Parameters
    ----------
    model : RobotModel

    Returns
    -------
    Limits
        Each order (velocity, acceleration, jerk) set when every chain joint has it, None when no
        joint has it. The ranges set when some joint has one, a joint without (continuous, or
        removed by the yaml) from -inf to inf; None when no joint has one.

    Raises
    ------
    ValueError
        If some chain joints have a velocity, acceleration or jerk limit and others do not:
        ``Limits`` holds one for every joint or none, so the message names the joints that lack
        it.
    """
    values = {}
    for name in ('max_velocity', 'max_acceleration', 'max_jerk'):
        present = [getattr(joint, name) is not None for joint in model.joints]
        if any(present) and not all(present):
            lacking = [joint.name for joint, has in zip(model.joints, present) if not has]
            raise ValueError(
                f"{model.source}: joints {lacking} have no {name} while the other chain joints "
                "have one; give them one in joint_limits.yaml or remove it from all"
            )
        values[name] = [getattr(joint, name) for joint in model.joints] if all(present) else None
    if any(joint.has_range for joint in model.joints):
        values['position_lower'] = [
            joint.position_lower if joint.has_range else -np.inf for joint in model.joints
        ]
        values['position_upper'] = [
            joint.position_upper if joint.has_range else np.inf for joint in model.joints
        ]
    return Limits(**values)
