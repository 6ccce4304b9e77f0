"""The demo's rosbag2, read back with a different reader than the one that wrote it.

``rosbags`` writes it; here ``mcap`` with ``mcap-ros2-support``'s decoder reads it, decoding each
message by the schema stored in the file, so the stored types must match the stored bytes.
"""

import json
import re
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet
import pytest
import yaml
from fivebfive_planner.client.waypoints_yaml import default_waypoints_path, load_waypoints
from fivebfive_planner.core.kinematics import YOUBOT, youbot_forward_kinematics
from fivebfive_planner.node.conversions import seconds
from fivebfive_planner.robot.youbot_urdf import BASE_LINK, LINK_NAMES, TOOL_LINK
from fivebfive_planner.ros.share import share_file
from fivebfive_sim_bridge.demo import bag
from fivebfive_sim_bridge.demo.bag_process import BagWriting
from fivebfive_sim_bridge.demo.cli import QUICK_WAYPOINTS, _write_bag
from fivebfive_sim_bridge.demo.errors import DemoError
from fivebfive_sim_bridge.demo.experiment import SAMPLE_PERIOD
from fivebfive_sim_bridge.demo.methods import METHODS, QUICK_METHODS
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

pytestmark = pytest.mark.slow

TYPES = {
    '/waypoints': 'trajectory_msgs/msg/JointTrajectory',
    '/planned_trajectory': 'trajectory_msgs/msg/JointTrajectory',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/tool_position': 'geometry_msgs/msg/PointStamped',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/robot_description': 'std_msgs/msg/String',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/planned_tool_paths': 'visualization_msgs/msg/MarkerArray',
}
FK_TOLERANCE = 1e-6  # m


@pytest.fixture(scope='module')
def run(quick_demo):
    """The quick demo run (tests/demo/conftest.py); its bag decoded by mcap, in file order."""
    out = quick_demo['out']
    assert quick_demo['status'] == 0, quick_demo['stdout']
    (mcap_file,) = (out / 'bag').glob('*.mcap')
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        messages = [
            (channel.topic, schema.name, message.log_time, decoded)
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False
            )
        ]
    return {
        'out': out,
        'stdout': quick_demo['stdout'],
        'summary': summary,
        'messages': messages,
        'metadata': yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text()),
        'document': json.loads((out / 'metrics.json').read_text()),
    }


def decoded(run, topic):
    return [msg for name, _, _, msg in run['messages'] if name == topic]


def test_every_topic_has_its_type_in_the_file_and_in_metadata_yaml(run):
    summary = run['summary']
    channels = {
        channel.topic: (summary.schemas[channel.schema_id], channel)
        for channel in summary.channels.values()
    }
    assert {topic: schema.name for topic, (schema, _) in channels.items()} == TYPES
    assert all(channel.message_encoding == 'cdr' for _, channel in channels.values())
    assert all(schema.encoding == 'ros2msg' for schema, _ in channels.values())
    information = run['metadata']['rosbag2_bagfile_information']
    assert information['storage_identifier'] == 'mcap'
    assert information['version'] == 9
    listed = {
        entry['topic_metadata']['name']: entry
        for entry in information['topics_with_message_count']
    }
    assert {name: entry['topic_metadata']['type'] for name, entry in listed.items()} == TYPES
    counts = summary.statistics.channel_message_counts
    for topic, (_, channel) in channels.items():
        assert listed[topic]['message_count'] == counts[channel.id], topic
    assert information['message_count'] == len(run['messages'])
    # Latched as robot_state_publisher offers them, so `ros2 bag play` serves late subscribers.
    for topic in ('/robot_description', '/tf_static', '/planned_tool_paths'):
        (qos,) = listed[topic]['topic_metadata']['offered_qos_profiles']
        assert qos['durability'] == 'transient_local', topic
    assert run['document']['bag']['messages'] == {
        topic: counts[channels[topic][1].id] for topic in TYPES
    }


def test_counts_follow_the_run(run):
    count = {topic: len(decoded(run, topic)) for topic in TYPES}
    methods = len(QUICK_METHODS)
    assert count['/robot_description'] == count['/tf_static'] == count['/planned_tool_paths'] == 1
    # /tf is made from the recorded joint_states; tool_position is a subscription of its own, which
    # may match a tick later or hear one state more or less at the end: same stamps in between.
    assert count['/joint_states'] == count['/tf'] > 500
    tools = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in decoded(run, '/tool_position')]
    states = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in decoded(run, '/joint_states')]
    span = (max(tools[0], states[0]), min(tools[-1], states[-1]))
    assert [t for t in tools if span[0] <= t <= span[1]] == [
        t for t in states if span[0] <= t <= span[1]
    ]
    assert abs(len(tools) - len(states)) <= 0.01 * len(states)
    # The bridge publishes /clock with every state, keeping the last 1000 (CLOCK_QOS), so a reader
    # that falls further behind misses some; and the client's two subscriptions matched the bridge
    # at slightly different ticks (1-2 ms apart in fast mode). So: within the common span every
    # /clock is the stamp of a state, in order, and nearly every state has its /clock.
    clocks = [(msg.clock.sec, msg.clock.nanosec) for msg in decoded(run, '/clock')]
    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in decoded(run, '/joint_states')]
    first, last = max(clocks[0], stamps[0]), min(clocks[-1], stamps[-1])
    common_clocks = [c for c in clocks if first <= c <= last]
    common_stamps = [t for t in stamps if first <= t <= last]
    assert common_clocks == sorted(set(common_clocks)) and set(common_clocks) <= set(stamps)
    assert len(common_clocks) > 0.95 * len(common_stamps)
    assert len(common_stamps) > 0.95 * len(stamps)
    # The start-up hold (requested again while the planner has not matched the bridge yet), then
    # each method's waypoints; the planner answers each with a plan and a status; the demo's return
    # moves are plans too. The bridge hears every plan made after it matched.
    waypoints = decoded(run, '/waypoints')
    holds = sum(len(msg.points) == 2 for msg in waypoints)
    assert holds >= 1 and len(waypoints) == holds + methods
    assert sum(len(msg.points) == QUICK_WAYPOINTS for msg in waypoints) == methods
    returns = run['stdout'].count('returned to the first waypoint')
    assert count['/planned_trajectory'] == len(waypoints) + returns
    statuses = [status.name for msg in decoded(run, '/diagnostics') for status in msg.status]

    def named(task):
        return sum(name.endswith(f'/{task}') for name in statuses)

    assert named('fivebfive_planner: trajectory planning') == len(waypoints)
    executed = named('fivebfive_sim_bridge: execution')
    assert named('fivebfive_sim_bridge: trajectory') == executed
    assert 1 + methods + returns <= executed <= count['/planned_trajectory']


def test_log_times_never_decrease_and_are_simulated_time(run):
    times = np.array([log_time for _, _, log_time, _ in run['messages']])
    assert np.all(np.diff(times) >= 0)
    # Simulated time: joint_states are logged when received, never before their own stamp (the
    # bridge's simulated clock), and the run spans the simulated seconds of its motions.
    for _, _, log_time, msg in (item for item in run['messages'] if item[0] == '/joint_states'):
        assert log_time >= msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    motions = sum(r['plan']['duration'] for r in run['document']['methods'][: len(QUICK_METHODS)])
    assert (times[-1] - times[0]) * 1e-9 > motions


def test_the_planned_trajectories_in_the_bag_are_the_cores_plans(run):
    taught = load_waypoints(default_waypoints_path())
    times = np.array(run['document']['waypoints']['times'])
    positions = taught.positions[:QUICK_WAYPOINTS]
    plans = [
        (
            np.array([seconds(point.time_from_start) for point in plan.points]),
            *(
                np.array([getattr(point, field) for point in plan.points])
                for field in ('positions', 'velocities', 'accelerations')
            ),
        )
        for plan in decoded(run, '/planned_trajectory')
    ]
    for key in QUICK_METHODS:
        samples = METHODS[key].plan(times, positions).sample(SAMPLE_PERIOD)
        expected = (samples.times - samples.times[0], *samples[1:])

        def equal(plan, expected=expected):
            return plan[0].shape == expected[0].shape and all(
                np.allclose(received, wanted, rtol=0, atol=1e-9)
                for received, wanted in zip(plan, expected)
            )

        # Exactly one message is this method's plan: times, positions, velocities, accelerations.
        assert sum(equal(plan) for plan in plans) == 1, key


def quaternion_matrices(quaternions):
    x, y, z, w = np.moveaxis(quaternions, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def homogeneous(transform):
    t, r = transform.translation, transform.rotation
    matrix = np.eye(4)
    matrix[:3, :3] = quaternion_matrices(np.array([r.x, r.y, r.z, r.w]))
    matrix[:3, 3] = (t.x, t.y, t.z)
    return matrix


def test_every_tf_chain_reaches_the_tool_where_forward_kinematics_puts_it(run):
    (static,) = decoded(run, '/tf_static')
    fixed = {(t.header.frame_id, t.child_frame_id): t for t in static.transforms}
    assert list(fixed) == [(LINK_NAMES[-1], TOOL_LINK)]
    states = {
        (msg.header.stamp.sec, msg.header.stamp.nanosec): msg
        for msg in decoded(run, '/joint_states')
    }
    tool_frame = homogeneous(fixed[(LINK_NAMES[-1], TOOL_LINK)].transform)
    tf_messages = decoded(run, '/tf')
    errors = []
    for message in tf_messages:
        by_child = {t.child_frame_id: t for t in message.transforms}
        stamps = {(t.header.stamp.sec, t.header.stamp.nanosec) for t in message.transforms}
        (stamp,) = stamps
        # The chain arm_base -> arm_link_1 -> ... -> arm_link_5 (-> tool from /tf_static).
        pose, frame = np.eye(4), BASE_LINK
        for link in LINK_NAMES:
            assert by_child[link].header.frame_id == frame
            pose, frame = pose @ homogeneous(by_child[link].transform), link
        assert set(by_child) == set(LINK_NAMES)
        state = states[stamp]
        order = [list(state.name).index(name) for name in YOUBOT.joint_names]
        expected = youbot_forward_kinematics(np.array(state.position)[order])
        tool = pose @ tool_frame
        errors.append(np.max(np.abs(tool[:3, 3] - expected.positions)))
        np.testing.assert_allclose(tool[:3, :3], expected.rotations, atol=1e-9)
    assert len(errors) == len(states)
    assert max(errors) <= FK_TOLERANCE


def test_the_robot_description_is_the_urdf_whose_links_tf_moves(run):
    (description,) = decoded(run, '/robot_description')
    robot = ET.fromstring(description.data)
    links = {link.get('name') for link in robot.iter('link')}
    assert links == {BASE_LINK, *LINK_NAMES, TOOL_LINK}
    joints = {
        (j.find('parent').get('link'), j.find('child').get('link')) for j in robot.iter('joint')
    }
    tf = decoded(run, '/tf')[0].transforms + decoded(run, '/tf_static')[0].transforms
    assert joints == {(t.header.frame_id, t.child_frame_id) for t in tf}
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / 'robot_description.urdf'
        path.write_text(description.data)
        client = pybullet.connect(pybullet.DIRECT)
        try:
            body = pybullet.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
            assert pybullet.getNumJoints(body, physicsClientId=client) == len(joints)
        finally:
            pybullet.disconnect(client)


def test_the_markers_show_the_taught_waypoints_and_each_methods_tool_path(run):
    taught = load_waypoints(default_waypoints_path())
    tool_points = youbot_forward_kinematics(taught.positions[:QUICK_WAYPOINTS]).positions
    (array,) = decoded(run, '/planned_tool_paths')
    by_namespace = {}
    for marker in array.markers:
        assert marker.header.frame_id == BASE_LINK
        by_namespace.setdefault(marker.ns, []).append(marker)
    (spheres,) = by_namespace['waypoints']
    points = np.array([(p.x, p.y, p.z) for p in spheres.points])
    np.testing.assert_allclose(points, tool_points, atol=1e-12)
    assert [m.text for m in by_namespace['waypoint labels']] == list(
        taught.labels[:QUICK_WAYPOINTS]
    )
    for key in QUICK_METHODS:
        (line,) = by_namespace[key]
        path = np.array([(p.x, p.y, p.z) for p in line.points])
        assert len(path) > 100
        np.testing.assert_allclose(path[[0, -1]], tool_points[[0, -1]], atol=1e-9)


def test_a_bag_the_child_cannot_write_is_an_error_and_leaves_no_request(tmp_path, capfd):
    recorder = bag.BagRecorder()
    recorder.messages['/not_a_topic_of_the_bag'] = [(0, b'')]  # no connection: the child fails
    taught = load_waypoints(default_waypoints_path())
    writing = BagWriting(tmp_path / 'bag', recorder, 'youbot', taught, [])
    with pytest.raises(DemoError, match='writing the bag failed'):
        writing.result()
    assert 'KeyError' in capfd.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag']  # partial bag, no request file


def test_no_bag_leaves_none_and_removes_an_earlier_one(tmp_path):
    earlier = tmp_path / 'bag'
    earlier.mkdir()
    (earlier / 'metadata.yaml').write_text('from an earlier run')
    assert _write_bag(earlier, None, None, None, [], {}) is None
    assert not earlier.exists()


def test_recorded_topics_are_stored_without_the_demos_namespace():
    recorder = bag.BagRecorder()
    assert set(recorder.messages) == {
        '/waypoints',
        '/planned_trajectory',
        '/joint_states',
        '/tool_position',
        '/diagnostics',
        '/clock',
    }
    recorder.record('/diagnostics', b'\x00\x01\x00\x00', 1.5)
    assert recorder.messages['/diagnostics'] == [(1_500_000_000, b'\x00\x01\x00\x00')]


def test_the_foxglove_layout_shows_topics_and_frames_the_bag_has():
    layout = json.loads(
        share_file('fivebfive_sim_bridge', 'config/foxglove_layout.json').read_text()
    )
    panels = layout['configById']

    def leaves(node):
        if isinstance(node, str):
            return [node]
        return leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(layout['layout'])) == sorted(panels)
    three_d = panels['3D!arm']
    assert three_d['followTf'] in {BASE_LINK, *LINK_NAMES, TOOL_LINK}
    (urdf,) = [
        layer for layer in three_d['layers'].values() if layer['layerId'] == 'foxglove.Urdf'
    ]
    used = {urdf['topic'], *three_d['topics']}
    for panel, config in panels.items():
        for path in config.get('paths', []):
            topic, field = re.fullmatch(r"(/\w+)\.(\w+)\[(\d)\]", path['value']).group(1, 2)
            assert field in ('position', 'velocity', 'effort'), panel
            used.add(topic)
        if 'topicToRender' in config:
            used.add(config['topicToRender'])
    assert used <= set(TYPES), used - set(TYPES)
    assert {'/robot_description', '/joint_states', '/planned_tool_paths'} <= used
