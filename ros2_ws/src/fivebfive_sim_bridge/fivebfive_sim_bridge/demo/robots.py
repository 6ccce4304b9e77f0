"""The arms the demo runs (``--robot``): what the report, figures, bag and nodes need of each.

A :class:`DemoRobot` holds an arm's joint names, core limits, effort limits, URDF text, taught
waypoints and the parameters both nodes are started with, and gives tool paths and ``/tf``.
:func:`demo_robot` makes one: the youBot (the paper's experiment: its DH forward kinematics, the
planner's and bridge's defaults), or the Panda or the iiwa of ``pybullet_data`` with their shipped
joint_limits.yaml, whose tool paths and link transforms come from :mod:`..link_poses` and
:mod:`..link_transforms`.
"""

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Optional

import numpy as np
import pybullet_data
from fivebfive_planner.client.waypoints_yaml import default_waypoints_path
from fivebfive_planner.core import YOUBOT, youbot_forward_kinematics
from fivebfive_planner.robot.files import (
    load_robot_model,
    shipped_joint_limits,
    youbot_urdf_path,
)
from fivebfive_planner.robot.joint_limits_yaml import model_limits
from fivebfive_planner.robot.youbot_urdf import BASE_LINK

from ..link_poses import LinkPoses
from ..link_transforms import LinkTransforms

ROBOTS = ('youbot', 'panda', 'iiwa')
# The title, pybullet_data's URDF and the tip link of each arm other than the youBot.
_PYBULLET_ARMS = {
    'panda': ('Panda', 'franka_panda/panda.urdf', 'panda_hand'),
    'iiwa': ('iiwa', 'kuka_iiwa/model.urdf', ''),
}


@dataclass(frozen=True, eq=False)
class DemoRobot:
    """One arm of the demo.

    Attributes
    ----------
    key : str
        ``--robot``'s name of it.
    title : str
        For the report (``'youBot'``, ``'Panda'``, ``'iiwa'``).
    joint_names : tuple of str
        The chain's joints, root to tip.
    limits : fivebfive_planner.core.Limits
        What the core plans within: the planner node's limits for this arm.
    max_effort : ndarray, shape (dof,)
        N m, from the URDF.
    urdf : str
        The URDF text the bridge simulates (the bag's ``/robot_description``).
    base_link : str
        The frame of tool positions, markers and ``/tf``'s root.
    waypoints_path : pathlib.Path
        The taught waypoints (the default of ``--waypoints``).
    urdf_path : pathlib.Path or None
        The bridge's ``urdf_path``; None for the youBot (the bridge's default).
    tip_link, joint_limits_file : str
        Both nodes' parameters ('' for the youBot: their defaults).
    """

    key: str
    title: str
    joint_names: tuple
    limits: object
    max_effort: np.ndarray
    urdf: str
    base_link: str
    waypoints_path: Path
    urdf_path: Optional[Path] = None
    tip_link: str = ''
    joint_limits_file: str = ''

    @property
    def is_youbot(self):
        """bool: the paper's arm, with its DH forward kinematics."""
        return self.urdf_path is None

    def waypoint_rules(self):
        """The keyword arguments of ``load_waypoints`` for this arm: its joints and ranges."""
        dof = len(self.joint_names)
        lower, upper = self.limits.position_lower, self.limits.position_upper
        return {
            'joint_names': self.joint_names,
            'position_lower': np.full(dof, -np.inf) if lower is None else lower,
            'position_upper': np.full(dof, np.inf) if upper is None else upper,
        }

    def planner_parameters(self):
        """The planner node's robot parameters (it takes the URDF from the bridge's topic)."""
        if self.is_youbot:
            return {}
        return {'tip_link': self.tip_link, 'joint_limits_file': self.joint_limits_file}

    def bridge_parameters(self):
        """The bridge's robot parameters."""
        if self.is_youbot:
            return {}
        return {
            'urdf_path': str(self.urdf_path),
            'tip_link': self.tip_link,
            'joint_limits_file': self.joint_limits_file,
        }

    @cached_property
    def _poses(self):
        return LinkPoses(self.urdf_path, self.tip_link, self.joint_names)

    def tool_paths(self, positions):
        """The tip link's origin (m, in :attr:`base_link`) at joint positions, shape (m, 3).

        ``positions``: shape (m, dof), in :attr:`joint_names` order.
        """
        if self.is_youbot:
            return youbot_forward_kinematics(positions).positions
        return self._poses.tool_positions(positions)

    @cached_property
    def _transforms(self):
        return LinkTransforms(self._poses.tree)

    def tf_messages(self, stamps, positions):
        """``/tf`` of a non-youBot arm at ``stamps`` (ns, shape (m,)): CDR bytes, one per state.

        ``positions``: shape (m, dof), in :attr:`joint_names` order.
        """
        return self._transforms.messages(stamps, *self._poses.link_frames(positions))

    def tf_static_message(self, stamp):
        """``/tf_static`` of a non-youBot arm (its fixed joints) at ``stamp`` (ns): CDR bytes."""
        origins, orientations = self._poses.link_frames(np.zeros((1, len(self.joint_names))))
        return self._transforms.static_message(stamp, origins[0], orientations[0])


def demo_robot(key):
    """The arm ``key`` (one of :data:`ROBOTS`) as the demo runs it.

    Raises
    ------
    ValueError
        For another ``key``.
    """
    if key == 'youbot':
        return DemoRobot(
            key,
            'youBot',
            YOUBOT.joint_names,
            YOUBOT.limits,
            np.asarray(YOUBOT.max_effort, dtype=float),
            youbot_urdf_path().read_text(encoding='utf-8'),
            BASE_LINK,
            default_waypoints_path(),
        )
    if key not in _PYBULLET_ARMS:
        raise ValueError(f"robot must be one of {list(ROBOTS)}, got {key!r}")
    title, relative, tip = _PYBULLET_ARMS[key]
    urdf_path = Path(pybullet_data.getDataPath()) / relative
    limits_file = shipped_joint_limits(key)
    model = load_robot_model(urdf_path, limits_file, tip)
    return DemoRobot(
        key,
        title,
        model.joint_names,
        model_limits(model),
        np.array([joint.max_effort for joint in model.joints], dtype=float),
        urdf_path.read_text(encoding='utf-8'),
        model.root_link,
        default_waypoints_path().with_name(f'{key}_waypoints.yaml'),
        urdf_path,
        model.tip_link,
        str(limits_file),
    )
