"""An arm's ``tf`` and ``tf_static`` messages from its links' frames, as robot_state_publisher's.

A :class:`LinkTree` is what the messages need of a URDF: each joint's ``(parent, child)`` link
names, whether it is fixed, and its parent's index. Given every link's frame in the root link's
frame (PyBullet's forward kinematics: the simulator's own in the bridge, :mod:`.link_poses` in the
demo), :func:`joint_transforms` gives each joint's parent-to-child transform, and
:class:`LinkTransforms` encodes the fixed ones (``tf_static``: one message, they never change) and
the movable ones (``tf``: one message per state) as ``tf2_msgs/TFMessage`` CDR bytes
(:func:`fivebfive_planner.ros.cdr.encode_tf_messages`). The frames are the URDF's links, its root
link the tree's root; every other link is the child of exactly one transform. No PyBullet here:
the bridge node's process loads none.
"""

from typing import NamedTuple

import numpy as np
from fivebfive_planner.ros.cdr import encode_tf_messages
from scipy.spatial.transform import Rotation


class LinkTree(NamedTuple):
    """The joints of a URDF, in PyBullet's (the file's) order: joint j moves link j.

    Attributes
    ----------
    frames : tuple of (str, str)
        ``(parent, child)`` link names of each joint.
    fixed : tuple of bool
        Whether each joint is fixed.
    parents : tuple of int
        The index of each joint's parent link among the links, -1 for the root link.
    """

    frames: tuple
    fixed: tuple
    parents: tuple


def joint_transforms(tree, origins, orientations):
    """Each joint's parent-to-child transform from the links' frames in the root link's frame.

    Parameters
    ----------
    tree : LinkTree
    origins : ndarray, shape (m, k, 3)
        Each link's origin (m) at m states, k links (the joints' children, in the tree's order).
    orientations : ndarray, shape (m, k, 4)
        Each link's orientation, quaternion ``(x, y, z, w)``.

    Returns
    -------
    translations : ndarray, shape (m, k, 3)
        The child link's origin in the parent link's frame (m).
    quaternions : ndarray, shape (m, k, 4)
        Its orientation there, ``(x, y, z, w)``.
    """
    origins, orientations = np.asarray(origins, float), np.asarray(orientations, float)
    parents = np.asarray(tree.parents, dtype=int)
    # The root link's frame is the reference; a child of another link is seen from that link.
    parent_origins = np.zeros_like(origins)
    parent_orientations = np.zeros_like(orientations)
    parent_orientations[..., 3] = 1.0
    linked = parents >= 0
    parent_origins[:, linked] = origins[:, parents[linked]]
    parent_orientations[:, linked] = orientations[:, parents[linked]]
    seen_from_parent = Rotation.from_quat(parent_orientations.reshape(-1, 4)).inv()
    translations = seen_from_parent.apply((origins - parent_origins).reshape(-1, 3))
    quaternions = (seen_from_parent * Rotation.from_quat(orientations.reshape(-1, 4))).as_quat()
    return translations.reshape(origins.shape), quaternions.reshape(orientations.shape)


class LinkTransforms:
    """The ``tf`` and ``tf_static`` messages of one arm.

    Parameters
    ----------
    tree : LinkTree

    Attributes
    ----------
    static_frames, moving_frames : list of (str, str)
        ``(parent, child)`` link names of the fixed and of the movable joints.
    """

    def __init__(self, tree):
        self._tree = tree
        self._fixed = np.array(tree.fixed, dtype=bool)
        self.static_frames = [f for f, fixed in zip(tree.frames, self._fixed) if fixed]
        self.moving_frames = [f for f, fixed in zip(tree.frames, self._fixed) if not fixed]

    def static_message(self, stamp, origins, orientations):
        """``tf_static`` at ``stamp`` (int, ns): every fixed joint's transform (may be none).

        ``origins`` (k, 3) and ``orientations`` (k, 4): the links' frames at any one state (a
        fixed joint's transform is the same at every state).
        """
        translations, quaternions = joint_transforms(self._tree, [origins], [orientations])
        fixed = self._fixed
        return encode_tf_messages(
            self.static_frames, np.array([stamp]), translations[:, fixed], quaternions[:, fixed]
        )[0]

    def messages(self, stamps, origins, orientations):
        """``tf`` at each state: every movable joint's transform.

        Parameters
        ----------
        stamps : ndarray of int, shape (m,)
            ns.
        origins, orientations : ndarray, shapes (m, k, 3) and (m, k, 4)
            The links' frames at each state (:func:`joint_transforms`).

        Returns
        -------
        list of bytes
            One message per state.
        """
        translations, quaternions = joint_transforms(self._tree, origins, orientations)
        moving = ~self._fixed
        return encode_tf_messages(
            self.moving_frames, stamps, translations[:, moving], quaternions[:, moving]
        )
