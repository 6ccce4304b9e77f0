"""Forward kinematics of any URDF arm with PyBullet: tool paths and every link's frame.

:func:`link_tree` reads a loaded body's joints as a :class:`~.link_transforms.LinkTree` (the
simulator's plant uses it too). :class:`LinkPoses` loads a URDF into a PyBullet DIRECT client of
its own (no physics is stepped, no shapes are loaded) and, for joint positions, sets every movable
joint and reads the links' frames (``getLinkStates`` with forward kinematics): the tip link's
origin in the base frame, as the bridge's ``tool_position`` gives it, and every link's frame, from
which :mod:`.link_transforms` makes ``tf`` and ``tf_static``. The demo uses it for arms without
the youBot's DH model; the bridge takes the frames from its simulator.
"""

import numpy as np
import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from .link_transforms import LinkTree

# Kinematics needs the links' frames only: loading no meshes makes a mesh-heavy arm (the Panda)
# load ten times faster.
_NO_SHAPES = pybullet.URDF_IGNORE_VISUAL_SHAPES | pybullet.URDF_IGNORE_COLLISION_SHAPES


def link_tree(client, body):
    """The :class:`~.link_transforms.LinkTree` of ``body`` in ``client`` (a BulletClient)."""
    infos = [client.getJointInfo(body, j) for j in range(client.getNumJoints(body))]
    base = client.getBodyInfo(body)[0].decode()
    links = [info[12].decode() for info in infos]
    return LinkTree(
        tuple(
            (base if info[16] < 0 else links[info[16]], links[j]) for j, info in enumerate(infos)
        ),
        tuple(info[2] == pybullet.JOINT_FIXED for info in infos),
        tuple(info[16] for info in infos),
    )


class LinkPoses:
    """A URDF arm in a PyBullet DIRECT client, for its links' poses; :meth:`close` ends it.

    Parameters
    ----------
    urdf_path : str or pathlib.Path
        A file PyBullet can load (meshes found beside it or in ``pybullet_data``).
    tip_link : str
        The link whose origin :meth:`tool_positions` gives.
    joint_names : sequence of str
        The columns of the positions passed in (every movable joint not named stays at
        ``held``).
    held : dict of str to float, optional
        Positions of movable joints not in ``joint_names`` (rad or m); 0 for those not given.

    Attributes
    ----------
    joint_names : tuple of str
    tree : LinkTree
        The URDF's joints, in the order of :meth:`link_frames`' links.
    """

    def __init__(self, urdf_path, tip_link, joint_names, held=None):
        self.joint_names = tuple(joint_names)
        self._client = BulletClient(connection_mode=pybullet.DIRECT)
        client = self._client
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self._body = client.loadURDF(str(urdf_path), useFixedBase=True, flags=_NO_SHAPES)
        self.tree = link_tree(client, self._body)
        links = [child for _, child in self.tree.frames]
        if tip_link not in links:
            raise ValueError(f"{urdf_path}: no link named {tip_link!r}")
        self._tip = links.index(tip_link)
        self._links = list(range(len(links)))
        infos = [client.getJointInfo(self._body, j) for j in self._links]
        movable = {info[1].decode(): info[0] for info in infos if info[2] != pybullet.JOINT_FIXED}
        missing = [name for name in joint_names if name not in movable]
        if missing:
            raise ValueError(f"{urdf_path}: no movable joints named {missing}")
        self._columns = [movable[name] for name in joint_names]
        for name, index in movable.items():
            if name not in joint_names:
                client.resetJointState(self._body, index, float((held or {}).get(name, 0.0)))

    def _set(self, positions):
        self._client.resetJointStatesMultiDof(
            self._body, self._columns, [[value] for value in positions]
        )

    def link_frames(self, positions):
        """Every link's URDF frame in the base frame at each row of ``positions``.

        Parameters
        ----------
        positions : array_like, shape (m, len(joint_names))

        Returns
        -------
        origins : ndarray, shape (m, k, 3)
            m; k links, the children of :attr:`tree`'s joints.
        orientations : ndarray, shape (m, k, 4)
            Quaternions ``(x, y, z, w)``.
        """
        rows = np.asarray(positions, dtype=float)
        origins = np.empty((len(rows), len(self._links), 3))
        orientations = np.empty((len(rows), len(self._links), 4))
        for k, row in enumerate(rows.tolist()):
            self._set(row)
            states = self._client.getLinkStates(
                self._body, self._links, computeForwardKinematics=True
            )
            origins[k] = [state[4] for state in states]
            orientations[k] = [state[5] for state in states]
        return origins, orientations

    def tool_positions(self, positions):
        """The tip link's origin (m, base frame) at each row of ``positions``.

        Parameters
        ----------
        positions : array_like, shape (m, len(joint_names))

        Returns
        -------
        ndarray, shape (m, 3)
        """
        points = np.empty((len(positions), 3))
        for k, row in enumerate(np.asarray(positions, dtype=float)):
            self._set(row)
            state = self._client.getLinkState(self._body, self._tip, computeForwardKinematics=True)
            points[k] = state[4]
        return points

    def close(self):
        """Disconnect the PyBullet client."""
        self._client.disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
