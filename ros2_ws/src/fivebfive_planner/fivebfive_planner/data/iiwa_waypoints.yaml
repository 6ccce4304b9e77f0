# `make demo DEMO_ARGS='--robot iiwa'`: a pick-and-place motion of the KUKA LBR iiwa
# (pybullet_data's kuka_iiwa/model.urdf, tip link lbr_iiwa_link_7).
#
# Angles are the URDF's joint angles (rad), inside its ranges. The comment after each waypoint
# gives the flange's origin (x, y, z) in mm in lbr_iiwa_link_0; the flange points straight down
# at the pick and place points. The times keep every method within the limits of
# fivebfive_planner/config/robots/iiwa/joint_limits.yaml.
#
# Format: fivebfive_planner/client/waypoints_yaml.py (and docs/demo.md).
name: iiwa pick-and-place
units: rad
joint_names: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4,
  lbr_iiwa_joint_5, lbr_iiwa_joint_6, lbr_iiwa_joint_7]
waypoints:
  - {name: home,        time: 0.0,  positions: [0.0,    0.500, 0.0,   -1.400, 0.0,    1.200, 0.0]}     # (583, 0, 518)
  - {name: above pick,  time: 3.0,  positions: [-0.907, 0.854, 0.609, -1.259, -0.487, 1.173, -0.276]}  # (550, -350, 400)
  - {name: pick,        time: 5.0,  positions: [-0.869, 1.053, 0.528, -1.301, -0.574, 0.937, -0.223]}  # (550, -350, 250)
  - {name: lift,        time: 7.0,  positions: [-0.912, 0.803, 0.629, -1.212, -0.460, 1.265, -0.296]}  # (550, -350, 450)
  - {name: above place, time: 10.0, positions: [0.210,  0.864, 0.642, -1.259, -0.514, 1.181, 0.874]}   # (550, 350, 400)
  - {name: place,       time: 12.0, positions: [0.242,  1.032, 0.569, -1.304, -0.593, 0.974, 0.922]}   # (550, 350, 270)
