# KUKA youBot arm: the limits of fivebfive_planner.core.kinematics.YOUBOT over urdf/youbot_arm.urdf
# (the URDF generated from the paper's Table 1; joint angles are DH angles, zero = arm stretched).
# Ranges: the data sheet's, mapped into the DH zero, at full precision (the URDF prints 10 digits).
# Velocity: the data sheet's 90 deg/s. Acceleration and jerk: none is published; these are the
# largest round values the data-sheet efforts cover at the worst pose (the kinematics module
# derives them), and the jerk reaches each acceleration limit in 0.2 s.
joint_limits:
  arm_joint_1:
    has_position_limits: true
    min_position: -2.949606435870417
    max_position: 2.949606435870417
    has_velocity_limits: true
    max_velocity: 1.5707963267948966
    has_acceleration_limits: true
    max_acceleration: 4.0
    has_jerk_limits: true
    max_jerk: 20.0
  arm_joint_2:
    has_position_limits: true
    min_position: 0.0
    max_position: 2.705260340591211
    has_velocity_limits: true
    max_velocity: 1.5707963267948966
    has_acceleration_limits: true
    max_acceleration: 1.0
    has_jerk_limits: true
    max_jerk: 5.0
  arm_joint_3:
    has_position_limits: true
    min_position: -2.548180707911721
    max_position: 2.6354471705114375
    has_velocity_limits: true
    max_velocity: 1.5707963267948966
    has_acceleration_limits: true
    max_acceleration: 2.0
    has_jerk_limits: true
    max_jerk: 10.0
  arm_joint_4:
    has_position_limits: true
    min_position: -0.21816615649929116
    max_position: 3.359758810089084
    has_velocity_limits: true
    max_velocity: 1.5707963267948966
    has_acceleration_limits: true
    max_acceleration: 3.0
    has_jerk_limits: true
    max_jerk: 15.0
  arm_joint_5:
    has_position_limits: true
    min_position: -2.923426497090502
    max_position: 2.923426497090502
    has_velocity_limits: true
    max_velocity: 1.5707963267948966
    has_acceleration_limits: true
    max_acceleration: 4.0
    has_jerk_limits: true
    max_jerk: 20.0
