"""``make bench`` works: its quick mode runs end to end and writes every figure as a finite number.

No timing is asserted (the machine's load decides those); the checks are that each table is there,
complete, and that the figures that do not depend on timing are right (the bound's ratio is 1).
"""

import importlib.util
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_sim_bridge.demo.robots import demo_robot

# The quick benchmark pass takes seconds: part of make test, left out by make test-fast.
pytestmark = pytest.mark.slow

BENCH_DIR = Path(__file__).resolve().parents[2] / 'bench'


def load_run_bench():
    spec = importlib.util.spec_from_file_location('run_bench', BENCH_DIR / 'run_bench.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def numbers(value, path='results'):
    """Every number in a JSON tree as ``(path, number)``, booleans excluded."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from numbers(item, f"{path}.{key}")
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from numbers(item, f"{path}[{index}]")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield path, value


@pytest.fixture(scope='module')
def bench_out(tmp_path_factory):
    return tmp_path_factory.mktemp('bench')


@pytest.fixture(scope='module')
def quick_results(bench_out):
    out = bench_out
    run_bench = load_run_bench()
    assert run_bench.main(['--quick', '--profile', '--out', str(out)]) == 0
    with open(out / 'results.json', encoding='utf-8') as stream:
        return run_bench, json.load(stream)


def test_every_number_is_finite(quick_results):
    _, results = quick_results
    found = list(numbers(results))
    assert len(found) > 100
    bad = [(path, value) for path, value in found if not math.isfinite(value)]
    assert bad == []


def test_machine_and_time_are_recorded(quick_results):
    _, results = quick_results
    machine = results['machine']
    assert machine['cpu_count'] >= 1
    for library in ('python', 'numpy', 'scipy'):
        assert machine[library].count('.') >= 1
    assert results['started'] <= results['finished']
    assert results['mode'] == 'quick'


def test_smoothness_table_has_every_method_and_figure(quick_results):
    run_bench, results = quick_results
    smoothness = results['smoothness']
    expected = set(run_bench.core_bench.smoothness_methods())
    assert {'5-B-5 d3', '5-B-5 d5', '3-5-3', 'B-spline', 'min-jerk'} <= expected
    assert set(smoothness['methods']) == expected
    assert set(smoothness['planning_time']) == expected
    problems = run_bench.SIZES['quick']['problems']
    for label, entry in smoothness['methods'].items():
        for figure in (
            'ratio',
            'peak_acceleration',
            'peak_jerk',
            'boundary_velocity',
            'boundary_acceleration',
            'waypoint_error',
        ):
            assert len(entry[figure]['per_problem']) == problems, (label, figure)
            assert entry[figure]['median'] <= entry[figure]['worst'], (label, figure)
        # Every method interpolates its waypoints.
        assert entry['waypoint_error']['worst'] < 1e-9, label
    bound = smoothness['methods']['min-jerk']['ratio']
    assert bound['median'] == pytest.approx(1.0) and bound['worst'] == pytest.approx(1.0)
    for label in expected - {'B-spline'}:  # the natural spline is not at rest at the ends
        assert smoothness['methods'][label]['boundary_velocity']['worst'] < 1e-9, label
        assert smoothness['methods'][label]['ratio']['median'] >= 1 - 1e-6, label


def test_speed_and_scaling_tables_cover_both_competitors(quick_results):
    run_bench, results = quick_results
    speed = results['speed']
    assert speed['samples'] == 10_001
    for phase in ('fit', 'sample', 'total'):
        for name in ('5-B-5', 'scipy'):
            assert speed['seconds'][phase][name]['min'] <= speed['seconds'][phase][name]['median']
    rows = results['scaling']['rows']
    assert [row['waypoints'] for row in rows] == list(
        run_bench.SIZES['quick']['scaling_waypoints']
    )
    for row in rows:
        assert (
            row['samples']
            == results['scaling']['samples_per_interval'] * (row['waypoints'] - 1) + 1
        )
        assert set(row['per_waypoint']) == {'fit', 'sample', 'total'}


def test_goals_and_profile_are_reported(quick_results):
    _, results = quick_results
    goals = {goal['key']: goal for goal in results['goals']}
    assert set(goals) == {
        'smoothness_ratio_d3',
        'optimisation_time_d3',
        'smoothness_ratio_d5',
        'optimisation_time_d5',
        'speed_ratio',
    }
    for goal in goals.values():
        assert goal['status'] == ('PASS' if goal['value'] <= goal['threshold'] else 'FAIL')
    assert goals['speed_ratio']['value'] == pytest.approx(results['speed']['ratio'])
    profile = results['speed_profile']
    assert profile['split']['fit'] > 0 and profile['split']['sample'] > 0
    assert any('fivebfive_planner/core' in row['function'] for row in profile['functions'])


def test_node_and_bridge_benchmarks_report_figures(quick_results):
    _, results = quick_results
    nodes = results['planner_node']['robots']
    assert set(nodes) == {'youbot', 'panda'}  # the Panda beside the youBot
    for robot, node in nodes.items():
        for prefix in ('', 'shared_'):  # each node on its own executor, and all on one
            for mode in ('cdr', 'message', 'naive'):
                assert node[f'{prefix}callback_{mode}_ms'] > 0, (robot, prefix, mode)
            assert node[f'{prefix}ratio_to_naive'] == pytest.approx(
                node[f'{prefix}callback_cdr_ms'] / node[f'{prefix}callback_naive_ms']
            )
    for period, burst in results['planner_burst'].items():
        # Exactly one status per request, one plan per OK.
        assert burst['statuses'] == burst['sent'] and burst['extra_statuses'] == 0, period
        assert burst['planned'] + burst['superseded'] + burst['rejected'] == burst['sent']
        assert burst['plans_received'] == burst['planned'] >= 1
    replan = results['planner_replan']['sim']
    assert replan['accepted'] == replan['count'] and replan['takeover_delay_s'] > 0
    listening = results['planner_listening']
    # The quick window is a few clock ticks, perhaps before the driver matched: any may be 0.
    for case in ('planner_alone', 'planner_beside_driver', 'baseline_beside_driver'):
        assert 0 <= listening[case]['cpu_percent'] <= 100 * os.cpu_count(), case
    for case in ('planner_beside_driver', 'baseline_beside_driver'):  # the driver published
        assert listening[case]['achieved_rate'] > listening['rate_hz'] / 10, case
    assert listening['goal']['value'] == listening['planner_beside_driver']['cpu_percent']
    bridge = results['sim_bridge']
    assert set(bridge['robots']) == {'youbot', 'panda'}  # the Panda beside the youBot
    for robot, arm in bridge['robots'].items():
        assert arm['simulator_only']['real_time_factor']['median'] > 0, robot
        assert set(arm['arrangements']) == {
            'single',
            'multi-2',
            'multi-4',
            'separate',
            'multi-4-switch-0.0005',
        }, robot
        for figures in arm['arrangements'].values():
            assert figures['real_time_factor']['median'] > 0, robot
            # A keep-all client gets every state of the motion, whatever the executors.
            assert figures['states_received_min'] == figures['states_published'] > 0, robot
    assert bridge['real_time']['real_time_factor'] > 0 and bridge['real_time']['wall_s'] > 0
    kit = bridge['kit']
    assert set(kit['lags']) == {'single', 'multi', 'separate'}
    assert kit['goal']['value'] == max(entry['lag_s'] for entry in kit['lags'].values())


def test_the_pandas_rows_of_tables_5_and_6_are_there_and_finite(quick_results):
    _, results = quick_results
    for table in (results['planner_node'], results['sim_bridge']):
        panda = table['robots']['panda']
        assert panda['title'] == 'Panda'
        found = list(numbers(panda))
        assert len(found) > 10
        assert [path for path, value in found if not math.isfinite(value)] == []
    nodes = results['planner_node']['robots']
    # The same 10 s at the same sample period: the Panda's plan kept its waypoint times.
    assert nodes['panda']['points'] == nodes['youbot']['points'] > 1
    assert set(results['sim_bridge']['robots']['panda']['arrangements']) == set(
        results['sim_bridge']['robots']['youbot']['arrangements']
    )


@pytest.mark.parametrize('robot', ['youbot', 'panda'])
@pytest.mark.parametrize('seconds', [0.2, 5.0, 30.0])
def test_benchmark_motion_is_smooth_at_rest_and_within_limits(robot, seconds):
    bench_bridge = load_run_bench().bench_bridge
    arm = bench_bridge.bridge_robot(robot)
    limits = demo_robot(robot).limits
    lower, upper = limits.position_lower, limits.position_upper
    # Where the bridge starts the arm by default: the candle pose, or every joint at 0.
    rest = YOUBOT.candle_positions if robot == 'youbot' else np.clip(0.0, lower, upper)
    times, positions, velocities, accelerations = bench_bridge.benchmark_motion(seconds, arm=arm)
    assert times[0] == 0.0 and times[-1] == seconds
    for values in (velocities, accelerations):
        np.testing.assert_allclose(values[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(positions[[0, -1]], np.tile(rest, (2, 1)), atol=1e-12)
    assert np.abs(positions - rest).max() > 1e-4  # it moves (little in 0.2 s)
    # Central differences on a fine grid: a wrong derivative would be off by its own size.
    fine_times, *fine = bench_bridge.benchmark_motion(seconds, period=seconds / 2000, arm=arm)
    for values, derivative in zip(fine[:2], fine[1:]):
        np.testing.assert_allclose(
            np.gradient(values, fine_times, axis=0)[1:-1],
            derivative[1:-1],
            atol=1e-3 * np.abs(derivative).max(),
        )
    assert np.all(np.abs(velocities) <= limits.max_velocity)
    assert np.all(np.abs(accelerations) <= limits.max_acceleration)
    assert np.all((positions >= lower) & (positions <= upper))


def test_peer_table_has_every_method_and_ours_keep_every_limit(quick_results):
    run_bench, results = quick_results
    peers = results['peers']
    assert set(peers['methods']) == set(run_bench.peer_bench.methods())
    assert peers['methods']['TOPP-RA']['duration_ratio'] == {'median': 1.0, 'worst': 1.0}
    for label in ('5-B-5 time-optimal', 'ruckig, stop at waypoints'):
        entry = peers['methods'][label]
        assert entry['problems_breaking'] == {
            'velocity': 0,
            'acceleration': 0,
            'jerk': 0,
            'range': 0,
        }
    for label, entry in peers['methods'].items():
        if label != 'TOPP-RA':  # the others are rest-to-rest
            assert entry['end_state'] < 1e-9, label
    assert [goal['key'] for goal in peers['goals']][:3] == [
        'duration_median',
        'duration_worst',
        'violations',
    ]
    cost = peers['ranges_cost']
    assert 0 <= cost['time_optimal_without_ranges_leaving'] <= peers['problems']


def test_the_panda_table_has_seven_joints_and_keeps_every_limit(quick_results):
    _, results = quick_results
    panda = results['peers_panda']
    assert panda['joints'] == 7 and panda['problems'] == results['peers']['problems']
    entry = panda['methods']['5-B-5 time-optimal']
    assert sum(entry['problems_breaking'].values()) == 0
    assert entry['end_state'] < 1e-9
    for table in (results['peers'], panda):
        ours = table['methods']['5-B-5 time-optimal']['per_problem_ratio']
        ruckig = table['methods']['ruckig, stop at waypoints']['per_problem_ratio']
        # Listed exactly where ours lasts longer, with our duration over ruckig's.
        assert [entry['problem'] for entry in table['slower_than_ruckig']] == [
            index for index, (a, b) in enumerate(zip(ours, ruckig)) if a > b
        ]
        for entry in table['slower_than_ruckig']:
            index = entry['problem']
            assert entry['ratio'] == pytest.approx(ours[index] / ruckig[index], rel=1e-12)
        scaling = table['waypoint_scaling']
        assert scaling['ratio_100_to_10'] == pytest.approx(
            scaling['seconds_100_waypoints'] / scaling['seconds_10_waypoints']
        )
        assert [goal['key'] for goal in table['goals']][-1] == 'ratio_100_to_10_waypoints'


def test_a_quick_run_writes_its_page_beside_results_json(quick_results, bench_out):
    _, results = quick_results
    page = (bench_out / 'benchmarks.md').read_text(encoding='utf-8')
    assert ' '.join(page.split()).count(f"{results['machine']['cpu_count']} CPUs") == 1
    assert '**Quick mode**' in page
    for heading in (
        '## 1. Smoothness',
        '## 4. Time-optimal',
        '## 5. Planner node',
        '## 5d. Listening',
        '## 6. Simulation bridge',
    ):
        assert heading in page
    assert '| Panda | `cdr` |' in page and '| Panda: sim s / wall s |' in page
