"""Forward kinematics of any URDF arm with PyBullet: tool paths and every link's transform.

:class:`LinkPoses` loads a URDF into a PyBullet DIRECT client of its own (no physics is stepped,
no shapes are loaded) and, for joint positions, sets every movable joint and reads the links'
frames (``getLinkStates`` with forward kinematics): the tip link's origin in the base frame, as
the bridge's ``tool_position`` gives it, and each URDF joint's parent-to-child transform, as
``tf`` and ``tf_static`` carry them (:mod:`.link_transforms`). The bridge publishes those of every
arm; the demo's bag uses them for arms without the youBot's DH model.
"""

import numpy as np
import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient
from scipy.spatial.transform import Rotation

# Kinematics needs the links' frames only: loading no meshes makes a mesh-heavy arm (the Panda)
# load ten times faster.
_NO_SHAPES = pybullet.URDF_IGNORE_VISUAL_SHAPES | pybullet.URDF_IGNORE_COLLISION_SHAPES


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
    base_link : str
        The URDF's root link.
    frames : list of (str, str)
        ``(parent, child)`` link names of every URDF joint, in PyBullet's (the file's) order.
    fixed : ndarray of bool, shape (len(frames),)
        Which of them are fixed joints.
    """

    def __init__(self, urdf_path, tip_link, joint_names, held=None):
        self.joint_names = tuple(joint_names)
        self._client = BulletClient(connection_mode=pybullet.DIRECT)
        client = self._client
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self._body = client.loadURDF(str(urdf_path), useFixedBase=True, flags=_NO_SHAPES)
        infos = [
            client.getJointInfo(self._body, j) for j in range(client.getNumJoints(self._body))
        ]
        self.base_link = client.getBodyInfo(self._body)[0].decode()
        links = [info[12].decode() for info in infos]
        if tip_link not in links:
            raise ValueError(f"{urdf_path}: no link named {tip_link!r}")
        self._tip = links.index(tip_link)
        self._links = list(range(len(infos)))
        # (parent, child) of every URDF joint; PyBullet's joint j moves link j.
        self.frames = [
            (self.base_link if info[16] < 0 else links[info[16]], links[j])
            for j, info in enumerate(infos)
        ]
        self._parents = np.array([info[16] for info in infos], dtype=int)
        self.fixed = np.array([info[2] == pybullet.JOINT_FIXED for info in infos])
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

    def _world_frames(self, rows):
        """Every link's URDF frame in the base frame at each row of joint positions.

        Returns positions (m, k, 3) and quaternions (m, k, 4), ``(x, y, z, w)``.
        """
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

    def joint_transforms(self, positions):
        """Each URDF joint's parent-to-child transform (the order of :attr:`frames`).

        Parameters
        ----------
        positions : array_like, shape (m, len(joint_names))

        Returns
        -------
        translations : ndarray, shape (m, k, 3)
            The child frame's origin in the parent frame (m), k URDF joints.
        quaternions : ndarray, shape (m, k, 4)
            Its orientation, ``(x, y, z, w)``.
        """
        rows = np.asarray(positions, dtype=float)
        origins, orientations = self._world_frames(rows)
        # The base link's frame is the world's; a child of another link is seen from that link.
        parent_origins = np.zeros_like(origins)
        parent_orientations = np.zeros_like(orientations)
        parent_orientations[..., 3] = 1.0
        linked = self._parents >= 0
        parent_origins[:, linked] = origins[:, self._parents[linked]]
        parent_orientations[:, linked] = orientations[:, self._parents[linked]]
        seen_from_parent = Rotation.from_quat(parent_orientations.reshape(-1, 4)).inv()
        translations = seen_from_parent.apply((origins - parent_origins).reshape(-1, 3))
        quaternions = (
            seen_from_parent * Rotation.from_quat(orientations.reshape(-1, 4))
        ).as_quat()
        return translations.reshape(origins.shape), quaternions.reshape(orientations.shape)

    def close(self):
        """Disconnect the PyBullet client."""
        self._client.disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
