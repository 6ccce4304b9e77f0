"""Robot models from files: a URDF and an optional joint_limits.yaml, and the robots shipped.

The package ships the youBot (its URDF, generated from the paper's DH table, and its
joint_limits.yaml holding the limits of :data:`fivebfive_planner.core.YOUBOT`) and the
joint_limits.yaml of the Panda and the iiwa whose URDFs come with PyBullet's ``pybullet_data``.
"""

from pathlib import Path

from ..ros.share import share_file
from .joint_limits_yaml import load_joint_limits
from .urdf_model import UrdfError, parse_urdf

PACKAGE = 'fivebfive_planner'
SHIPPED_ROBOTS = ('youbot', 'panda', 'iiwa')
YOUBOT_URDF = 'urdf/youbot_arm.urdf'


def load_robot_model(urdf_path, joint_limits_path='', tip_link=''):
    """The robot model of a URDF file, with a MoveIt joint_limits.yaml laid over it.

    Parameters
    ----------
    urdf_path : str or pathlib.Path
    joint_limits_path : str or pathlib.Path
        '' for the URDF's limits only.
    tip_link : str
        The chain's last link; '' to find it (:mod:`.urdf_model`).

    Returns
    -------
    RobotModel

    Raises
    ------
    UrdfError
        If the URDF cannot be read or breaks a rule of :mod:`.urdf_model`.
    JointLimitsFileError
        If the joint limits file cannot be read or breaks a rule of :mod:`.joint_limits_yaml`.
    """
    path = Path(urdf_path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as error:
        raise UrdfError(str(path), f"cannot be read: {error}") from error
    model = parse_urdf(text, tip_link, str(path))
    return load_joint_limits(model, joint_limits_path) if str(joint_limits_path) else model


def shipped_joint_limits(robot):
    """The path of a shipped robot's joint_limits.yaml.

    Parameters
    ----------
    robot : str
        One of :data:`SHIPPED_ROBOTS`.

    Returns
    -------
    pathlib.Path
    """
    if robot not in SHIPPED_ROBOTS:
        raise ValueError(f"robot must be one of {list(SHIPPED_ROBOTS)}, got {robot!r}")
    return share_file(PACKAGE, f'config/robots/{robot}/joint_limits.yaml')


def youbot_urdf_path():
    """The youBot's URDF, ``share/fivebfive_planner/urdf/youbot_arm.urdf`` (a Path)."""
    return share_file(PACKAGE, YOUBOT_URDF)


def youbot_model():
    """The youBot as a robot model: its URDF with its joint_limits.yaml laid over it."""
    return load_robot_model(youbot_urdf_path(), shipped_joint_limits('youbot'))
