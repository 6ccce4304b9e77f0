# `make demo DEMO_ARGS='--robot panda'`: a pick-and-place motion of the Franka Emika Panda
# (pybullet_data's franka_panda/panda.urdf, tip link panda_hand).
#
# Angles are the URDF's joint angles (rad), inside its ranges. The comment after each waypoint
# gives the hand's origin (x, y, z) in mm in panda_link0; the hand points straight down at the
# pick and place points. The times keep every method within the limits of
# fivebfive_planner/config/robots/panda/joint_limits.yaml (MoveIt's).
#
# Format: fivebfive_planner/client/waypoints_yaml.py (and docs/demo.md).
name: Panda pick-and-place
units: rad
joint_names: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6,
  panda_joint7]
waypoints:
  - {name: home,        time: 0.0,  positions: [0.0,   -0.785, 0.0,    -2.356, 0.0,    1.571, 0.785]}   # (307, 0, 590)
  - {name: above pick,  time: 3.0,  positions: [-0.143, 0.181, -0.533, -2.088, 0.117,  2.240, 0.043]}   # (450, -350, 350)
  - {name: pick,        time: 5.0,  positions: [-0.235, 0.469, -0.415, -2.137, 0.331,  2.545, -0.102]}  # (450, -350, 200)
  - {name: lift,        time: 7.0,  positions: [-0.153, 0.110, -0.522, -2.030, 0.065,  2.125, 0.079]}   # (450, -350, 400)
  - {name: above place, time: 10.0, positions: [0.580,  0.157,  0.083, -2.089, -0.017, 2.245, 1.458]}   # (450, 350, 350)
  - {name: place,       time: 12.0, positions: [0.590,  0.385,  0.070, -2.149, -0.046, 2.533, 1.478]}   # (450, 350, 220)
