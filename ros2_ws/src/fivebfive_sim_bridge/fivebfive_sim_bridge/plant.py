"""A fixed-base arm in headless PyBullet under computed-torque control (no ROS, no trajectories).

:class:`ArmPlant` owns one PyBullet physics server (DIRECT mode, its own client id, so several can
run in one process), loads a URDF with a fixed base, gravity on and a fixed time step, and tracks a
commanded state at every step. The joints it drives (the URDF's movable joints, named in its
order) and the link whose position it reports are the ones it is given; their position, velocity
and effort limits are read from the URDF.

Controller
----------
Computed torque (inverse dynamics with PD in the acceleration)::

    a_cmd = a_d + kp (q_d - q) + kd (v_d - v),   kp = wn^2,  kd = 2 zeta wn
    tau   = clip(ID(q, v, a_cmd), -max_effort, max_effort)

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
from fivebfive_planner.core import finite_array
from fivebfive_planner.robot.files import youbot_urdf_path
from pybullet_utils.bullet_client import BulletClient

GRAVITY = 9.81
DEFAULT_TIME_STEP = 1e-3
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

    In rad, rad/s, and the applied (clamped) torque in N m.
    """

    positions: np.ndarray
    velocities: np.ndarray
    efforts: np.ndarray


class ArmPlant:
    """One simulated fixed-base arm: PyBullet DIRECT, gravity, fixed step, computed-torque control.

    Parameters
    ----------
    urdf_path : str or Path
        The arm's URDF.
    joint_names : sequence of str, length dof
        The joints to drive: the URDF's movable joints, in its order.
    tool_link : str
        The link whose origin :meth:`tool_position` reports.
    time_step : float
        Physics and control step (s), in (0, 0.01].
    natural_frequency : float
        Closed-loop ``wn`` (rad/s) of the computed-torque controller.
    damping_ratio : float
        Closed-loop ``zeta``.

    Raises
    ------
    ValueError
        A bad time step or gain; a URDF that is not a file, cannot be loaded, lacks a joint or
        the tool link, or has other movable joints or another order than ``joint_names``.

    Notes
    -----
    The arm starts where the URDF puts it until :meth:`reset`. Call :meth:`close` when done; each
    instance has its own physics client. Not thread-safe.
    """

    def __init__(
        self,
        urdf_path,
        joint_names,
        tool_link,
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
        self.joint_names = tuple(joint_names)
        self._kp = natural_frequency**2
        self._kd = 2 * damping_ratio * natural_frequency
        path = Path(urdf_path)
        self.urdf_path = path
        if not path.is_file():
            raise ValueError(f"urdf_path {str(path)!r} is not a file")
        self._client = BulletClient(connection_mode=pybullet.DIRECT)
        try:
            self._load(path, tool_link)
        except Exception:
            self._client.disconnect()
            raise
        self._efforts = [0.0] * len(self.joint_names)

    def _load(self, path, tool_link):
        client = self._client
        client.setGravity(0, 0, -GRAVITY)
        client.setTimeStep(self.time_step)
        try:
            self._body = client.loadURDF(
                str(path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE
            )
        except pybullet.error as error:
            raise ValueError(f"urdf_path {str(path)!r} cannot be loaded: {error}") from error
        infos = [
            client.getJointInfo(self._body, j) for j in range(client.getNumJoints(self._body))
        ]
        by_name = {info[1].decode(): info for info in infos}
        missing = [name for name in self.joint_names if name not in by_name]
        if missing:
            raise ValueError(f"urdf_path {str(path)!r} lacks joints {missing}")
        tools = [info[0] for info in infos if info[12].decode() == tool_link]
        if not tools:
            raise ValueError(f"urdf_path {str(path)!r} has no link named {tool_link!r}")
        # The inverse dynamics takes every movable joint, in the URDF's order.
        movable = [info[1].decode() for info in infos if info[2] != pybullet.JOINT_FIXED]
        if list(self.joint_names) != movable:
            raise ValueError(
                f"joint_names {list(self.joint_names)} must be the movable joints of urdf_path "
                f"{str(path)!r} in its order, {movable}"
            )
        self._tool = tools[0]
        self._id = client._client
        self._joints = [by_name[name][0] for name in self.joint_names]
        joint_infos = [by_name[name] for name in self.joint_names]
        self.position_lower = np.array([info[8] for info in joint_infos])
        self.position_upper = np.array([info[9] for info in joint_infos])
        self.max_effort = np.array([info[10] for info in joint_infos])
        self.max_velocity = np.array([info[11] for info in joint_infos])
        self._effort_lower, self._effort_upper = (
            (-self.max_effort).tolist(),
            self.max_effort.tolist(),
        )
        for link in range(-1, client.getNumJoints(self._body)):
            # PyBullet damps every link by default; the inverse dynamics knows nothing of that.
            client.changeDynamics(
                self._body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0
            )
        # Torque control needs the default velocity motors switched off.
        client.setJointMotorControlArray(
            self._body, self._joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self._joints)
        )

    def reset(self, positions):
        """Put the arm at rest at ``positions``, with no torque applied yet.

        Parameters
        ----------
        positions : array_like, shape (dof,)
            Joint angles (rad) within the URDF's ranges.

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
                f"initial_positions[{j}] = {float(positions[j])!r} rad is outside the range of "
                f"{self.joint_names[j]} "
                f"[{self.position_lower[j]:.4f}, {self.position_upper[j]:.4f}]"
            )
        for joint, angle in zip(self._joints, positions):
            self._client.resetJointState(self._body, joint, float(angle), 0.0)
        self._efforts = [0.0] * dof
        return positions

    def close(self):
        """Disconnect the physics client (idempotent)."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    def joint_states(self):
        """Measured positions (rad), velocities (rad/s) and applied torques (N m).

        The torques are those applied in the last step.
        """
        states = pybullet.getJointStates(self._body, self._joints, physicsClientId=self._id)
        return JointStates(
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            np.array(self._efforts),
        )

    def tool_position(self):
        """ndarray, shape (3,): the tool link's origin in the base frame (m)."""
        state = pybullet.getLinkState(
            self._body, self._tool, computeForwardKinematics=True, physicsClientId=self._id
        )
        return np.array(state[4])

    def track(self, desired):
        """One control and physics step per commanded state.

        Parameters
        ----------
        desired : sequence of three lists
            Commanded positions, velocities and accelerations: lists of ``k`` rows of dof floats
            each (rad, rad/s, rad/s^2), one row per step.

        Returns
        -------
        measured : list
            The ``k`` measured position rows (rad) the controller saw, before each step.
        torques : list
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
        for q_d, v_d, a_d in zip(*desired):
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
        return measured, torques_asked
