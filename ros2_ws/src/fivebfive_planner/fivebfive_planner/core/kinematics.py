"""The KUKA youBot arm: forward kinematics of the paper's Table 1 and its model numbers.

This module is the one source of the arm's model numbers. Everything that needs a youBot number --
the planner's default limits, the youBot URDF (generated from this module) and the
tests -- reads it from here.

Conventions
-----------
Joint angles are **DH angles** of the paper's Table 1 (standard Denavit-Hartenberg,
``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``), in radians; lengths in metres. Frame 0 is the
arm's base with z up; the tool frame is DH frame 5, ``d5`` beyond the wrist.

The DH zero ``q = 0`` is the arm stretched out horizontally along the base's x axis (links 2 and 3
horizontal) with the last link hanging straight down. The upright "candle" pose (every link
vertical, tool straight above the shoulder) is ``CANDLE_POSITIONS = (0, pi/2, 0, pi/2, 0)``: link 2
points along ``x1`` rotated by ``theta2`` about ``z1 = -y0``, so ``theta2 = pi/2`` raises it to
vertical; link 3 continues it for ``theta3 = 0``; the last link points along ``z4``, at angle
``theta2 + theta3 + theta4 - pi/2`` above the horizontal, vertical for ``theta4 = pi/2``.

Joint ranges
------------
KUKA's data sheet gives the ranges about the candle pose: A1 +-169 deg, A2 +90/-65 deg,
A3 +146/-151 deg, A4 +-102.5 deg, A5 +-167.5 deg. The ROS description ``youbot_description`` uses
the same sense for every joint, shifted so its (hardware) zero is one end stop:
``q_ros = ROS_CANDLE_POSITIONS + a_datasheet``. Its axes are ``-z`` for joints 1 and 5 and, for
joints 2-4, the (parallel) axis about which a positive angle tilts the arm towards the shoulder's
offset side (the side of ``a1``). Both senses are opposite to the DH axes here (``z0`` up, ``z4``
towards the tool, and ``z1 = z2 = z3`` about which a positive angle lifts the arm from the offset
side), so every joint has ``DATASHEET_SIGNS = -1`` and::

    q_dh = CANDLE_POSITIONS + DATASHEET_SIGNS * a_datasheet
         = CANDLE_POSITIONS + DATASHEET_SIGNS * (q_ros - ROS_CANDLE_POSITIONS)

which gives the DH ranges theta1 in [-169, 169] deg, theta2 in [0, 155], theta3 in [-146, 151],
theta4 in [-12.5, 192.5], theta5 in [-167.5, 167.5]. Check: A2 = +90 deg (arm bent 90 deg towards
the offset side) is theta2 = 0, the horizontal DH zero; the ROS description's zero (the folded rest
pose at the end stops, link 2 leaning 65 deg away from the offset side) is
theta = (169, 155, -146, 192.5, 167.5) deg. For the symmetric joints 1, 4 and 5 the sign changes no
range, only the direction of motion.

Mass properties
---------------
Masses and principal moments are KUKA's data sheet values. Centres of mass are published in the ROS
description's link frames, which are not the DH frames; each is placed on its DH link at the
published distance from the joint that moves it, dropping the lateral offsets (<= 31 mm, mostly
along the joint axes, where they do not change the gravity torques of the pitch joints):

* link 1 (base column, joint 1 -> joint 2): 14.89 mm out towards the shoulder, 16.87 mm below it
  (the description's link-1 frame is 19 mm below the shoulder and the CoM 2.13 mm above that
  frame);
* link 2: 85.97 mm from joint 2 along the 155 mm upper arm;
* link 3: 71.07 mm from joint 3 along the 135 mm forearm;
* link 4: 50.19 mm from joint 4 along the wrist axis ``z4``;
* link 5: 130 mm (the description's joint-5 flange, ``arm_joint_5`` origin) - 16.83 mm = 113.17 mm
  from joint 4 along ``z4``.

``LINK_COMS[i]`` is the CoM of link i+1 in **DH frame i+1** (the frame at the link's distal end,
rigidly attached to link i+1). The data sheet does not say which principal axis is which in DH
terms; the rule used is that the smallest principal moment is about the link's long axis (``y1``
vertical for link 1, ``x2``/``x3`` for links 2 and 3, ``z4``/``z5`` for links 4 and 5 -- slender
aluminium links), and the two others go, in published order, to the remaining DH axes in x, y, z
order. ``LINK_INERTIAS[i]`` holds the resulting diagonal (Ixx, Iyy, Izz) about the CoM in DH frame
i+1. For links 4 and 5 this is the published order itself.

Acceleration and jerk limits
----------------------------
None are published. The defaults are the largest round values for which the data-sheet efforts
cover the worst case found by PyBullet's inverse dynamics of the generated URDF: any pose in the
ranges (the arm stretched horizontally is the worst), every joint at its velocity and acceleration
limit at once, in any combination of signs. Joint 2 carries the load: gravity alone takes 8.2 of
its 9.5 N m with the arm stretched, and its inertia row there is (0.26, 0.13, 0.05) kg m^2 for
joints 2, 3, 4, so accelerations (4, 1, 2, 3, 4) rad/s^2 use at most 95 % of joint 2's effort (67 %
of joints 3 and 4, 20 % of joint 1). The jerk limits let each joint reach its acceleration limit in
0.2 s. ``tests/bridge/test_urdf_model.py`` keeps this margin. They are defaults only: planners
take limits as parameters, and a folded arm can take far more.

References
----------
The paper's Table 1 (in ``shared/seed``); KUKA youBot data sheet; ``youbot_description``
(``urdf/youbot_arm/arm.urdf.xacro``, ``limits.urdf.xacro``).
"""

from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

from .limits import Limits
from .validation import finite_array

DOF = 5
JOINT_NAMES = tuple(f'arm_joint_{i}' for i in range(1, DOF + 1))

# The paper's Table 1 (standard DH), metres and radians.
DH_D = np.array([0.075, 0.0, 0.0, 0.0, 0.218])
DH_A = np.array([0.033, 0.155, 0.135, 0.0, 0.0])
DH_ALPHA = np.radians([90.0, 0.0, 0.0, 90.0, 0.0])

CANDLE_POSITIONS = np.array([0.0, np.pi / 2, 0.0, np.pi / 2, 0.0])
ROS_CANDLE_POSITIONS = np.radians([169.0, 65.0, -146.0, 102.5, 167.5])
DATASHEET_SIGNS = np.array([-1.0, -1.0, -1.0, -1.0, -1.0])
DATASHEET_LOWER = np.radians([-169.0, -65.0, -151.0, -102.5, -167.5])
DATASHEET_UPPER = np.radians([169.0, 90.0, 146.0, 102.5, 167.5])
# The youBot driver's soft limits, in the ROS description's angles (rad).
ROS_DRIVER_SOFT_LOWER = np.array([0.0101, 0.0101, -5.0265, 0.0221, 0.1106])
ROS_DRIVER_SOFT_UPPER = np.array([5.8401, 2.6180, -0.0157, 3.4292, 5.6416])


class ForwardKinematics(NamedTuple):
    """Tool poses: ``positions`` (..., 3) in metres and ``rotations`` (..., 3, 3), base frame."""

    positions: np.ndarray
    rotations: np.ndarray


def _joint_positions(name, q):
    """``q`` as a float array of shape (5,) or (m, 5), finite."""
    q = finite_array(name, q)
    if q.ndim not in (1, 2) or q.shape[-1] != DOF:
        raise ValueError(f"{name} must have shape ({DOF},) or (m, {DOF}), got shape {q.shape}")
    return q


def _dh_transforms(q):
    """The five DH matrices ``A_i(q_i)``: q shape (m, 5) -> shape (m, 5, 4, 4)."""
    ct, st = np.cos(q), np.sin(q)
    ca, sa = np.cos(DH_ALPHA), np.sin(DH_ALPHA)
    transforms = np.zeros(q.shape + (4, 4))
    transforms[..., 0, 0] = ct
    transforms[..., 0, 1] = -st * ca
    transforms[..., 0, 2] = st * sa
    transforms[..., 0, 3] = DH_A * ct
    transforms[..., 1, 0] = st
    transforms[..., 1, 1] = ct * ca
    transforms[..., 1, 2] = -ct * sa
    transforms[..., 1, 3] = DH_A * st
    transforms[..., 2, 1] = sa
    transforms[..., 2, 2] = ca
    transforms[..., 2, 3] = DH_D
    transforms[..., 3, 3] = 1.0
    return transforms


def youbot_link_frames(q):
    """Poses of the DH frames 1..5 in the base frame.

    Parameters
    ----------
    q : array_like, shape (5,) or (m, 5)
        DH joint angles, rad.

    Returns
    -------
    ndarray, shape (5, 4, 4) or (m, 5, 4, 4)
        ``frames[..., i, :, :] = A_1 A_2 ... A_{i+1}``, homogeneous transforms (metres).

    Raises
    ------
    ValueError
        If ``q`` has the wrong shape or is not finite.
    """
    q = _joint_positions('q', q)
    transforms = _dh_transforms(np.atleast_2d(q))
    frames = np.empty_like(transforms)
    frames[:, 0] = transforms[:, 0]
    for i in range(1, DOF):
        frames[:, i] = frames[:, i - 1] @ transforms[:, i]
    return frames[0] if q.ndim == 1 else frames


def youbot_forward_kinematics(q):
    """Tool pose of the youBot arm for DH joint angles ``q`` (the paper's Table 1).

    Parameters
    ----------
    q : array_like, shape (5,) or (m, 5)
        DH joint angles, rad (zero = arm stretched horizontally, see the module notes).

    Returns
    -------
    ForwardKinematics
        ``positions`` shape (3,) or (m, 3), metres; ``rotations`` shape (3, 3) or (m, 3, 3): the
        tool frame (DH frame 5) in the base frame.

    Raises
    ------
    ValueError
        If ``q`` has the wrong shape or is not finite.

    Notes
    -----
    ``T = A_1 ... A_5`` with ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``;
    d = (75, 0, 0, 0, 218) mm, a = (33, 155, 135, 0, 0) mm, alpha = (90, 0, 0, 90, 0) deg.
    """
    tool = youbot_link_frames(q)[..., DOF - 1, :, :]
    return ForwardKinematics(tool[..., :3, 3].copy(), tool[..., :3, :3].copy())


def datasheet_to_dh(angles):
    """DH angles from KUKA data-sheet angles (about the candle pose, the data sheet's sense).

    Parameters
    ----------
    angles : array_like, shape (5,) or (m, 5)
        Data-sheet joint angles A1..A5, rad.

    Returns
    -------
    ndarray, same shape
        ``CANDLE_POSITIONS + DATASHEET_SIGNS * angles``, rad.
    """
    return CANDLE_POSITIONS + DATASHEET_SIGNS * _joint_positions('angles', angles)


def ros_description_to_dh(positions):
    """DH angles from joint positions of the ROS description / youBot driver.

    Those joint positions are zero at the end stops.

    Parameters
    ----------
    positions : array_like, shape (5,) or (m, 5)
        ``youbot_description`` joint positions, rad.

    Returns
    -------
    ndarray, same shape
        DH joint angles, rad.
    """
    positions = _joint_positions('positions', positions)
    return CANDLE_POSITIONS + DATASHEET_SIGNS * (positions - ROS_CANDLE_POSITIONS)


def dh_to_ros_description(q):
    """Joint positions of the ROS description / youBot driver for DH angles ``q`` (inverse map).

    Parameters
    ----------
    q : array_like, shape (5,) or (m, 5)
        DH joint angles, rad.

    Returns
    -------
    ndarray, same shape
        ``youbot_description`` joint positions, rad.
    """
    q = _joint_positions('q', q)
    return ROS_CANDLE_POSITIONS + DATASHEET_SIGNS * (q - CANDLE_POSITIONS)


def _interval_to_dh(lower, upper):
    """Map a data-sheet interval to DH angles, keeping lower <= upper when the sign flips it."""
    ends = np.stack([datasheet_to_dh(lower), datasheet_to_dh(upper)])
    return ends.min(axis=0), ends.max(axis=0)


def _frozen(values):
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class YoubotModel:
    """The youBot arm's model numbers, per joint in the order of ``joint_names``.

    Arrays are read-only.

    Attributes
    ----------
    joint_names : tuple of str
    dh_d, dh_a, dh_alpha : ndarray, shape (5,)
        DH table, m, m, rad.
    candle_positions : ndarray, shape (5,)
        DH angles of the upright pose, rad.
    position_lower, position_upper : ndarray, shape (5,)
        Joint ranges in DH angles (data sheet mapped, see the module notes), rad.
    max_velocity : ndarray, shape (5,)
        Data sheet, rad/s.
    max_acceleration : ndarray, shape (5,)
        Chosen default (none published), rad/s^2.
    max_jerk : ndarray, shape (5,)
        Chosen default (none published), rad/s^3.
    max_effort : ndarray, shape (5,)
        Data sheet, N m (at the joint).
    gear_ratio : ndarray, shape (5,)
        Data sheet, motor turns per joint turn.
    base_mass : float
        Fixed base plate, kg.
    link_masses : ndarray, shape (5,)
        Links 1..5, kg.
    link_coms : ndarray, shape (5, 3)
        CoM of link i+1 in DH frame i+1, m.
    link_inertias : ndarray, shape (5, 3)
        Principal moments (Ixx, Iyy, Izz) of link i+1 about its CoM, axes of DH frame i+1, kg m^2.
    """

    joint_names: tuple = JOINT_NAMES
    dh_d: np.ndarray = field(default_factory=lambda: _frozen(DH_D))
    dh_a: np.ndarray = field(default_factory=lambda: _frozen(DH_A))
    dh_alpha: np.ndarray = field(default_factory=lambda: _frozen(DH_ALPHA))
    candle_positions: np.ndarray = field(default_factory=lambda: _frozen(CANDLE_POSITIONS))
    position_lower: np.ndarray = field(
        default_factory=lambda: _frozen(_interval_to_dh(DATASHEET_LOWER, DATASHEET_UPPER)[0])
    )
    position_upper: np.ndarray = field(
        default_factory=lambda: _frozen(_interval_to_dh(DATASHEET_LOWER, DATASHEET_UPPER)[1])
    )
    max_velocity: np.ndarray = field(default_factory=lambda: _frozen([np.pi / 2] * DOF))
    max_acceleration: np.ndarray = field(
        default_factory=lambda: _frozen([4.0, 1.0, 2.0, 3.0, 4.0])
    )
    # Full acceleration reached in 0.2 s.
    max_jerk: np.ndarray = field(default_factory=lambda: _frozen([20.0, 5.0, 10.0, 15.0, 20.0]))
    max_effort: np.ndarray = field(default_factory=lambda: _frozen([9.5, 9.5, 6.0, 2.0, 1.0]))
    gear_ratio: np.ndarray = field(
        default_factory=lambda: _frozen([156.0, 156.0, 100.0, 71.0, 71.0])
    )
    base_mass: float = 0.961
    link_masses: np.ndarray = field(
        default_factory=lambda: _frozen([1.390, 1.318, 0.821, 0.769, 0.687])
    )
    # Frame 1 sits at the shoulder (x1 radial, y1 up, z1 = -y0); frames 2 and 3 at the distal joint
    # with x along the link; frames 4 and 5 on the wrist axis z4 = z5, frame 4 at joint 4, frame 5
    # at the tool.
    link_coms: np.ndarray = field(
        default_factory=lambda: _frozen(
            [
                [0.01489 - 0.033, -0.01687, 0.0],
                [0.08597 - 0.155, 0.0, 0.0],
                [0.07107 - 0.135, 0.0, 0.0],
                [0.0, 0.0, 0.05019],
                [0.0, 0.0, 0.130 - 0.01683 - 0.218],
            ]
        )
    )
    link_inertias: np.ndarray = field(
        default_factory=lambda: _frozen(
            [
                [0.0060091, 0.0029525, 0.0058821],
                [0.0005843, 0.0031145, 0.0031631],
                [0.00041967, 0.00172767, 0.0018468],
                [0.0006764, 0.0010573, 0.0006610],
                [0.0001934, 0.0001602, 0.0000689],
            ]
        )
    )

    @property
    def limits(self):
        """Limits: every limit of the arm in one object, ranges included (the node's defaults)."""
        return Limits(
            self.max_velocity,
            self.max_acceleration,
            self.max_jerk,
            self.position_lower,
            self.position_upper,
        )

    def __post_init__(self):
        for item in fields(self):
            value = getattr(self, item.name)
            if isinstance(value, np.ndarray) and value.flags.writeable:
                object.__setattr__(self, item.name, _frozen(value))


YOUBOT = YoubotModel()
