"""A fixed-base arm in headless PyBullet under computed-torque control (no ROS, no trajectories).

:class:`ArmPlant` owns one PyBullet physics server (DIRECT mode, its own client id, so several can
run in one process), loads a URDF with a fixed base, gravity on and a fixed time step, and tracks a
commanded state at every step. The arm is a robot model of the same URDF
(:mod:`fivebfive_planner.robot.urdf_model`): the chain joints it drives, in chain order, the
movable joints off the chain (a gripper's fingers) it holds still, the tip link whose origin it
reports, and the limits (ranges, velocities, efforts).

Controller
----------
Computed torque (inverse dynamics with PD in the acceleration)::

    a_cmd = a_d + kp (q_d - q) + kd (v_d - v),   kp = wn^2,  kd = 2 zeta wn
    tau   = clip(ID(q, v, a_cmd), -max_effort, max_effort)   (no effort limit: no clip)

``ID`` is ``pybullet.calculateInverseDynamics`` of the same model (M(q) a + C(q, v) v + g(q)),
applied in torque mode with the motors' default velocity control disabled and PyBullet's default
link damping removed, so the model is exact and the closed loop is ``e'' + kd e' + kp e = 0`` until
an effort limit clips. Default ``wn = 50 rad/s``, ``zeta = 1`` (critically damped;
``wn * time_step = 0.05`` keeps the 1 ms discrete loop far from instability). The tracking goals
are asserted by ``tests/bridge/test_sim.py``.

PyBullet's POSITION_CONTROL with velocity feed-forward tracks as closely, because it is a
constraint solved inside the physics step rather than a controller with physical gains. Computed
torque was chosen because its torques are explicit: the reported efforts are exactly what the arm
received, the clamp to the effort limits is ours and visible (``saturated_steps`` of the
execution reports), ``integral tau^2 dt`` means what it says, and the error obeys a known
second-order law.

Speed: the step loop calls PyBullet directly (no ``BulletClient`` attribute look-up) and works on
Python lists of floats, a block of steps per call, so most of a step is PyBullet's own
(stepSimulation, joint states, inverse dynamics, torques).
"""

from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet
import pybullet_data
from fivebfive_planner.core import finite_array
from fivebfive_planner.robot.files import youbot_urdf_path
from pybullet_utils.bullet_client import BulletClient

from .bridge_robot import zero_clipped
from .link_poses import link_tree
from .scheduling import DEFAULT_TIME_STEP

GRAVITY = 9.81
DEFAULT_NATURAL_FREQUENCY = 50.0
DEFAULT_DAMPING_RATIO = 1.0


def default_urdf_path():
    """The youBot's URDF, ``share/fivebfive_planner/urdf/youbot_arm.urdf``.

    Next to the sources (editable install) or in ``share/`` (colcon install): see
    :func:`fivebfive_planner.robot.files.youbot_urdf_path`.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If neither place holds it.
    """
    return youbot_urdf_path()


class JointStates(NamedTuple):
    """Measured joint state, each field shape (dof,).

    In rad, rad/s, and the applied (clamped) torque in N m (m, m/s and N for a prismatic joint).
    """

    positions: np.ndarray
    velocities: np.ndarray
    efforts: np.ndarray


def _limits(joints, name):
    """A per-joint limit of ``joints`` as shape (len(joints),), inf where a joint has none."""
    return np.array(
        [np.inf if getattr(joint, name) is None else getattr(joint, name) for joint in joints],
        dtype=float,
    )


class ArmPlant:
    """One simulated fixed-base arm: PyBullet DIRECT, gravity, fixed step, computed-torque control.

    Parameters
    ----------
    urdf_path : str or Path
        The arm's URDF, as PyBullet loads it (mesh filenames resolved:
        :class:`~fivebfive_sim_bridge.bridge_robot.PybulletUrdf`).
    model : fivebfive_planner.robot.urdf_model.RobotModel
        The same URDF's model: the chain joints it drives (``model.joints``, in chain order), the
        joints off the chain it holds still (``model.other_joints``), the link whose origin
        :meth:`tool_position` reports (``model.tip_link``), and the limits.
    time_step : float
        Physics and control step (s), in (0, 0.01].
    natural_frequency : float
        Closed-loop ``wn`` (rad/s) of the computed-torque controller.
    damping_ratio : float
        Closed-loop ``zeta``.

    Attributes
    ----------
    link_tree : fivebfive_sim_bridge.link_transforms.LinkTree
        Every URDF joint, for the links' frames of :meth:`measure` (``tf``).

    Raises
    ------
    ValueError
        A bad time step or gain; a URDF that is not a file, cannot be loaded, or whose movable
        joints or tip link are not the model's.

    Notes
    -----
    The inverse dynamics takes every movable joint, so the joints off the chain (a gripper's
    fingers) are controlled too: held at 0 clipped into their range, at rest. The arm starts
    where the URDF puts it until :meth:`reset`. Call :meth:`close` when done; each instance has
    its own physics client. Not thread-safe.
    """

    def __init__(
        self,
        urdf_path,
        model,
        time_step=DEFAULT_TIME_STEP,
        natural_frequency=DEFAULT_NATURAL_FREQUENCY,
        damping_ratio=DEFAULT_DAMPING_RATIO,
    ):
        time_step = float(time_step)
        if not (np.isfinite(time_step) and 0 < time_step <= 0.01):
            raise ValueError(f"time_step must be in (0, 0.01] s, got {time_step!r}")
        for name, value in (
            ('natural_frequency', natural_frequency),
            ('damping_ratio', damping_ratio),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        self.time_step = time_step
        self.model = model
        self.joint_names = model.joint_names
        self.held_joint_names = tuple(joint.name for joint in model.other_joints)
        self._kp = natural_frequency**2
        self._kd = 2 * damping_ratio * natural_frequency
        joints = model.joints
        self.position_lower = np.array(
            [j.position_lower if j.has_range else -np.inf for j in joints]
        )
        self.position_upper = np.array(
            [j.position_upper if j.has_range else np.inf for j in joints]
        )
        self.max_velocity = _limits(joints, 'max_velocity')
        self.max_effort = _limits(joints, 'max_effort')
        path = Path(urdf_path)
        self.urdf_path = path
        if not path.is_file():
            raise ValueError(f"urdf_path {str(path)!r} is not a file")
        self._client = BulletClient(connection_mode=pybullet.DIRECT)
        try:
            self._load(path)
        except Exception:
            self._client.disconnect()
            raise

    def _load(self, path):
        client = self._client
        client.setGravity(0, 0, -GRAVITY)
        client.setTimeStep(self.time_step)
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        try:
            self._body = client.loadURDF(
                str(path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE
            )
        except pybullet.error as error:
            raise ValueError(f"urdf_path {str(path)!r} cannot be loaded: {error}") from error
        infos = [
            client.getJointInfo(self._body, j) for j in range(client.getNumJoints(self._body))
        ]
        # The inverse dynamics takes every movable joint, in PyBullet's order.
        movable = [info for info in infos if info[2] != pybullet.JOINT_FIXED]
        names = [info[1].decode() for info in movable]
        published = self.published_joint_names
        if sorted(names) != sorted(published):
            raise ValueError(
                f"urdf_path {str(path)!r} has movable joints {names}; its model has "
                f"{list(published)}"
            )
        links = [info[12].decode() for info in infos]
        if self.model.tip_link not in links:
            raise ValueError(f"urdf_path {str(path)!r} has no link named {self.model.tip_link!r}")
        self._tool = links.index(self.model.tip_link)
        self.link_tree = link_tree(client, self._body)
        self._links = list(range(len(infos)))
        self._id = client._client
        self._joints = [info[0] for info in movable]
        # Columns (among the movable joints in PyBullet's order) of the chain joints and of every
        # published joint (chain first); the controller works in PyBullet's order.
        self._chain_columns = [names.index(name) for name in self.joint_names]
        self._published_columns = [names.index(name) for name in published]
        in_order = self._chain_columns == list(range(len(names)))
        self._in_order = in_order and not self.held_joint_names
        held = zero_clipped(self.model.other_joints)
        self._hold = np.zeros(len(names))
        self._hold[self._published_columns[len(self.joint_names) :]] = held
        efforts = np.empty(len(names))
        efforts[self._published_columns] = np.concatenate(
            [self.max_effort, _limits(self.model.other_joints, 'max_effort')]
        )
        self._effort_lower, self._effort_upper = (-efforts).tolist(), efforts.tolist()
        for link in range(-1, client.getNumJoints(self._body)):
            # PyBullet damps every link by default; the inverse dynamics knows nothing of that.
            client.changeDynamics(
                self._body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0
            )
        # Torque control needs the default velocity motors switched off.
        client.setJointMotorControlArray(
            self._body, self._joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self._joints)
        )
        self._efforts = [0.0] * len(self._joints)

    @property
    def published_joint_names(self):
        """Tuple of str: every movable joint, the chain's first (the order of :meth:`measure`)."""
        return self.joint_names + self.held_joint_names

    def reset(self, positions):
        """Put the arm at rest at ``positions``, the held joints at theirs, with no torque yet.

        Parameters
        ----------
        positions : array_like, shape (dof,)
            Chain joint positions (rad or m) within the model's ranges.

        Returns
        -------
        ndarray, shape (dof,)
            The checked positions.

        Raises
        ------
        ValueError
            Wrong shape, not finite, or outside a joint's range (named ``initial_positions``).
        """
        positions = finite_array('initial_positions', positions, ndim=1)
        dof = len(self.joint_names)
        if positions.shape != (dof,):
            raise ValueError(
                f"initial_positions must have shape ({dof},), got shape {positions.shape}"
            )
        outside = (positions < self.position_lower) | (positions > self.position_upper)
        if np.any(outside):
            j = int(np.argmax(outside))
            raise ValueError(
                f"initial_positions[{j}] = {float(positions[j])!r} is outside the range of "
                f"{self.joint_names[j]} "
                f"[{self.position_lower[j]:.4f}, {self.position_upper[j]:.4f}]"
            )
        full = self._hold.copy()
        full[self._chain_columns] = positions
        for joint, position in zip(self._joints, full.tolist()):
            self._client.resetJointState(self._body, joint, position, 0.0)
        self._efforts = [0.0] * len(self._joints)
        return positions

    def close(self):
        """Disconnect the physics client (idempotent)."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    def joint_states(self):
        """The chain joints' positions (rad), velocities (rad/s) and applied torques (N m).

        The torques are those applied in the last step.
        """
        states = pybullet.getJointStates(self._body, self._joints, physicsClientId=self._id)
        columns = self._chain_columns
        return JointStates(
            np.array([states[c][0] for c in columns]),
            np.array([states[c][1] for c in columns]),
            np.array([self._efforts[c] for c in columns]),
        )

    def tool_position(self):
        """ndarray, shape (3,): the tip link's origin in the base frame (m)."""
        state = pybullet.getLinkState(
            self._body, self._tool, computeForwardKinematics=True, physicsClientId=self._id
        )
        return np.array(state[4])

    def measure(self):
        """Everything the bridge publishes of one state, as one list of floats.

        Returns
        -------
        list of float
            Positions, velocities and applied efforts of :attr:`published_joint_names` (n each),
            the tip link's origin in the base frame (3, m), then every link's frame there, in
            :attr:`link_tree`'s order: its origin (m) and orientation (quaternion x, y, z, w), 7
            each.
        """
        body, client = self._body, self._id
        states = pybullet.getJointStates(body, self._joints, physicsClientId=client)
        columns, efforts = self._published_columns, self._efforts
        row = [states[c][0] for c in columns]
        row += [states[c][1] for c in columns]
        row += [efforts[c] for c in columns]
        links = pybullet.getLinkStates(
            body, self._links, computeForwardKinematics=True, physicsClientId=client
        )
        row += links[self._tool][4]
        for link in links:
            row += link[4]
            row += link[5]
        return row

    def track(self, desired):
        """One control and physics step per commanded state.

        Parameters
        ----------
        desired : sequence of three lists
            Commanded positions, velocities and accelerations of the chain joints: lists of ``k``
            rows of dof floats each (rad, rad/s, rad/s^2), one row per step.

        Returns
        -------
        measured : list or ndarray
            The ``k`` measured position rows (rad) of the chain joints the controller saw,
            before each step.
        torques : list or ndarray
            The ``k`` torque rows (N m) the controller asked for, before the clamp to the effort
            limits.
        """
        body, joints, client = self._body, self._joints, self._id
        kp, kd = self._kp, self._kd
        lower, upper = self._effort_lower, self._effort_upper
        get_states = pybullet.getJointStates
        inverse_dynamics = pybullet.calculateInverseDynamics
        apply = pybullet.setJointMotorControlArray
        step = pybullet.stepSimulation
        measured, torques_asked = [], []
        efforts = self._efforts
        for q_d, v_d, a_d in zip(*self._every_joint(desired)):
            states = get_states(body, joints, physicsClientId=client)
            q = [s[0] for s in states]
            v = [s[1] for s in states]
            command = [
                a + kp * (qd - qi) + kd * (vd - vi)
                for a, qd, qi, vd, vi in zip(a_d, q_d, q, v_d, v)
            ]
            torques = inverse_dynamics(body, q, v, command, physicsClientId=client)
            efforts = [min(max(t, lo), hi) for t, lo, hi in zip(torques, lower, upper)]
            apply(body, joints, pybullet.TORQUE_CONTROL, forces=efforts, physicsClientId=client)
            step(physicsClientId=client)
            measured.append(q)
            torques_asked.append(torques)
        self._efforts = efforts
        if self._in_order:
            return measured, torques_asked
        columns = self._chain_columns
        return np.array(measured)[:, columns], np.array(torques_asked)[:, columns]

    def _every_joint(self, desired):
        """The chain's command rows as rows of every movable joint, held joints at rest."""
        if self._in_order:
            return desired
        rows = []
        for values, fill in zip(desired, (self._hold, 0.0, 0.0)):
            full = np.empty((len(values), len(self._joints)))
            full[:] = fill
            full[:, self._chain_columns] = values
            rows.append(full.tolist())
        return rows
