"""The planner node's topics: the node makes its endpoints from these rows, the docs show them."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from fivebfive_planner.ros.qos import (
    COMMAND_QOS,
    COMMANDED_TRAJECTORY_QOS,
    FOLLOWER_CONTRACT_QOS,
    JOINT_STATE_INPUT_QOS,
    REQUEST_QOS,
    ROBOT_DESCRIPTION_QOS,
    STATUS_QOS,
)
from fivebfive_planner.ros.topic_specs import PUBLISH, SUBSCRIBE, TopicSpec

WAYPOINTS = TopicSpec(
    'waypoints',
    JointTrajectory,
    SUBSCRIBE,
    REQUEST_QOS,
    "One request: the taught waypoints (time_from_start all zero or increasing); publish with "
    "fivebfive_planner.ros.qos.REQUEST_QOS so no burst loses one.",
)
COMMANDED_TRAJECTORY = TopicSpec(
    'commanded_trajectory',
    JointTrajectory,
    SUBSCRIBE,
    COMMANDED_TRAJECTORY_QOS,
    "The follower's command from header.stamp on (the bridge's): the state a plan whose first "
    "waypoint is at t > 0 starts from.",
)
FOLLOWER_CONTRACT = TopicSpec(
    'follower_contract',
    DiagnosticStatus,
    SUBSCRIBE,
    FOLLOWER_CONTRACT_QOS,
    "The acceptance rules the trajectory follower applies (the bridge publishes them at start-up "
    "and after every parameter change): every plan is checked with them before its OK; until a "
    "follower publishes them, with the planner's defaults (the readiness status says which).",
)
ROBOT_DESCRIPTION = TopicSpec(
    'robot_description',
    String,
    SUBSCRIBE,
    ROBOT_DESCRIPTION_QOS,
    "The arm's URDF, as robot_state_publisher and the bridge publish it: read only while the "
    "robot_description parameter is empty; each one received replaces the arm (one that cannot "
    "be read keeps the arm in use, and the node says why).",
)
JOINT_STATES = TopicSpec(
    'joint_states',
    JointState,
    SUBSCRIBE,
    JOINT_STATE_INPUT_QOS,
    "The fallback start state when no follower publishes commanded_trajectory (a hardware "
    "driver); other joints are ignored; matches reliable publishers too. Read by a node of its "
    "own, <planner>_joint_states_reader, that no executor spins: the newest message is taken "
    "when a plan needs it.",
)
PLANNED_TRAJECTORY = TopicSpec(
    'planned_trajectory',
    JointTrajectory,
    PUBLISH,
    COMMAND_QOS,
    "One per planned request: a point every sample_period with positions, velocities and "
    "accelerations; header.stamp is its start (zero: on receipt).",
)
DIAGNOSTICS = TopicSpec(
    '/diagnostics',
    DiagnosticArray,
    PUBLISH,
    STATUS_QOS,
    "One status per request, '<node>: trajectory planning' (OK planned, WARN superseded, ERROR "
    "rejected), and every heartbeat_period '<node>: readiness'; <node> is the full name.",
)

PLANNER_TOPICS = (
    WAYPOINTS,
    COMMANDED_TRAJECTORY,
    FOLLOWER_CONTRACT,
    ROBOT_DESCRIPTION,
    JOINT_STATES,
    PLANNED_TRAJECTORY,
    DIAGNOSTICS,
)
