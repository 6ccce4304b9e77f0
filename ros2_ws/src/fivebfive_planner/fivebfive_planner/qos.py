"""The QoS of every topic the project's nodes use, in one place, with the reason for each."""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

# Commands (waypoints, planned_trajectory): every message matters, a short queue is enough (the
# ROS convention for commands).
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# One status per request: reliable like the commands.
DIAGNOSTICS_QOS = COMMAND_QOS
# State streams the bridge publishes (joint_states, tool_position): reliable, so that reliable
# subscribers (robot_state_publisher, recorders) can connect and lose nothing; best-effort
# subscribers are compatible too. A deep writer history: in fast mode some 3000 states leave per
# wall second, and a reliable reader that lags must still find the ones it has not acknowledged
# (the bridge waits for the acknowledgements every 200 states, docs/bridge.md).
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# What a client that must see every state subscribes with: reliable, keep all (its history then
# holds back the bridge in fast mode rather than dropping states).
STATE_CLIENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# The planner only needs the newest joint state: loss is fine.
JOINT_STATE_INPUT_QOS = qos_profile_sensor_data
# /clock: only the newest time matters.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# commanded_trajectory (the bridge's command from its stamp on): only the newest matters, and a
# planner that starts (or restarts) later must still get it: the publisher keeps the last one for
# late joiners.
COMMANDED_TRAJECTORY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
