# The default taught waypoints of `make demo`: a pick-and-place motion of the KUKA youBot arm.
#
# Angles are DH angles (rad) of fivebfive_planner/core/kinematics.py: zero is the arm stretched
# horizontally along the base's x axis; the upright "candle" pose is (0, pi/2, 0, pi/2, 0). The comment
# after each waypoint gives the tool position (x, y, z) in mm in the arm's base frame (the paper's
# Table 1 forward kinematics). The gripper is tilted 0.6-0.7 rad from vertical at the pick and place
# points, and the wrist (joint 5) turns to the part's orientation.
#
# The times are the same for every method; they are slow enough that each method of the demo stays
# within the youBot's default velocity, acceleration and jerk limits at these times (3-5-3, the
# fastest to break them, sets the pace), so no planner has to stretch them.
#
# Format: fivebfive_planner/client/waypoints_yaml.py (and README, "Demo").
name: youBot pick-and-place
units: rad
joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]
waypoints:
  - {name: home,        time: 0.0,  positions: [0.0,  1.906, -1.110, 0.205,  0.0]}  # (260, 0, 200)
  - {name: above pick,  time: 2.7,  positions: [-0.9, 1.448, -1.060, 0.212,  0.4]}  # (187, -235, 100)
  - {name: pick,        time: 5.1,  positions: [-0.9, 1.492, -1.713, 0.821,  0.4]}  # (186, -235, 20)
  - {name: lift,        time: 7.5,  positions: [-0.9, 1.600, -0.994, 0.095,  0.4]}  # (174, -219, 140)
  - {name: transit,     time: 10.1, positions: [0.1,  2.046, -1.142, 0.197,  0.0]}  # (239, 24, 220)
  - {name: above place, time: 13.0, positions: [1.1,  1.448, -1.060, 0.212, -0.5]}  # (136, 267, 100)
  - {name: place,       time: 15.3, positions: [1.1,  1.504, -1.651, 0.747, -0.5]}  # (136, 267, 30)
  - {name: retreat,     time: 17.7, positions: [1.1,  1.600, -0.994, 0.095, -0.5]}  # (127, 250, 140)
  - {name: home,        time: 20.0, positions: [0.0,  1.906, -1.110, 0.205,  0.0]}  # (260, 0, 200)
