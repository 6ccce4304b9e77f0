"""The planner node's topics: the node makes its endpoints from these rows, the docs show them."""

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .qos import COMMAND_QOS, DIAGNOSTICS_QOS, JOINT_STATE_INPUT_QOS
from .topics import PUBLISH, SUBSCRIBE, TopicSpec

WAYPOINTS = TopicSpec(
    'waypoints',
    JointTrajectory,
    SUBSCRIBE,
    COMMAND_QOS,
    "One request: the taught waypoints (positions, time_from_start all zero or increasing).",
)
JOINT_STATES = TopicSpec(
    'joint_states',
    JointState,
    SUBSCRIBE,
    JOINT_STATE_INPUT_QOS,
    "The arm's current position, where a plan whose first waypoint is at t > 0 starts; other "
    "joints are ignored. Sensor-data QoS: matches reliable publishers too.",
)
PLANNED_TRAJECTORY = TopicSpec(
    'planned_trajectory',
    JointTrajectory,
    PUBLISH,
    COMMAND_QOS,
    "One reply per accepted request: a point every sample_period with positions, velocities and "
    "accelerations.",
)
DIAGNOSTICS = TopicSpec(
    '/diagnostics',
    DiagnosticArray,
    PUBLISH,
    DIAGNOSTICS_QOS,
    "One status per request, named '<node's full name>: trajectory planning': OK with the plan's "
    "figures, or ERROR with the reason.",
)

PLANNER_TOPICS = (WAYPOINTS, JOINT_STATES, PLANNED_TRAJECTORY, DIAGNOSTICS)
