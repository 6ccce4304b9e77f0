"""Which arm the bridge simulates: its URDF, robot model, start pose and limits (no ROS here).

The arm comes from a URDF file (``urdf_path``) or its text (``robot_description``), never both,
with ``tip_link`` and ``joint_limits_file`` laid over it by the planner's own rules and messages
(:func:`fivebfive_planner.node.robot_arm.arm_from_description`): neither URDF given, the shipped
youBot (its URDF and joint_limits.yaml). What a simulator needs beyond a planner is checked too:
an ``<inertial>`` on every link that moves (:meth:`RobotModel.check_inertials`).

PyBullet reads a file, and resolves neither ``package://PKG/...`` URIs nor (from a temporary
file) paths relative to the URDF: :class:`PybulletUrdf` writes the URDF with its mesh filenames
resolved when it has to. ``package://PKG/rest`` becomes ``<PKG's share>/rest`` where the ament
index knows PKG, else ``<folder>/PKG/rest`` for the nearest folder beside or above the URDF that
holds ``PKG``, else ``PKG/rest``, which PyBullet looks up relative to the URDF and in its search
path (``pybullet_data``).
"""

import os
import tempfile
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from fivebfive_planner.core import YOUBOT
from fivebfive_planner.node.robot_arm import arm_from_description
from fivebfive_planner.robot.files import youbot_urdf_path
from fivebfive_planner.robot.joint_limits_yaml import JointLimitsFileError, model_limits
from fivebfive_planner.robot.urdf_model import RobotModel, UrdfError

PACKAGE_SCHEME = 'package://'
FROM_DESCRIPTION = 'robot_description'


class RobotSetupError(ValueError):
    """The arm's parameters name no arm a simulator can load; ``parameter`` is the culprit."""

    def __init__(self, parameter, message):
        super().__init__(message)
        self.parameter = parameter


@dataclass(frozen=True, eq=False)
class SimulatedRobot:
    """The arm the bridge simulates.

    Attributes
    ----------
    model : RobotModel
        The chain to ``tip_link`` with the joint_limits.yaml laid over the URDF's limits.
    urdf : str
        The URDF text, as read (what the bridge publishes on ``robot_description``).
    urdf_path : pathlib.Path or None
        The file it was read from; None for a ``robot_description``.
    is_youbot : bool
        Whether it is the shipped youBot URDF, byte for byte.
    """

    model: RobotModel
    urdf: str
    urdf_path: Optional[Path]
    is_youbot: bool

    @property
    def source(self):
        """str: where the URDF came from (its path, or ``robot_description``)."""
        return FROM_DESCRIPTION if self.urdf_path is None else str(self.urdf_path)


def load_robot(urdf_path='', robot_description='', tip_link='', joint_limits_file=''):
    """The arm of the bridge's robot parameters.

    Parameters
    ----------
    urdf_path : str
        A URDF file; '' for none.
    robot_description : str
        URDF XML; '' for none. At most one of the two; neither: the youBot's URDF.
    tip_link, joint_limits_file : str
        As the planner takes them ('' = the chain's end, the URDF's limits only).

    Returns
    -------
    SimulatedRobot

    Raises
    ------
    RobotSetupError
        Both URDFs given, a file that cannot be read, a URDF or joint limits file that breaks a
        rule; ``parameter`` names the parameter to fix.
    """
    if urdf_path and robot_description:
        raise RobotSetupError(
            'robot_description', "give urdf_path (a file) or robot_description (XML), not both"
        )
    path = None if robot_description else Path(urdf_path or youbot_urdf_path())
    parameter = 'robot_description' if path is None else 'urdf_path'
    if path is None:
        text = robot_description
    else:
        try:
            text = path.read_text(encoding='utf-8')
        except (OSError, UnicodeError) as error:
            message = f"urdf_path {str(path)!r} cannot be read: {error}"
            raise RobotSetupError(parameter, message) from error
    values = {'tip_link': tip_link, 'joint_limits_file': joint_limits_file}
    try:
        model = arm_from_description(text, values, parameter if path is None else str(path)).model
        model.check_inertials()
    except JointLimitsFileError as error:
        raise RobotSetupError('joint_limits_file', str(error)) from error
    except UrdfError as error:
        named = 'tip_link' if 'tip_link' in str(error) else parameter
        raise RobotSetupError(named, str(error)) from error
    except ValueError as error:  # limits on some joints only
        raise RobotSetupError('joint_limits_file', str(error)) from error
    is_youbot = text == youbot_urdf_path().read_text(encoding='utf-8')
    return SimulatedRobot(model, text, path, is_youbot)


def rest_positions(robot):
    """Where the arm starts by default, shape (dof,) in chain order (rad or m).

    The youBot: its candle pose. Any other arm: every joint at 0, clipped into its range.
    """
    if robot.is_youbot:
        return np.array(YOUBOT.candle_positions, dtype=float)
    return zero_clipped(robot.model.joints)


def zero_clipped(joints):
    """Each joint's position 0 clipped into its range (none: 0), shape (len(joints),)."""
    return np.array(
        [
            float(np.clip(0.0, joint.position_lower, joint.position_upper))
            if joint.has_range
            else 0.0
            for joint in joints
        ]
    )


def acceptance_limits(model):
    """The limits a trajectory must keep, per chain joint, from the model.

    Returns
    -------
    dict
        ``position_lower``, ``position_upper`` (rad or m; -inf / inf for a joint without a range),
        ``max_velocity`` (inf where the model has none), each shape (dof,), and
        ``max_acceleration``: shape (dof,), or None when the model has no acceleration limits
        (accelerations then go unchecked). ``AcceptanceRules`` field names.
    """
    limits = model_limits(model)
    dof = model.dof
    if limits.position_lower is None:
        lower, upper = np.full(dof, -np.inf), np.full(dof, np.inf)
    else:
        lower, upper = np.asarray(limits.position_lower), np.asarray(limits.position_upper)
    return {
        'position_lower': lower,
        'position_upper': upper,
        'max_velocity': (
            np.full(dof, np.inf) if limits.max_velocity is None else limits.max_velocity
        ),
        'max_acceleration': limits.max_acceleration,
    }


class PybulletUrdf:
    """A file PyBullet can load for a robot: its own file, or a temporary one removed at close.

    Parameters
    ----------
    robot : SimulatedRobot

    Attributes
    ----------
    path : pathlib.Path
        What to pass to ``loadURDF``.
    """

    def __init__(self, robot):
        self._temporary = None
        base = None if robot.urdf_path is None else robot.urdf_path.resolve().parent
        resolved = resolved_urdf(robot.urdf, base)
        if resolved is None and robot.urdf_path is not None:
            self.path = robot.urdf_path
            return
        handle, name = tempfile.mkstemp(prefix=f'{robot.model.name or "robot"}-', suffix='.urdf')
        with os.fdopen(handle, 'w', encoding='utf-8') as file:
            file.write(robot.urdf if resolved is None else resolved)
        self.path = self._temporary = Path(name)

    def close(self):
        """Remove the temporary file, if one was written (idempotent)."""
        if self._temporary is not None:
            self._temporary.unlink(missing_ok=True)
            self._temporary = None


def resolved_urdf(text, base):
    """The URDF with every mesh filename resolved for PyBullet, or None when none needs it.

    Parameters
    ----------
    text : str
        URDF XML (already parsed once: well-formed).
    base : pathlib.Path or None
        The URDF's folder; None for a ``robot_description`` (relative paths stay relative).

    Returns
    -------
    str or None
        ``package://`` URIs resolved (module notes) and, with ``base``, other relative paths
        made absolute; None when no filename starts with ``package://`` (the file loads as it is).
    """
    root = ElementTree.fromstring(text)
    meshes = [mesh for mesh in root.iter('mesh') if mesh.get('filename')]
    if not any(mesh.get('filename').startswith(PACKAGE_SCHEME) for mesh in meshes):
        return None
    for mesh in meshes:
        filename = mesh.get('filename')
        if filename.startswith(PACKAGE_SCHEME):
            mesh.set('filename', package_file(filename[len(PACKAGE_SCHEME) :], base))
        elif base is not None and not Path(filename).is_absolute():
            mesh.set('filename', str(base / filename))
    return ElementTree.tostring(root, encoding='unicode')


def package_file(reference, base):
    """``PKG/rest`` of a ``package://`` URI as a path (str), by the rules of the module notes."""
    package, _, rest = reference.partition('/')
    share = _ament_share(package)
    if share is not None:
        return str(Path(share) / rest)
    if base is not None:
        for folder in (base, *base.parents):
            if (folder / package).is_dir():
                return str(folder / package / rest)
    return reference


def _ament_share(package):
    """PKG's share folder from the ament index, or None (not installed, or no ament index)."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:  # the PyPI wheels may come without it
        return None
    try:
        return get_package_share_directory(package)
    except (LookupError, ValueError, OSError):  # not installed, or no AMENT_PREFIX_PATH at all
        return None
