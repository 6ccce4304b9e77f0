"""Forward kinematics of any URDF arm with PyBullet: tool paths and every link's transform.

:class:`LinkPoses` loads a URDF into a PyBullet DIRECT client of its own (no physics is stepped)
and, for joint positions, sets every movable joint (``resetJointState``) and reads the links'
frames (``getLinkStates`` with forward kinematics): the tip link's origin in the base frame, as
the bridge's ``tool_position`` gives it, and each URDF joint's parent-to-child transform, as
``/tf`` and ``/tf_static`` carry them. The demo uses it for arms without the youBot's DH model.
"""

import numpy as np
import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient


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
    """

    def __init__(self, urdf_path, tip_link, joint_names, held=None):
        self._client = BulletClient(connection_mode=pybullet.DIRECT)
        client = self._client
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self._body = client.loadURDF(str(urdf_path), useFixedBase=True)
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
        self._parents = [info[16] for info in infos]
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
        for index, value in zip(self._columns, positions):
            self._client.resetJointState(self._body, index, float(value))

    def _world_frames(self):
        """Every link's URDF frame in the base frame: positions (k, 3), quaternions (k, 4)."""
        states = self._client.getLinkStates(self._body, self._links, computeForwardKinematics=True)
        return np.array([s[4] for s in states]), np.array([s[5] for s in states])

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
        count = len(self._links)
        translations = np.empty((len(rows), count, 3))
        quaternions = np.empty((len(rows), count, 4))
        identity = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        client = self._client
        for k, row in enumerate(rows):
            self._set(row)
            origins, orientations = self._world_frames()
            for j, parent in enumerate(self._parents):
                inverse = (
                    identity
                    if parent < 0
                    else client.invertTransform(origins[parent], orientations[parent])
                )
                translations[k, j], quaternions[k, j] = client.multiplyTransforms(
                    *inverse, origins[j], orientations[j]
                )
        return translations, quaternions

    def close(self):
        """Disconnect the PyBullet client."""
        self._client.disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
