"""The console scripts with the shipped parameter files: ``--ros-args --params-file FILE``.

Each node runs as its console script (``.venv/bin/planner_node``, ``.venv/bin/bridge_node``,
started by the ``process_probe`` fixture) with a copy of its package's ``config/<node>.yaml``
(found as a user of the venv finds it, ``fivebfive_planner.ros.share.share_file``) in which a few
lines were edited; the probe node reads every parameter back through the node's parameter services.
A file with a bad value must stop the node with a FATAL log naming the parameter and exit status 1.
"""

import re
import signal

import numpy as np
import pytest
from fivebfive_planner.node.settings import PLANNER_PARAMETERS
from fivebfive_planner.ros.qos import STATE_QOS
from fivebfive_planner.ros.share import share_file
from fivebfive_planner.ros.spinning import WaitTimeout
from fivebfive_sim_bridge.bridge_settings import BRIDGE_PARAMETERS
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.slow

TIMEOUT = 30.0  # s for a node to come up, answer or exit
RETRY_PERIOD = 5.0  # s before a parameter request is sent again
PLANNER = ('fivebfive_planner', 'planner_node', 'fivebfive_planner', PLANNER_PARAMETERS)
BRIDGE = ('fivebfive_sim_bridge', 'bridge_node', 'fivebfive_sim_bridge', BRIDGE_PARAMETERS)
RAISED_ARM = [0.5, 1.2, -0.8, 1.9, 0.3]  # rad, inside every joint range


def edited_config(tmp_path, package, executable, lines):
    """A copy of the shipped parameter file with each ``name: value`` line replaced."""
    text = share_file(package, f'config/{executable}.yaml').read_text()
    for name, value in lines.items():
        text, count = re.subn(rf"(?m)^    {name}: .*$", f"    {name}: {value}", text)
        assert count == 1, f"{name} is not in the shipped config/{executable}.yaml"
    path = tmp_path / f'{executable}.yaml'
    path.write_text(text)
    return path


def as_python(value):
    value = parameter_value_to_python(value)
    return value if isinstance(value, (bool, int, float, str)) else list(value)


def read_parameters(probe, node, names):
    """Every named parameter of ``node`` (its full name), through its parameter services."""
    client = AsyncParameterClient(probe.node, node)
    probe.spin_until(client.services_are_ready, TIMEOUT, what=f"{node}'s parameter services")
    # The services are "ready" once the request topic matches; a response sent before the
    # server's reply writer has matched this client's reader is dropped (rmw_fastrtps warns
    # "failed to send response (timeout)"), so ask again, as a client should, until answered
    # (docs/upstream.md).
    for _ in range(int(TIMEOUT / RETRY_PERIOD)):
        future = client.get_parameters(names)
        try:
            probe.spin_until(future.done, RETRY_PERIOD, what="get_parameters")
        except WaitTimeout:
            continue
        return dict(zip(names, (as_python(value) for value in future.result().values)))
    raise WaitTimeout(f"no answer to get_parameters in {TIMEOUT:g} s")


@pytest.mark.parametrize(
    'node, namespace, lines, changed',
    [
        (
            PLANNER,
            '/left',
            {'method': "'353'", 'sample_period': '0.02', 'max_jerk': '[9.0, 4.0, 8.0, 9.0, 9.0]'},
            {'method': '353', 'sample_period': 0.02, 'max_jerk': [9.0, 4.0, 8.0, 9.0, 9.0]},
        ),
        (
            BRIDGE,
            '/',
            {'real_time_factor': '0.0', 'initial_positions': str(RAISED_ARM)},
            {'real_time_factor': 0.0, 'initial_positions': RAISED_ARM},
        ),
    ],
    ids=['planner_node in /left', 'bridge_node'],
)
def test_a_parameter_file_sets_the_nodes_parameters(
    process_probe, tmp_path, node, namespace, lines, changed
):
    """The edited lines take effect (read-only ones too); every other line is the default."""
    package, executable, node_name, specs = node
    config = edited_config(tmp_path, package, executable, lines)
    process = process_probe.start(
        executable, '--params-file', str(config), '-r', f'__ns:={namespace}'
    )
    states = []
    process_probe.node.create_subscription(
        JointState, f"{namespace.rstrip('/')}/joint_states", states.append, STATE_QOS
    )
    full_name = f"{namespace.rstrip('/')}/{node_name}"
    values = read_parameters(process_probe, full_name, [spec.name for spec in specs])
    if executable == 'bridge_node':
        process_probe.spin_until(lambda: states, TIMEOUT, what="joint_states")
    output = process.stop(signal.SIGINT, TIMEOUT)
    assert process.returncode == 0, output
    expected = {spec.name: changed.get(spec.name, spec.default) for spec in specs}
    assert values == expected
    if executable == 'bridge_node':
        # initial_positions is read-only: only a file (or -p) at start-up can set it.
        np.testing.assert_allclose(states[-1].position, RAISED_ARM, atol=1e-3)
    else:
        assert 'ready: method 353' in output and '/left/waypoints' in output, output


@pytest.mark.parametrize(
    'node, name, value',
    [
        (PLANNER, 'sample_period', '0.0'),  # outside the descriptor's range
        (PLANNER, 'max_jerk', '[20.0, 5.0, -1.0, 15.0, 20.0]'),  # breaks settings_from_parameters
        (PLANNER, 'max_velocity', '[1, 1, 1, 1, 1]'),  # integers where doubles are declared
        (PLANNER, 'method', "'quintic'"),
        (BRIDGE, 'state_rate', '2000.0'),
        (BRIDGE, 'initial_positions', '[0.0, 1.0]'),
        (BRIDGE, 'urdf_path', "'/nonexistent/arm.urdf'"),
    ],
)
def test_a_bad_value_in_a_parameter_file_stops_the_node(
    process_probe, tmp_path, node, name, value
):
    package, executable, _, _ = node
    config = edited_config(tmp_path, package, executable, {name: value})
    process = process_probe.start(executable, '--params-file', str(config))
    output = process.finish(TIMEOUT)
    assert process.returncode == 1, output
    fatal = [line for line in output.splitlines() if '[FATAL]' in line]
    assert len(fatal) == 1, output
    assert 'invalid parameters' in fatal[0] and re.search(rf"\b{name}\b", fatal[0]), fatal[0]
    assert 'ready:' not in output


def test_a_pip_installed_package_finds_its_share_files_under_the_prefix(tmp_path, monkeypatch):
    # pip install (not editable) puts data_files in <prefix>/share/<package>, with no ament index.
    from fivebfive_planner.ros import share

    installed = tmp_path / 'share' / 'fivebfive_planner' / 'config' / 'only_installed.yaml'
    installed.parent.mkdir(parents=True)
    installed.write_text('{}\n')
    monkeypatch.setattr(share.sys, 'prefix', str(tmp_path))
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert share.share_file('fivebfive_planner', 'config/only_installed.yaml') == installed
    with pytest.raises(FileNotFoundError, match='neither at .* nor at .*only_missing.yaml'):
        share.share_file('fivebfive_planner', 'config/only_missing.yaml')
