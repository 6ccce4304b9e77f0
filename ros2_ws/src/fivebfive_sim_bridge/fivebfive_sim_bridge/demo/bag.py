"""The demo's run as a rosbag2 with MCAP storage, for Foxglove, PlotJuggler and ``ros2 bag``.

While the demo runs, :class:`BagRecorder` keeps every message its client receives on
``waypoints``, ``planned_trajectory``, ``joint_states``, ``tool_position``, ``/diagnostics`` and
``/clock`` as the CDR bytes that crossed DDS (raw subscriptions), with its receive time in
simulated time: the newest simulated stamp the client had seen on its own bridge's states and
statuses, so log times never decrease. :func:`write_bag` then writes them with ``rosbags``
(rosbag2 format 9, MCAP storage with zstd chunks, ``metadata.yaml``) and adds what a 3-D view
needs:

* ``/robot_description`` (std_msgs/String): the URDF the bridge loaded, once at the start;
* ``/tf_static`` (fixed joints, once) and ``/tf`` (tf2_msgs/TFMessage): every movable joint's
  transform at each ``joint_states`` stamp, from the positions the bridge reported (the frames
  are the URDF's links, so the URDF's shapes move with them). The youBot's come from its DH model
  (:func:`fivebfive_planner.robot.youbot_urdf.joint_transforms`), any other arm's from PyBullet
  (:mod:`..link_poses`);
* ``/planned_tool_paths`` (visualization_msgs/MarkerArray, once): the taught waypoints as tool
  points (with their labels) and each method's planned tool path, the forward kinematics of the
  plan the planner sent.

The nodes of a demo run live in a namespace of their own (so that runs on one machine stay
apart); the bag drops it: ``/fivebfive_demo_<pid>/joint_states`` is stored as ``/joint_states``.
"""

import shutil
from dataclasses import dataclass

import numpy as np
from fivebfive_planner.node.topics import PLANNED_TRAJECTORY, WAYPOINTS
from fivebfive_planner.robot.youbot_urdf import arm_joints, joint_transforms
from fivebfive_planner.ros.cdr import encode_tf_messages
from fivebfive_planner.ros.qos import TF_QOS, TF_STATIC_QOS
from geometry_msgs.msg import Point
from matplotlib.colors import to_rgba
from rclpy.serialization import serialize_message
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from ..bridge_topics import CLOCK, DIAGNOSTICS, JOINT_STATES, TOOL_POSITION
from . import plots
from .robots import demo_robot

# The topics recorded from the run, each with its publisher's declaration (type, offered QoS).
RECORDED_TOPICS = (WAYPOINTS, PLANNED_TRAJECTORY, JOINT_STATES, TOOL_POSITION, DIAGNOSTICS, CLOCK)
ROBOT_DESCRIPTION = '/robot_description'
TF, TF_STATIC = '/tf', '/tf_static'
MARKERS = '/planned_tool_paths'
# Latched, as robot_state_publisher offers /robot_description and /tf_static: a late subscriber of
# `ros2 bag play` still gets them.
LATCHED_QOS = TF_STATIC_QOS
TF_TYPE = 'tf2_msgs/msg/TFMessage'
# Points of one planned tool path (the plan has one per 10 ms; a path needs far fewer).
PATH_POINTS = 400
WAYPOINT_DIAMETER = 0.025  # m
PATH_WIDTH = 0.004  # m
LABEL_HEIGHT = 0.02  # m
LABEL_OFFSET = 0.03  # m above the waypoint


def bag_topic(name):
    """The bag's name of a topic of the run: the demo's private namespace dropped."""
    return '/' + name.lstrip('/')


def _nanoseconds(seconds):
    return int(round(seconds * 1e9))


class BagRecorder:
    """The messages the demo's client received, as raw CDR with their receive times.

    The client calls :meth:`record` (and :meth:`record_joint_state`, which also keeps the reported
    positions for ``/tf``) from its subscription callbacks.
    """

    def __init__(self):
        self.messages = {bag_topic(spec.name): [] for spec in RECORDED_TOPICS}
        self.joint_states = []  # (stamp ns, names, positions)

    def record(self, topic, data, simulated_time):
        """Keep ``data`` (serialized bytes) received on ``topic`` at ``simulated_time`` (s)."""
        self.messages[bag_topic(topic)].append((_nanoseconds(simulated_time), bytes(data)))

    def record_joint_state(self, data, simulated_time, msg):
        """Keep a ``joint_states`` message: its bytes, and its stamp and positions for ``/tf``."""
        self.record(JOINT_STATES.name, data, simulated_time)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.joint_states.append((stamp, tuple(msg.name), np.array(msg.position)))


def _bag_qos(profile):
    """A rosbags ``Qos`` of an rclpy profile (both use rmw's enum values)."""
    return Qos(
        QosHistory(profile.history.value),
        profile.depth,
        QosReliability(profile.reliability.value),
        QosDurability(profile.durability.value),
        QosTime(0, 0),
        QosTime(0, 0),
        QosLiveliness(profile.liveliness.value),
        QosTime(0, 0),
        False,
    )


@dataclass(frozen=True)
class PlannedPath:
    """One method's plan, as the planner sent it (``key`` picks its colour, as in the figures)."""

    key: str
    label: str
    positions: np.ndarray  # shape (m, dof), rad


def _tf_messages(robot, joint_states):
    """``/tf`` of every joint state: ``[(stamp ns, TFMessage bytes)]`` (all joints present)."""
    if not joint_states:
        return []
    names = robot.joint_names
    order = {}
    positions = np.empty((len(joint_states), len(names)))
    for k, (_, state_names, values) in enumerate(joint_states):
        if state_names not in order:
            order[state_names] = [state_names.index(name) for name in names]
        positions[k] = values[order[state_names]]
    stamps = np.array([stamp for stamp, _, _ in joint_states], dtype=np.int64)
    if robot.is_youbot:
        translations, quaternions = joint_transforms(positions)
        frames = _frames(arm_joints()[: len(names)])
        encoded = encode_tf_messages(frames, stamps, translations, quaternions)
    else:
        encoded = robot.tf_messages(stamps, positions)
    return list(zip(stamps.tolist(), encoded))


def _frames(joints):
    """``(parent, child)`` frame names of URDF joints."""
    return [(joint.parent, joint.child) for joint in joints]


def _tf_static(robot, stamp):
    """``/tf_static``: the fixed joints (the youBot's ``tool_joint``: a rotation about x)."""
    if not robot.is_youbot:
        return robot.tf_static_message(stamp)
    tool = arm_joints()[-1]
    half = tool.rotation_x / 2
    quaternion = np.array([[[np.sin(half), 0.0, 0.0, np.cos(half)]]])
    return encode_tf_messages(
        _frames([tool]), np.array([stamp]), np.array([tool.translation]), quaternion
    )[0]


def _points(positions):
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in positions]


def _color(name, alpha=1.0):
    red, green, blue, _ = to_rgba(name)
    return ColorRGBA(r=red, g=green, b=blue, a=alpha)


def _markers(robot, stamp, taught, paths):
    """The taught waypoints (spheres and labels) and each method's planned tool path."""
    markers = []

    def marker(namespace, identifier, kind, **fields):
        msg = Marker(ns=namespace, id=identifier, type=kind, action=Marker.ADD, **fields)
        msg.header.frame_id = robot.base_link
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.pose.orientation.w = 1.0
        markers.append(msg)
        return msg

    tool_points = robot.tool_paths(taught.positions)
    spheres = marker('waypoints', 0, Marker.SPHERE_LIST, points=_points(tool_points))
    spheres.scale.x = spheres.scale.y = spheres.scale.z = WAYPOINT_DIAMETER
    spheres.color = _color('black')
    for k, (point, label) in enumerate(zip(tool_points, taught.labels)):
        text = marker('waypoint labels', k, Marker.TEXT_VIEW_FACING, text=str(label))
        text.pose.position.x, text.pose.position.y = float(point[0]), float(point[1])
        text.pose.position.z = float(point[2]) + LABEL_OFFSET
        text.scale.z = LABEL_HEIGHT
        text.color = _color('black')
    for k, path in enumerate(paths):
        step = max(1, len(path.positions) // PATH_POINTS)
        samples = np.vstack([path.positions[::step], path.positions[-1:]])
        line = marker(
            path.key,
            k,
            Marker.LINE_STRIP,
            points=_points(robot.tool_paths(samples)),
        )
        line.scale.x = PATH_WIDTH
        line.color = _color(plots.style(path.key)['color'])
    return serialize_message(MarkerArray(markers=markers))


def write_bag(path, recorder, robot_key, taught, paths):
    """Write the recorded run, with the URDF, the arm's transforms and the markers, as a bag.

    Parameters
    ----------
    path : pathlib.Path
        The bag's directory (replaced if it exists): ``metadata.yaml`` and ``bag_0.mcap``.
    recorder : BagRecorder
    robot_key : str
        The arm (:func:`.robots.demo_robot`): the URDF the bridge loaded, its frames.
    taught : fivebfive_planner.client.waypoints_yaml.TaughtWaypoints
    paths : sequence of PlannedPath

    Returns
    -------
    dict
        ``path``, ``bytes`` (the bag's size on disk), ``messages`` per topic, ``duration_s``.
    """
    robot = demo_robot(robot_key)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    recorded = [item for messages in recorder.messages.values() for item in messages]
    start = min((stamp for stamp, _ in recorded), default=0)
    extra = {
        ROBOT_DESCRIPTION: [(start, serialize_message(String(data=robot.urdf)))],
        TF_STATIC: [(start, _tf_static(robot, start))],
        MARKERS: [(start, _markers(robot, start, taught, paths))],
        TF: _tf_messages(robot, recorder.joint_states),
    }
    topics = [(bag_topic(spec.name), spec.type_name, spec.qos) for spec in RECORDED_TOPICS] + [
        (ROBOT_DESCRIPTION, 'std_msgs/msg/String', LATCHED_QOS),
        (TF_STATIC, TF_TYPE, LATCHED_QOS),
        (TF, TF_TYPE, TF_QOS),
        (MARKERS, 'visualization_msgs/msg/MarkerArray', LATCHED_QOS),
    ]
    messages = {**recorder.messages, **extra}
    if path.exists():
        shutil.rmtree(path)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    try:
        connections = {
            name: writer.add_connection(
                name, type_name, typestore=typestore, offered_qos_profiles=[_bag_qos(qos)]
            )
            for name, type_name, qos in topics
        }
        # One stream in log-time order (a stable sort keeps each topic's order of receipt).
        stream = sorted(
            ((stamp, name, data) for name, items in messages.items() for stamp, data in items),
            key=lambda item: item[0],
        )
        for stamp, name, data in stream:
            writer.write(connections[name], stamp, data)
    finally:
        writer.close()
    return {
        'path': str(path),
        'bytes': sum(f.stat().st_size for f in path.iterdir()),
        'messages': {name: len(items) for name, items in messages.items()},
        'duration_s': (stream[-1][0] - start) * 1e-9 if stream else 0.0,
    }
