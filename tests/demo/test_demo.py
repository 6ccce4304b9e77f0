"""``make demo`` in quick mode.

Real planner and bridge processes, real figures, the metrics document.
"""

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from demo_runs import alive, child_pids
from fivebfive_planner.client.waypoints_yaml import default_waypoints_path, load_waypoints
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_sim_bridge.demo.cli import QUICK_WAYPOINTS, main, parse_arguments
from fivebfive_sim_bridge.demo.experiment import Experiment
from fivebfive_sim_bridge.demo.methods import METHODS, QUICK_METHODS, common_times
from fivebfive_sim_bridge.demo.report import TABLE_COLUMNS
from fivebfive_sim_bridge.demo.robots import demo_robot
from PIL import Image

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
PLAN_KEYS = {
    'boundary_velocity',
    'boundary_acceleration',
    'boundary_velocity_max',
    'boundary_acceleration_max',
    'peak_velocity',
    'peak_acceleration',
    'peak_jerk',
    'peak_velocity_max',
    'peak_acceleration_max',
    'peak_jerk_max',
    'jerk_squared_integral',
    'jerk_ratio_to_minjerk',
    'max_acceleration_jump',
    'max_jerk_jump',
    'waypoint_error',
    'duration',
    'limit_fraction',
}
EXECUTION_KEYS = {
    'rms_error',
    'max_error',
    'peak_effort',
    'effort_squared_integral',
    'rms_error_max',
    'max_error_max',
    'peak_effort_max',
    'effort_squared_integral_total',
    'peak_effort_fraction',
    'samples',
    'window_s',
    'peak_effort_rate',
    'peak_effort_rate_max',
    'peak_effort_rate_joint',
}


def table_rows(text):
    """Header and rows of the metrics table in ``text``, as cells.

    Markdown's escaped pipes are kept whole.
    """
    lines = text[text.index('| method ') :].split('\n\n')[0].splitlines()
    lines = [line for line in lines if line.startswith('| ')]
    return [[cell.strip() for cell in re.split(r'(?<!\\)\|', line)[1:-1]] for line in lines]


def check_png(path):
    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    with Image.open(path) as image:
        image.load()
        assert image.width >= 600 and image.height >= 500, (path, image.size)
        pixels = np.asarray(image.convert('L'), dtype=float)
    # Drawn, not blank: plenty of non-white pixels.
    assert np.mean(pixels < 200) > 0.01, path


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_quick_demo_runs_the_processes_and_writes_the_metrics(quick_demo):
    assert quick_demo['status'] == 0, quick_demo['stdout']
    document = json.loads((quick_demo['out'] / 'metrics.json').read_text())
    assert document['simulated'] is True
    records = {record['key']: record for record in document['methods']}
    assert set(records) == {*QUICK_METHODS, 'minjerk'}
    times = np.array(document['waypoints']['times'])
    assert times.size == QUICK_WAYPOINTS and times[0] == 0
    for key in QUICK_METHODS:
        record = records[key]
        assert PLAN_KEYS <= set(record['plan'])
        assert record['plan']['duration'] == pytest.approx(times[-1], rel=1e-12)
        # Rest-to-rest methods at the common times: at or above the bound, within every limit.
        assert record['plan']['jerk_ratio_to_minjerk'] >= 1 - 1e-9
        assert max(record['plan']['limit_fraction'].values()) <= 1 + 1e-6
        assert EXECUTION_KEYS <= set(record['execution'])
        assert record['bridge_report']['completed'] is True
        # What came over DDS is the plan the core makes with the same settings.
        assert record['plan_match_rad'] < 1e-9
        assert record['planner_node']['method'] == METHODS[key].planner
        assert float(record['planner_node']['time_scale']) == pytest.approx(1.0, abs=1e-6)
        # The simulated arm follows a rest-to-rest plan closely and within its efforts.
        assert record['execution']['max_error_max'] < 0.005
        assert 0 < record['execution']['peak_effort_fraction'] <= 1
        assert record['execution']['samples'] > 100 * times[-1] * 0.9
    bound = records['minjerk']
    assert bound['plan']['jerk_ratio_to_minjerk'] == pytest.approx(1.0, rel=1e-12)
    assert bound['execution'] is None


@pytest.mark.slow
def test_quick_demo_writes_readable_figures_and_the_report(quick_demo):
    out = quick_demo['out']
    document = json.loads((out / 'metrics.json').read_text())
    expected = {
        'angle',
        'velocity',
        'acceleration',
        'jerk',
        'tool_path',
        'torques',
        'tracking_error',
    }
    assert set(document['figures']) == expected
    for name in document['figures'].values():
        check_png(out / name)
    report = (out / 'report.md').read_text()
    for name in document['figures'].values():
        assert f"]({name})" in report
    labels = [METHODS[key].label for key in (*QUICK_METHODS, 'minjerk')]
    # Markdown: one cell per column (the |v| of the header escaped), a row per method and the
    # bound.
    report_rows = table_rows(report)
    assert len({len(row) for row in report_rows}) == 1 and len(report_rows[0]) == len(
        TABLE_COLUMNS
    )
    assert [row[0] for row in report_rows[1:]] == labels
    # The same table reaches the terminal.
    assert [row[0] for row in table_rows(quick_demo['stdout'])[1:]] == labels
    assert '[demo] executing 5-B-5' in quick_demo['stdout']


@pytest.mark.slow
def test_quick_demo_leaves_no_child_process(quick_demo):
    assert quick_demo['children_after'] <= quick_demo['children_before']
    logs = quick_demo['out'] / 'logs'
    assert 'ready' in (logs / 'planner.log').read_text()
    assert 'ready' in (logs / 'bridge.log').read_text()


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_sigterm_stops_the_children(tmp_path):
    script = Path(sys.executable).parent / 'fivebfive_demo'
    process = subprocess.Popen(
        [str(script), '--quick', '--out', str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        children = set()
        while len(children) < 2:  # planner and bridge started
            assert process.poll() is None, process.stdout.read()
            assert time.monotonic() < deadline, "the demo never started its two processes"
            children = child_pids(process.pid)
            time.sleep(0.05)
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=30) == 128 + signal.SIGTERM
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    deadline = time.monotonic() + 5
    while any(alive(pid) for pid in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(pid) for pid in children)


@pytest.mark.slow
def test_python_m_runs_the_command_line():
    run = subprocess.run(
        [sys.executable, '-m', 'fivebfive_sim_bridge.demo', '--help'],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.startswith('usage: fivebfive_demo '), run.stdout
    assert "the paper's experiment" in run.stdout, run.stdout


def test_plan_only_with_a_users_file_without_times(tmp_path, capsys):
    path = tmp_path / 'mine.yaml'
    path.write_text(
        textwrap.dedent("""\
        name: my motion
        units: deg
        joint_names: [arm_joint_5, arm_joint_4, arm_joint_3, arm_joint_2, arm_joint_1]
        waypoints:
          - positions: [0, 30, -60, 90, 0]
          - positions: [20, 40, -80, 80, -30]
          - positions: [10, 20, -70, 100, -60]
          - positions: [0, 30, -60, 90, 0]
          - positions: [-10, 35, -50, 85, 30]
        """),
        encoding='utf-8',
    )
    out = tmp_path / 'out'
    assert (
        main(
            [
                '--plan-only',
                '--waypoints',
                str(path),
                '--methods',
                '5b5,bspline',
                '--out',
                str(out),
            ]
        )
        == 0
    )
    document = json.loads((out / 'metrics.json').read_text())
    assert document['simulated'] is False and document['waypoints']['file_times'] is None
    times = np.array(document['waypoints']['times'])
    assert times[0] == 0 and np.all(np.diff(times) > 0)
    records = {record['key']: record for record in document['methods']}
    assert set(records) == {'5b5', 'bspline', 'minjerk'}
    # Times assigned from the limits, as fast as the slowest method allows: it touches a limit.
    assert max(
        max(r['plan']['limit_fraction'].values()) for r in records.values()
    ) == pytest.approx(1, rel=1e-4)
    assert all(max(r['plan']['limit_fraction'].values()) <= 1 + 1e-6 for r in records.values())
    assert set(document['figures']) == {'angle', 'velocity', 'acceleration', 'jerk', 'tool_path'}
    check_png(out / 'tool_path.png')
    assert 'my motion' in (out / 'report.md').read_text()
    assert [row[0] for row in table_rows(capsys.readouterr().out)[1:]] == [
        '5-B-5',
        'B-spline',
        'min-jerk (bound)',
    ]


def test_common_times_stretch_every_method_to_the_slowest():
    taught = load_waypoints(default_waypoints_path())
    fast = taught.__class__(
        taught.joint_names, taught.times / 2, taught.positions, taught.labels, 'fast', 'test'
    )
    methods = [METHODS[key] for key in ('5b5', '353', 'bspline')]
    times, needed = common_times(fast, methods)
    assert needed['353'] == max(needed.values()) > 1
    np.testing.assert_allclose(times, fast.times * needed['353'], rtol=1e-5)
    limits = YOUBOT.limits
    for method in methods:
        usage = limits.usage(method.plan(times, taught.positions, limits=None))
        assert max(np.max(fraction) for fraction in usage) <= 1 + 1e-9


def test_bad_waypoint_file_exits_2_naming_the_line(tmp_path, capsys):
    path = tmp_path / 'bad.yaml'
    path.write_text(
        "joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]\n"
        "waypoints:\n  - positions: [0, 1, x, 0, 0]\n  - positions: [0, 1, 0, 0, 0]\n"
    )
    assert main(['--plan-only', '--waypoints', str(path), '--out', str(tmp_path / 'out')]) == 2
    assert (
        f"{path}:3: waypoints[0].positions[2]: must be a number, got 'x'"
        in capsys.readouterr().err
    )


def test_unknown_method_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        parse_arguments(['--methods', '5b5,quadratic'])
    assert exit_info.value.code == 2
    assert "unknown method(s) ['quadratic']" in capsys.readouterr().err


def test_a_method_that_cannot_plan_the_waypoints_is_named(tmp_path, capsys):
    path = tmp_path / 'three.yaml'
    path.write_text(
        "joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]\n"
        "waypoints:\n  - positions: [0, 1.9, -1.1, 0.2, 0]\n"
        "  - positions: [-0.9, 1.4, -1.0, 0.2, 0.4]\n"
        "  - positions: [-0.9, 1.5, -1.7, 0.8, 0.4]\n"
    )
    arguments = ['--plan-only', '--waypoints', str(path), '--out', str(tmp_path / 'out')]
    assert main(arguments) == 1
    assert (
        "3-5-3 cannot plan these waypoints: need at least 4 waypoints, got n=3"
        in capsys.readouterr().err
    )
    assert main(arguments + ['--methods', '5b5,bspline,minjerk']) == 0


def test_children_get_localhost_discovery_when_it_is_missing(monkeypatch, tmp_path):
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    before = dict(os.environ)
    # Nothing is started until entered.
    Experiment(tmp_path, demo_robot('youbot'), YOUBOT.candle_positions)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert {
        key: value for key, value in os.environ.items() if key != 'ROS_AUTOMATIC_DISCOVERY_RANGE'
    } == before
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')  # a stricter choice is kept
    Experiment(tmp_path, demo_robot('youbot'), YOUBOT.candle_positions)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'OFF'
