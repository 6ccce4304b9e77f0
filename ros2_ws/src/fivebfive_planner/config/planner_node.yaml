# fivebfive_planner planner_node: every parameter at its default, with its meaning.
# Generated from fivebfive_planner.node.settings.PLANNER_PARAMETERS
# by `make reference` (scripts/generate_reference.py): do not edit. Copy it, keep what you
# change, and pass the copy:
#   ros2 run fivebfive_planner planner_node --ros-args --params-file my.yaml
# The key matches a node named fivebfive_planner in any namespace; a renamed node
# (-r __node:=NAME) needs NAME there instead.
/**/fivebfive_planner:
  ros__parameters:
    # The arm's URDF (XML). Empty: the arm comes from the robot_description topic when tip_link or joint_limits_file is given, else the youBot until one arrives there. [string; read-only]
    robot_description: ''
    # The last link of the planned chain. Empty: the chain's end, where the movable joints form one path (a URDF that branches needs it; the error lists the candidates). [string; read-only]
    tip_link: ''
    # Path of a MoveIt joint_limits.yaml laid over the URDF's limits (acceleration and jerk limits come from it). Empty: the URDF's limits only. [string; read-only]
    joint_limits_file: ''
    # Planner: 5b5 (quintic-NURBS-quintic), 353, bspline (natural cubic B-spline) or minjerk. [string; one of 5b5, 353, bspline, minjerk (353 may be given as an integer)]
    method: '5b5'
    # Time between points of planned_trajectory (s); the last point is exactly at the end. [double; 0.0001 … 1]
    sample_period: 0.01
    # Degree of the 5-B-5 NURBS middle segment: 5 (the paper's quintic NURBS) or 3. [integer; 3 … 5, step 2]
    nurbs_degree: 5
    # 5-B-5 only: 'jerk' tunes the NURBS weights for the least integrated squared jerk. [string; one of none, jerk]
    optimize: 'none'
    # Joints of the arm, in the order of planned_trajectory and of the per-joint parameters; waypoints must name exactly these (in any order). At the default (the youBot's): the robot model's chain joints; given, it must be those. [string[]; read-only]
    joint_names: ['arm_joint_1', 'arm_joint_2', 'arm_joint_3', 'arm_joint_4', 'arm_joint_5']
    # Velocity limit per joint (rad/s), > 0; all .inf for none. One value per joint, in joint_names order. At the default (the youBot's values): the robot model's. [double[]]
    max_velocity: [1.5707963267948966, 1.5707963267948966, 1.5707963267948966, 1.5707963267948966, 1.5707963267948966]
    # Acceleration limit per joint (rad/s^2), > 0; all .inf for none. One value per joint, in joint_names order. At the default (the youBot's values): the robot model's. [double[]]
    max_acceleration: [4.0, 1.0, 2.0, 3.0, 4.0]
    # Jerk limit per joint (rad/s^3), > 0; all .inf for none. One value per joint, in joint_names order. At the default (the youBot's values): the robot model's. [double[]]
    max_jerk: [20.0, 5.0, 10.0, 15.0, 20.0]
    # Lowest position per joint (rad); waypoints and planned samples must stay above. One value per joint, in joint_names order. At the default (the youBot's values): the robot model's. [double[]]
    position_lower: [-2.949606435870417, 0.0, -2.548180707911721, -0.21816615649929116, -2.923426497090502]
    # Highest position per joint (rad); waypoints and planned samples must stay below. One value per joint, in joint_names order. At the default (the youBot's values): the robot model's. [double[]]
    position_upper: [2.949606435870417, 2.705260340591211, 2.6354471705114375, 3.359758810089084, 2.923426497090502]
    # When given times are too fast for the limits: 'scale' slows the whole plan uniformly, 'reject' refuses the request. [string; one of scale, reject]
    limit_policy: 'scale'
    # Requests with more points are rejected. [integer; 1 … 1000000]
    max_waypoints: 10000
    # Plans that need more points than this are rejected (bounds one reply's memory). [integer; 2 … 100000000]
    max_samples: 100000
    # When no follower publishes commanded_trajectory: a joint_states message younger than this (s, by receipt on the node's clock) is the arm's current position; 0 never starts from joint_states. [double; 0 … 3600]
    joint_state_timeout: 0.5
    # Least time (s) from a request to the start of its plan when the plan has a header.stamp (it takes over the moving arm then, or the request's stamp was sooner): time to plan and deliver. A plan not ready in time is made again with a longer lead. [double; 0.01 … 60]
    takeover_lead: 0.4
    # Period (s) of the node's readiness status on /diagnostics ('<node>: readiness'): a client that hears none for 2.5 periods knows the planner is gone. [double; 0.05 … 60; read-only]
    heartbeat_period: 1.0
    # 'cdr' publishes planned_trajectory as serialized bytes encoded with numpy (fast); 'message' builds a JointTrajectory object (slow for long plans, same content). [string; one of cdr, message]
    publish_mode: 'cdr'
