"""``make demo`` with ``--robot panda --quick``: the Panda of pybullet_data, planned and executed.

One run (a module-scoped fixture) for every test: report and metrics, tracking, and the bag's
``/robot_description`` and ``/tf``.
"""

import json
from contextlib import redirect_stderr, redirect_stdout
from io import StringIO
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from fivebfive_sim_bridge.demo.cli import QUICK_WAYPOINTS, main
from fivebfive_sim_bridge.demo.methods import QUICK_METHODS
from fivebfive_sim_bridge.demo.robots import demo_robot
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

PANDA_URDF = Path(pybullet_data.getDataPath()) / 'franka_panda' / 'panda.urdf'
RMS_TOLERANCE = 1e-4  # rad: 0.1 mrad


@pytest.fixture(scope='module')
def panda_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('demo_panda')
    printed = StringIO()
    with redirect_stdout(printed), redirect_stderr(printed):
        status = main(['--robot', 'panda', '--quick', '--out', str(out)])
    assert status == 0, printed.getvalue()
    (mcap_file,) = (out / 'bag').glob('*.mcap')
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        messages = [
            (channel.topic, decoded)
            for _, channel, _, decoded in reader.iter_decoded_messages(log_time_order=False)
        ]
    return {
        'out': out,
        'document': json.loads((out / 'metrics.json').read_text()),
        'messages': messages,
    }


def decoded(run, topic):
    return [msg for name, msg in run['messages'] if name == topic]


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_every_method_plans_and_executes_the_panda_closely(panda_run):
    document = panda_run['document']
    assert (panda_run['out'] / 'report.md').read_text().startswith('# fivebfive demo: Panda')
    assert document['robot'] == 'panda' and document['simulated'] is True
    names = [f'panda_joint{k}' for k in range(1, 8)]
    assert document['waypoints']['joint_names'] == names
    assert len(document['waypoints']['times']) == QUICK_WAYPOINTS
    assert document['limits']['max_acceleration'] == [3.75, 1.875, 2.5, 3.125, 3.75, 5.0, 5.0]
    records = {record['key']: record for record in document['methods']}
    for key in QUICK_METHODS:
        record = records[key]
        assert record['bridge_report']['completed'] is True, record
        assert record['plan_match_rad'] < 1e-9
        assert max(record['plan']['limit_fraction'].values()) <= 1 + 1e-6
        assert len(record['execution']['rms_error']) == 7
        assert record['execution']['rms_error_max'] <= RMS_TOLERANCE
        assert 0 < record['execution']['peak_effort_fraction'] <= 1


@pytest.mark.slow
def test_the_bag_describes_the_panda_and_its_tf_reaches_the_tool_position(panda_run):
    (description,) = decoded(panda_run, '/robot_description')
    assert description.data == PANDA_URDF.read_text(encoding='utf-8')
    static = {
        t.child_frame_id: t for msg in decoded(panda_run, '/tf_static') for t in msg.transforms
    }
    assert {'panda_link8', 'panda_hand'} <= set(static)
    tf = decoded(panda_run, '/tf')
    tools = {
        (msg.header.stamp.sec, msg.header.stamp.nanosec): msg.point
        for msg in decoded(panda_run, '/tool_position')
    }
    checked = 0
    for msg in tf[:: max(1, len(tf) // 20)]:
        transforms = {t.child_frame_id: t for t in msg.transforms} | static
        stamp = (msg.transforms[0].header.stamp.sec, msg.transforms[0].header.stamp.nanosec)
        if stamp not in tools:
            continue
        pose, frame = np.eye(4), 'panda_hand'
        while frame != 'panda_link0':
            t = transforms[frame].transform
            step = np.eye(4)
            step[:3, :3] = Rotation.from_quat(
                [t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]
            ).as_matrix()
            step[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
            pose, frame = step @ pose, transforms[frame].header.frame_id
        point = tools[stamp]
        np.testing.assert_allclose(pose[:3, 3], [point.x, point.y, point.z], atol=1e-6)
        checked += 1
    assert checked >= 10


def test_the_panda_s_description_takes_the_shipped_limits_and_waypoints():
    robot = demo_robot('panda')
    assert robot.bridge_parameters()['tip_link'] == 'panda_hand'
    assert robot.planner_parameters()['joint_limits_file'].endswith('panda/joint_limits.yaml')
    assert robot.waypoints_path.name == 'panda_waypoints.yaml'
    # The DIRECT client's forward kinematics: the hand above the base at the zero pose.
    np.testing.assert_allclose(robot.tool_paths(np.zeros((1, 7)))[0], [0.088, 0, 0.926], atol=1e-3)
    with pytest.raises(ValueError, match=r"robot must be one of \['youbot', 'panda', 'iiwa'\]"):
        demo_robot('ur5')
