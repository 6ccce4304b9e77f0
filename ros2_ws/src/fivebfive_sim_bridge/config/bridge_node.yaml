# fivebfive_sim_bridge bridge_node: every parameter at its default, with its meaning.
# Generated from fivebfive_sim_bridge.bridge_settings.BRIDGE_PARAMETERS
# by `make reference` (scripts/generate_reference.py): do not edit. Copy it, keep what you
# change, and pass the copy:
#   ros2 run fivebfive_sim_bridge bridge_node --ros-args --params-file my.yaml
# The key matches a node named fivebfive_sim_bridge in any namespace; a renamed node
# (-r __node:=NAME) needs NAME there instead.
/**/fivebfive_sim_bridge:
  ros__parameters:
    # The arm's URDF file; empty for robot_description, or with both empty the youBot's (fivebfive_planner's urdf/youbot_arm.urdf). [string; read-only]
    urdf_path: ''
    # The arm's URDF (XML) instead of urdf_path (not both); published on robot_description. [string; read-only]
    robot_description: ''
    # The chain's last link (tool_position is its origin). Empty: the chain's end, where the movable joints form one path; otherwise required. [string; read-only]
    tip_link: ''
    # Path of a MoveIt joint_limits.yaml laid over the URDF's limits (acceleration limits are checked only with it). Empty: the URDF's limits (the youBot: its shipped file). [string; read-only]
    joint_limits_file: ''
    # Physics and control step (s). [double; 0.0001 … 0.01; read-only]
    time_step: 0.001
    # Simulated seconds per wall-clock second; 0 runs as fast as possible. [double; 0 … 100]
    real_time_factor: 1.0
    # joint_states, tool_position (and /clock) per simulated second (Hz); at most 1 / time_step. [double; 1 … 1000; read-only]
    state_rate: 100.0
    # Start pose of the chain joints (rad or m), in chain order. At this default (the youBot's candle pose): the youBot's candle pose, any other arm 0 clipped into each range. [double[]; read-only]
    initial_positions: [0.0, 1.5707963267948966, 0.0, 1.5707963267948966, 0.0]
    # Publish the simulated time on /clock and stamp every message with it: true, false, or 'auto', on exactly when real_time_factor at start-up is not 1 (a bridge not in real time then never stamps with a clock its motion does not follow). [string; read-only]
    publish_clock: 'auto'
    # Frame of tool_position; empty: the URDF's root link (the youBot's arm_base). [string; read-only]
    frame_id: ''
    # A trajectory's first point (at any time_from_start) must be this close (rad) to the commanded position. [double; 1e-06 … 1]
    start_tolerance: 0.02
    # ...and this close (rad/s) to the commanded velocity; also the largest final velocity. [double; 1e-06 … 10]
    start_velocity_tolerance: 0.05
    # Largest number of points a planned_trajectory may hold. [integer; 1 … 10000000]
    max_points: 100000
    # Latest time_from_start (s) a planned_trajectory may reach, and farthest (s of simulated time) its header.stamp may lie ahead. [double; 0.001 … 1e+06]
    max_duration: 3600.0
