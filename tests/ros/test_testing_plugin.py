"""The ``fivebfive`` pytest plugin: domain blocks apart, isolation in force in every xdist worker.

``domain_block`` is checked as a pure function; then a pytest run of its own with two xdist workers
(pytester, in a subprocess) shows each worker in a domain block the other never uses, LOCALHOST
discovery and the Fast DDS profile set, and ``ros_context`` on a domain of the worker's block.
"""

import json
import subprocess
import sys

import pytest
from fivebfive_sim_bridge.testing.isolation import (
    DOMAIN_IDS,
    MAX_BLOCK,
    domain_block,
    isolate_environment,
)

pytest_plugins = ['pytester']


@pytest.mark.parametrize('worker_count', [1, 2, 3, 5, 8, 50])
@pytest.mark.parametrize('run_key', [0, 7, 100, 101, 2**64 + 13])
def test_the_workers_of_a_run_get_disjoint_blocks_of_valid_domain_ids(run_key, worker_count):
    blocks = [domain_block(run_key, index, worker_count) for index in range(worker_count)]
    every = [domain for block in blocks for domain in block]
    assert len(every) == len(set(every)), blocks
    assert set(every) <= set(DOMAIN_IDS) and 0 not in every
    assert all(2 <= len(block) <= MAX_BLOCK for block in blocks)


def test_runs_side_by_side_start_on_different_blocks():
    assert domain_block(1)[0] != domain_block(2)[0]


@pytest.mark.parametrize(
    'worker_index, worker_count, match',
    [
        (0, 51, 'worker_count 51 leaves fewer than 2'),
        (2, 2, r'worker_index 2 is outside \[0, 2\)'),
        (-1, 2, r'worker_index -1 is outside \[0, 2\)'),
    ],
)
def test_impossible_worker_numbers_are_refused(worker_index, worker_count, match):
    with pytest.raises(ValueError, match=match):
        domain_block(0, worker_index, worker_count)


def test_isolation_sets_loopback_discovery_and_keeps_a_chosen_rmw_and_profile():
    environ = {
        'ROS_STATIC_PEERS': '192.0.2.1',
        'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp',
        'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml',
    }
    isolate_environment(environ, 42)
    assert environ == {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_STATIC_PEERS': '',
        'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp',
        'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml',
        'ROS_DOMAIN_ID': '42',
    }


WORKER_REPORT = '''
import json, os

def test_report(ros_context, tmp_path_factory):
    names = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS',
             'RMW_IMPLEMENTATION', 'FASTRTPS_DEFAULT_PROFILES_FILE', 'PYTEST_XDIST_WORKER')
    report = {name: os.environ.get(name) for name in names}
    report['context_domain'] = ros_context.get_domain_id()
    out = tmp_path_factory.getbasetemp().parent / (report['PYTEST_XDIST_WORKER'] + '.json')
    out.write_text(json.dumps(report))
'''


@pytest.mark.slow
def test_every_xdist_worker_is_isolated_in_a_domain_block_of_its_own(pytester):
    pytester.makepyfile(**{f'test_worker_{index}': WORKER_REPORT for index in range(4)})
    result = pytester.runpytest_subprocess('-n', '2', '-p', 'no:cacheprovider')
    result.assert_outcomes(passed=4)
    reports = [json.loads(path.read_text()) for path in pytester.path.rglob('gw*.json')]
    assert sorted(report['PYTEST_XDIST_WORKER'] for report in reports) == ['gw0', 'gw1']
    sessions = {int(report['ROS_DOMAIN_ID']) for report in reports}
    contexts = {report['context_domain'] for report in reports}
    assert len(sessions) == len(contexts) == 2 and not sessions & contexts
    for report in reports:
        assert report['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
        assert report['ROS_STATIC_PEERS'] == ''
        assert report['FASTRTPS_DEFAULT_PROFILES_FILE'].endswith('fastdds.xml')
        assert int(report['ROS_DOMAIN_ID']) in DOMAIN_IDS


def test_the_plugin_imports_no_ros_before_it_isolates_the_environment():
    # pytest imports the plugin before its isolation hook runs: rclpy must not come with it.
    probe = (
        'import sys, fivebfive_sim_bridge.testing.plugin; '
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces')))"
    )
    output = subprocess.run(
        [sys.executable, '-c', probe], capture_output=True, text=True, check=True
    ).stdout
    assert output.strip() == '[]', output
