"""The QoS of every topic the project's nodes use, in one place, with the reason for each.

Where every message must arrive (requests, statuses) both ends keep all: a reliable KEEP_LAST
reader overwrites samples its application has not taken yet, and a reliable KEEP_LAST writer
overwrites samples its readers have not acknowledged yet, so either loses messages silently in a
burst. KEEP_ALL on both ends loses nothing: a full reader stops acknowledging, and the writer then
keeps the samples (bounded by memory) until it can deliver them (docs/planner.md, "Requests and
statuses").
"""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

# Commands the receiver acts on the newest of (planned_trajectory: a new plan preempts the running
# one): every message matters, a short queue is enough (the ROS convention for commands).
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Every message arrives, at any burst: reliable, keep all (both ends).
LOSSLESS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Requests that each need an answer: the planner's waypoints reader, and what a client must
# publish them with, so no burst loses one before the node has seen it.
REQUEST_QOS = LOSSLESS_QOS
# One status per request on /diagnostics (and the nodes' heartbeats): the writers keep them all,
# and so must a client that counts them. Compatible with the usual KEEP_LAST readers (diagnostic
# aggregators): history is not part of QoS matching.
STATUS_QOS = LOSSLESS_QOS
DIAGNOSTICS_QOS = STATUS_QOS
# State streams the bridge publishes (joint_states, tool_position): reliable, so that reliable
# subscribers (robot_state_publisher, recorders) can connect and lose nothing; best-effort
# subscribers are compatible too. A deep writer history: in fast mode some 4000 states leave per
# wall second, and a reliable reader that lags must still find the ones it has not acknowledged
# (the bridge waits for the acknowledgements every 200 states, docs/bridge.md; a reader in another
# process acknowledges when a writer heartbeat asks, every 50 ms with the project's Fast DDS
# profile, fivebfive_planner.ros.dds_profile).
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10000,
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
# The planner only needs the newest joint state, taken when a plan needs it: loss is fine, and a
# history of one keeps the newest however fast states come.
JOINT_STATE_INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability,
)
# /clock: a use_sim_time node needs only the newest time, but a reliable reader that records every
# tick (the demo's bag) must get the bridge's fast-mode bursts (up to 200 states at once, each with
# its /clock) whole: the writer keeps that many and more for it.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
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
# follower_contract (the rules a follower accepts plans by): only the newest matters, and a planner
# that starts later than the follower must still get it: the publisher keeps it for late joiners.
FOLLOWER_CONTRACT_QOS = COMMANDED_TRAJECTORY_QOS
# tf and tf_static (tf2_msgs/TFMessage): what tf2's broadcasters offer, so every tf listener
# matches. tf: reliable, the newest 100 kept, volatile; tf_static: each publisher's one message,
# kept for late joiners (a listener started later still gets the fixed joints).
TF_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# robot_description (the URDF, std_msgs/String): what robot_state_publisher offers and Jazzy's
# controller_manager takes, so that a node started later still gets the one description:
# reliable, the newest kept for late joiners.
ROBOT_DESCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# robot_state_publisher latches tf_static as it latches robot_description.
TF_STATIC_QOS = ROBOT_DESCRIPTION_QOS
