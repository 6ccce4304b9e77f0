"""The bridge node's topics: the node makes its endpoints from these rows, the docs show them."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.ros.qos import (
    CLOCK_QOS,
    COMMAND_QOS,
    COMMANDED_TRAJECTORY_QOS,
    DIAGNOSTICS_QOS,
    FOLLOWER_CONTRACT_QOS,
    ROBOT_DESCRIPTION_QOS,
    STATE_QOS,
    TF_QOS,
    TF_STATIC_QOS,
)
from fivebfive_planner.ros.topic_specs import PUBLISH, SUBSCRIBE, TopicSpec
from geometry_msgs.msg import PointStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory

PLANNED_TRAJECTORY = TopicSpec(
    'planned_trajectory',
    JointTrajectory,
    SUBSCRIBE,
    COMMAND_QOS,
    "The trajectory to execute, joints by name in any order, velocities and accelerations "
    "optional; time_from_start counts from header.stamp (zero: on receipt).",
)
JOINT_STATES = TopicSpec(
    'joint_states',
    JointState,
    PUBLISH,
    STATE_QOS,
    "Position (rad), velocity (rad/s) and applied effort (N m) of every movable joint (the "
    "chain's in chain order, then those held still: a gripper's fingers), state_rate "
    "times per simulated second, also while idle; best-effort readers match too.",
)
TOOL_POSITION = TopicSpec(
    'tool_position',
    PointStamped,
    PUBLISH,
    STATE_QOS,
    "The origin of tip_link (m) in frame_id, with every joint_states.",
)
TF = TopicSpec(
    'tf',
    TFMessage,
    PUBLISH,
    TF_QOS,
    "Each movable URDF joint's transform at every joint_states stamp.",
)
TF_STATIC = TopicSpec(
    'tf_static',
    TFMessage,
    PUBLISH,
    TF_STATIC_QOS,
    "Each fixed URDF joint's transform, latched.",
)
CLOCK = TopicSpec(
    '/clock',
    Clock,
    PUBLISH,
    CLOCK_QOS,
    "Simulated time, with every joint_states, when publish_clock is on.",
)
COMMANDED_TRAJECTORY = TopicSpec(
    'commanded_trajectory',
    JointTrajectory,
    PUBLISH,
    COMMANDED_TRAJECTORY_QOS,
    "The command from header.stamp on, at every change: points whose quintic Hermite interpolant "
    "is the command exactly (one point: holding still).",
)
FOLLOWER_CONTRACT = TopicSpec(
    'follower_contract',
    DiagnosticStatus,
    PUBLISH,
    FOLLOWER_CONTRACT_QOS,
    "The acceptance rules the bridge applies to planned_trajectory, at start-up and on every "
    "parameter change: per joint position_lower, position_upper, max_velocity, max_acceleration "
    "('<rule>.<joint>'), and start_tolerance, start_velocity_tolerance, max_points, "
    "max_duration; the planner checks its plans with them.",
)
ROBOT_DESCRIPTION = TopicSpec(
    'robot_description',
    String,
    PUBLISH,
    ROBOT_DESCRIPTION_QOS,
    "The URDF the bridge simulates, once, kept for late joiners: a planner without a "
    "robot_description plans for the same arm.",
)
DIAGNOSTICS = TopicSpec(
    '/diagnostics',
    DiagnosticArray,
    PUBLISH,
    DIAGNOSTICS_QOS,
    "'<node>: start' once, where the arm starts; '<node>: trajectory' on acceptance (OK) or "
    "rejection (ERROR); '<node>: execution' when a trajectory ends (OK), is preempted (WARN) or "
    "aborted (ERROR); <node> is the full name.",
)

BRIDGE_TOPICS = (
    PLANNED_TRAJECTORY,
    JOINT_STATES,
    TOOL_POSITION,
    TF,
    TF_STATIC,
    CLOCK,
    COMMANDED_TRAJECTORY,
    FOLLOWER_CONTRACT,
    ROBOT_DESCRIPTION,
    DIAGNOSTICS,
)
