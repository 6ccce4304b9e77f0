# KUKA LBR iiwa (pybullet_data's kuka_iiwa/model.urdf). Ranges and velocities stay the URDF's
# (its velocity is 10 rad/s for every joint, above the real arm's 75-135 deg/s).
# Acceleration: 10 rad/s^2 per joint, the value the LBR-Stack's iiwa14_moveit_config publishes
# (lbr-stack/lbr_fri_ros2_stack, lbr_moveit_config/iiwa14_moveit_config/config/joint_limits.yaml).
# Jerk: no published joint jerk limit was found (KUKA's data sheet and the MoveIt configs give
# none), so this file applies the rule of the youBot's defaults: each joint reaches its
# acceleration limit in 0.2 s, 10 / 0.2 = 50 rad/s^3.
joint_limits:
  lbr_iiwa_joint_1:
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: true
    max_jerk: 50.0
  lbr_iiwa_joint_2:
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: true
    max_jerk: 50.0
  lbr_iiwa_joint_3:
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: true
    max_jerk: 50.0
  lbr_iiwa_joint_4:
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: true
    max_jerk: 50.0
  lbr_iiwa_joint_5:
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: true
    max_jerk: 50.0
  lbr_iiwa_joint_6:
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: true
    max_jerk: 50.0
  lbr_iiwa_joint_7:
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: true
    max_jerk: 50.0
