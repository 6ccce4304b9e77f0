"""bench/report.py renders results.json into docs/benchmarks.md: machine and date once, each table.

A small results dict stands in for a benchmark run; the checks read the page as a user would (the
run line, the tables' rows and figures) and as the docs checks do (no table row broken by a stray
``|``).
"""

import importlib.util
from pathlib import Path

import pytest

BENCH_DIR = Path(__file__).resolve().parents[2] / 'bench'


def load_report():
    spec = importlib.util.spec_from_file_location('report', BENCH_DIR / 'report.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


report = load_report()

MACHINE = {
    'cpu_model': 'Example CPU 9000',
    'cpu_count': 2,
    'cpus_usable': 2,
    'python': '3.11.7',
    'numpy': '2.4.6',
    'scipy': '1.17.1',
    'git_commit': '0123456789abcdef0123',
    'git_dirty': False,
}


def timing(median):
    return {'median': median, 'min': median * 0.9, 'max': median * 1.2, 'repeats': 3}


def small_results(mode='full'):
    return {
        'mode': mode,
        'started': '2031-04-05T06:07:08+00:00',
        'finished': '2031-04-05T06:17:08+00:00',
        'machine': dict(MACHINE),
        'goals': [
            {
                'key': 'speed_ratio',
                'name': 'planning speed 5-B-5 / scipy <= 1.0',
                'value': 0.365,
                'threshold': 1.0,
                'unit': '',
                'status': 'PASS',
            },
            {
                'key': 'optimisation_time_d5',
                'name': 'optimisation (degree 5) <= 50 ms',
                'value': 0.0015,
                'threshold': 0.05,
                'unit': 's',
                'status': 'PASS',
            },
        ],
        'speed': {
            'waypoints': 10,
            'joints': 5,
            'duration_s': 10.0,
            'sample_period_s': 0.001,
            'samples': 10_001,
            'repeats': 300,
            'calls': {'5-B-5': 'plan_5b5(t, q).sample(0.001)', 'scipy': 'make_interp_spline'},
            'seconds': {
                phase: {'5-B-5': timing(0.00096), 'scipy': timing(0.00263)}
                for phase in ('fit', 'sample', 'total')
            },
            'ratio': 0.365,
        },
        'sim_bridge': {
            'robots': {
                key: {
                    'title': title,
                    'simulator_only': {'real_time_factor': timing(simulator)},
                    'arrangements': {
                        'single': {
                            'real_time_factor': timing(bridge),
                            'states_published': 1001,
                            'states_received_min': 1001,
                            'client_lag_s_max': 0.27,
                        },
                    },
                }
                for key, title, simulator, bridge in (
                    ('youbot', 'youBot', 66.7, 39.0),
                    ('panda', 'Panda', 50.0, 30.0),
                )
            },
            'real_time': {'real_time_factor': 1.00000, 'wall_s': 60.0},
        },
    }


def prose(page):
    """The page with every run of whitespace one space: sentences whatever the line wrapping."""
    return ' '.join(page.split())


def table_rows(page, heading):
    """The rows of the first table under ``heading``, as lists of cells (header row first)."""
    lines = page.split(f"\n{heading}\n", 1)[1].splitlines()
    start = next(index for index, line in enumerate(lines) if line.startswith('|'))
    rows = []
    for line in lines[start:]:
        if not line.startswith('|'):
            break
        cells = [cell.strip() for cell in line.replace('\\|', '/').strip('|').split('|')]
        rows.append(cells)
    return [rows[0]] + rows[2:]


def test_the_page_names_machine_commit_and_date_once():
    page = report.render(small_results())
    assert page.startswith('# Benchmarks\n')
    assert prose(page).count('Example CPU 9000, 2 CPUs (2 usable)') == 1
    assert prose(page).count('2031-04-05 06:07 UTC') == 1
    assert 'commit 0123456789ab.' in prose(page)
    assert 'Quick mode' not in page


def test_local_changes_and_quick_mode_are_said():
    results = small_results(mode='quick')
    results['machine']['git_dirty'] = True
    page = prose(report.render(results))
    assert 'commit 0123456789ab with local changes' in page
    assert '**Quick mode**' in page and 'figures mean nothing' in page


def test_each_table_holds_its_figures():
    page = report.render(small_results())
    goals = table_rows(page, '## Goals of the core')
    assert goals[1:] == [
        ['planning speed 5-B-5 / scipy <= 1.0', '0.365', 'PASS'],
        ['optimisation (degree 5) <= 50 ms', '1.5 ms', 'PASS'],
    ]
    speed = table_rows(page, '## 2. Planning speed against scipy')
    calls = [row[0] for row in speed[1:]]
    assert calls == ['`plan_5b5(t, q).sample(0.001)`', '`make_interp_spline`']
    assert speed[1][-1] == '0.96 (0.864–1.15)'
    assert '5-B-5 / scipy (fit + sampling, medians): **0.365**.' in prose(page)
    bridge = table_rows(page, '## 6. Simulation bridge in fast mode')
    # Each arm's columns side by side; the ratio is to that arm's simulator alone of the same run.
    assert bridge[0][1] == 'youBot: sim s / wall s' and bridge[0][5] == 'Panda: sim s / wall s'
    assert bridge[1] == [
        '`SingleThreadedExecutor`',
        '39.0 (35.1–46.8)',
        f"{39.0 / 66.7:.2f}",
        '1001/1001',
        '0.27 s',
        '30.0 (27.0–36.0)',
        f"{30.0 / 50.0:.2f}",
        '1001/1001',
        '0.27 s',
    ]
    assert bridge[2][:3] == ['simulator alone', '66.7 (60.0–80.0)', '1']
    assert bridge[2][5:7] == ['50.0 (45.0–60.0)', '1']
    assert "The youBot's `real_time_factor` 1.0 over 60.0 s: achieved 1.00000." in prose(page)


def test_missing_results_leave_their_tables_out():
    page = report.render(small_results())
    for heading in ('## 1. Smoothness', '## 4. Time-optimal', '## 5. Planner node'):
        assert heading not in page


def test_every_table_row_has_its_headers_cell_count():
    page = report.render(small_results())
    headings = [line for line in page.splitlines() if line.startswith('## ')]
    assert len(headings) == 3
    for heading in headings:
        rows = table_rows(page, heading)
        assert {len(row) for row in rows} == {len(rows[0])}, heading


def test_prose_is_wrapped_like_the_other_pages_and_tables_are_not():
    page = report.render(small_results())
    for line in page.splitlines():
        assert len(line) <= 99 or line.startswith('|'), line


def test_write_page_writes_the_rendered_page(tmp_path):
    path = report.write_page(small_results(), tmp_path / 'docs' / 'benchmarks.md')
    assert path.read_text(encoding='utf-8') == report.render(small_results())


@pytest.mark.parametrize('key', ['mode', 'started', 'machine'])
def test_a_results_dict_without_its_run_facts_is_refused(key):
    results = small_results()
    del results[key]
    with pytest.raises(KeyError, match=key):
        report.render(results)
