"""``docs/benchmarks.md`` from ``results.json``: the one page that holds the benchmark's figures.

:func:`render` turns the results dict that ``run_bench.py`` writes into markdown; the machine and
the date appear once, at the top. Tables whose results are missing are left out, so a partial
results dict renders too. Other pages link here instead of copying figures.
"""

import datetime
import textwrap

PAGE_INTRO = (
    "Written by `make bench` from `bench_output/results.json` (`bench/report.py`); how each "
    "measures: `bench/*.py`."
)
QUICK_WARNING = (
    "**Quick mode** (`--quick`): one pass on small sizes that proves the benchmark runs; its "
    "figures mean nothing. `make bench` writes the full run."
)
ARRANGEMENT_LABELS = {
    'single': "`SingleThreadedExecutor`",
    'multi-2': "`MultiThreadedExecutor`, 2 threads",
    'multi-4': "`MultiThreadedExecutor`, 4 threads",
    'multi-4-switch-0.0005': "4 threads, switch interval 0.5 ms",
    'separate': "an executor and thread per node",
}
# Short names of table 4's goals, for table 4b.
PEER_GOALS = {
    'duration_median': 'median',
    'duration_worst': 'worst',
    'violations': 'violations',
    'slower_than_ruckig': 'slower than ruckig',
    'time_10_waypoints': '10 waypoints',
    'ratio_100_to_10_waypoints': '100 / 10 waypoints',
}
NODE_PATHS = {'cdr': "`cdr`", 'message': "`message`", 'naive': "naive loop"}


def render(results):
    """The markdown page for a results dict (as ``run_bench.main`` writes to results.json).

    Parameters
    ----------
    results : dict
        At least ``mode``, ``started`` and ``machine`` (``cpu_model``, ``cpu_count``,
        ``cpus_usable``, ``python``, ``numpy``, ``scipy``, ``git_commit``, ``git_dirty``); any of
        ``goals``, ``smoothness``, ``speed``, ``scaling``, ``peers``, ``planner_node``,
        ``planner_burst``, ``planner_replan``, ``planner_listening``, ``sim_bridge`` add their
        tables.

    Returns
    -------
    str
        The page, ending with a newline.
    """
    sections = [
        "# Benchmarks",
        "[Back to the README](../README.md)",
        PAGE_INTRO,
        _run_line(results),
    ]
    if results['mode'] == 'quick':
        sections.append(QUICK_WARNING)
    for key, section in _SECTIONS:
        if key in results:
            sections.append(section(results[key]))
    blocks = '\n\n'.join(sections).split('\n\n')
    return '\n\n'.join(_wrapped(block) for block in blocks) + '\n'


def write_page(results, path):
    """Write :func:`render` of ``results`` to ``path`` (a pathlib.Path); return the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(results), encoding='utf-8')
    return path


def _wrapped(block):
    """A prose paragraph wrapped at 99 columns, like the other pages; headings and tables kept."""
    if block.startswith(('#', '|')):
        return block
    return textwrap.fill(block, width=99, break_long_words=False, break_on_hyphens=False)


def _run_line(results):
    machine = results['machine']
    started = datetime.datetime.fromisoformat(results['started'])
    commit = machine['git_commit'][:12] or 'unknown'
    if machine['git_dirty']:
        commit += ' with local changes'
    return (
        f"**Run:** {results['mode']} mode, {started:%Y-%m-%d %H:%M} UTC, commit {commit}. "
        f"**Machine:** {machine['cpu_model']}, {machine['cpu_count']} CPUs "
        f"({machine['cpus_usable']} usable), Python {machine['python']}, "
        f"numpy {machine['numpy']}, scipy {machine['scipy']}."
    )


def _table(headers, rows):
    lines = ['| ' + ' | '.join(headers) + ' |', '|' + ' --- |' * len(headers)]
    lines += ['| ' + ' | '.join(str(cell) for cell in row) + ' |' for row in rows]
    return '\n'.join(lines)


def _ms(seconds):
    return f"{seconds * 1e3:.3g}"


def _us(seconds):
    return f"{seconds * 1e6:.3g}"


def _spread_ms(summary):
    """``median (min–max)`` of a timing summary in seconds, as ms."""
    return f"{_ms(summary['median'])} ({_ms(summary['min'])}–{_ms(summary['max'])})"


def _goals(goals):
    rows = [
        [
            goal['name'],
            f"{goal['value'] * 1e3:.3g} ms" if goal['unit'] == 's' else f"{goal['value']:.3f}",
            goal['status'],
        ]
        for goal in goals
    ]
    return "## Goals of the core\n\n" + _table(['goal', 'value', 'status'], rows)


def _smoothness(smoothness):
    times = smoothness['planning_time']
    rows = [
        [
            label,
            f"{entry['ratio']['median']:.3f}",
            f"{entry['ratio']['worst']:.3f}",
            _ms(times[label]['median']),
        ]
        for label, entry in smoothness['methods'].items()
    ]
    low, high = smoothness['waypoints_per_problem']
    return (
        "## 1. Smoothness against the min-jerk bound\n\n"
        f"{smoothness['problems']} random youBot problems (seed {smoothness['seed']}, "
        f"{low}–{high} waypoints); ∫‖q‴‖² dt over the min-jerk bound's, and the median planning "
        "time of 10-waypoint problems.\n\n"
        + _table(['method', 'ratio median', 'ratio worst', 'planning ms'], rows)
    )


def _speed(speed):
    seconds = speed['seconds']
    rows = [
        [f"`{speed['calls'][name]}`"]
        + [_spread_ms(seconds[phase][name]) for phase in ('fit', 'sample', 'total')]
        for name in ('5-B-5', 'scipy')
    ]
    return (
        "## 2. Planning speed against scipy\n\n"
        f"Fit and q, q̇, q̈ at {1 / speed['sample_period_s']:.0f} Hz over "
        f"{speed['duration_s']:g} s ({speed['samples']} samples), {speed['waypoints']} "
        f"waypoints × {speed['joints']} joints; ms, median (min–max) of {speed['repeats']} "
        "interleaved repeats.\n\n"
        + _table(['call', 'fit', 'sampling', 'fit + sampling'], rows)
        + f"\n\n5-B-5 / scipy (fit + sampling, medians): **{speed['ratio']:.3f}**."
    )


def _scaling(scaling):
    rows = [
        [row['waypoints'], row['samples']]
        + [
            f"{_us(row['per_waypoint'][phase]['5-B-5'])} / "
            f"{_us(row['per_waypoint'][phase]['scipy'])}"
            for phase in ('fit', 'sample', 'total')
        ]
        for row in scaling['rows']
    ]
    return (
        "## 3. Scaling with the number of waypoints\n\n"
        f"µs per waypoint, 5-B-5 / scipy, {scaling['samples_per_interval']} samples per "
        "interval.\n\n"
        + _table(['waypoints', 'samples', 'fit', 'sampling', 'fit + sampling'], rows)
    )


def _peers(
    peers, heading="4. Time-optimal timing against TOPP-RA and ruckig: the youBot", details=True
):
    rows = []
    for label, entry in peers['methods'].items():
        breaking = entry['problems_breaking']
        ratio = entry['duration_ratio']
        ten = entry['seconds_10_waypoints']
        rows.append(
            [
                label,
                f"{ratio['median']:.3f} / {ratio['worst']:.3f}",
                f"{breaking['velocity']} {breaking['acceleration']} {breaking['jerk']} / "
                f"{breaking['range']}",
                f"{entry['end_state']:.2g}",
                f"{entry['jerk_cost_median']:.2g}",
                _ms(entry['seconds_median']) + (f" ({_ms(ten)})" if ten is not None else ''),
            ]
        )
    cost = peers['ranges_cost']
    if details:
        goals = '; '.join(
            f"{goal['name']}: {_goal_value(goal)} {goal['status']}" for goal in peers['goals']
        )
    else:  # the goals of table 4, by short name; table 4's names carry the scaling's times
        goals = '; '.join(
            f"{PEER_GOALS.get(goal['key'], goal['name'])} {_goal_value(goal)}"
            + (
                f" ({_ms(peers['waypoint_scaling']['seconds_100_waypoints'])} ms / "
                f"{_ms(peers['waypoint_scaling']['seconds_10_waypoints'])} ms)"
                if goal['key'] == 'ratio_100_to_10_waypoints'
                else ''
            )
            + f" {goal['status']}"
            for goal in peers['goals']
        )
    slower = ', '.join(
        f"{entry['problem']} ×{entry['ratio']:.3f}"
        for entry in peers.get('slower_than_ruckig', [])
    )
    intro = (
        f"{peers['problems']} problems (seed {peers['seed']}), {peers.get('joints', 5)} joints, "
        f"{peers.get('robot', 'youBot')} limits and ranges"
    )
    if details:
        intro += (
            f", violations counted on {peers['sample_rate_hz']:g} Hz samples. Compute: ms, median "
            "of all (of the 10-waypoint problems)"
        )
    table = _table(
        [
            'method',
            "T / TOPP-RA's, median / worst",
            'breaking v a j / ranges',
            'end \\|v\\|, \\|a\\|',
            '∫‖j‖²·T⁵ median',
            'compute ms',
        ],
        rows,
    )
    ranges = (
        "\n\nKeeping the ranges, time-optimal: duration ×"
        f"{cost['time_optimal_duration_ratio']['median']:.3f} (worst "
        f"×{cost['time_optimal_duration_ratio']['worst']:.3f}), ∫‖j‖²·T⁵ "
        f"×{cost['time_optimal_jerk_cost_ratio']['median']:.3g}; without them "
        f"{cost['time_optimal_without_ranges_leaving']} of {peers['problems']} plans leave the "
        f"ranges. Given times: {cost['given_times_leaving']} of {peers['problems']} default plans "
        f"leave them, kept at ∫‖j‖² ×{cost['given_times_jerk_ratio']['median']:.3g} (worst "
        f"×{cost['given_times_jerk_ratio']['worst']:.3g})."
        if details
        else ''
    )
    return (
        f"## {heading}\n\n{intro}.\n\n{table}{ranges}\n\n"
        f"Slower than ruckig stopping at every waypoint: {slower or 'none'}."
        f"\n\nGoals{'' if details else ' (as in 4)'}: {goals}."
    )


def _goal_value(goal):
    if goal['key'] == 'time_10_waypoints':  # seconds
        return f"{goal['value'] * 1e3:.3g} ms"
    return f"{goal['value']:.3g}"


def _peers_panda(peers):
    return _peers(peers, "4b. The same on the Panda", details=False)


def _planner_node(node):
    rows = [
        [
            arm['title'] if path == 'cdr' else '',
            NODE_PATHS[path],
            f"{arm[f'callback_{path}_ms']:.3g}",
            f"{arm[f'plan_and_sample_{path}_ms']:.3g}",
            f"{arm[f'shared_callback_{path}_ms']:.3g}",
            f"{arm[f'build_{path}_ms']:.3g}",
            f"{arm[f'publish_{path}_ms']:.3g}",
        ]
        for arm in node['robots'].values()
        for path in NODE_PATHS
    ]
    points = ', '.join(f"{arm['title']} {arm['points']}" for arm in node['robots'].values())
    ratios = '; '.join(
        f"{arm['title']} **{arm['ratio_to_naive']:.3f}** ({arm['shared_ratio_to_naive']:.3f}), "
        f"{arm['acceptance_check_ms']:.3g} ms"
        for arm in node['robots'].values()
    )
    return (
        "## 5. Planner node: receipt to publish\n\n"
        f"10 s plans ({points} points), median of {node['repeats']} requests per arm and path, "
        "all taking turns; ms from receipt to `publish()`, alone and on one executor with the "
        "others; *plan*: plan, sample, acceptance check.\n\n"
        + _table(['arm', 'path', 'alone', 'plan', 'shared', 'build', '`publish()`'], rows)
        + f"\n\n`cdr` / naive alone (one executor), the acceptance check: {ratios}."
    )


def _planner_burst(bursts):
    rows = [
        [
            f"{float(period):g} s",
            burst['sent'],
            burst['statuses'],
            burst['planned'],
            burst['superseded'],
            burst['rejected'],
            burst['plans_received'],
            f"{burst['to_last_status_s']:.3g} s",
            f"{burst['one_at_a_time_s']:.3g} s",
        ]
        for period, burst in bursts.items()
    ]
    return (
        "## 5b. Planner node: bursts of requests\n\n"
        "Back-to-back 10-waypoint requests to one planner, its client in the same "
        "`SingleThreadedExecutor`; baseline: the median single request, each awaited, times the "
        "count.\n\n"
        + _table(
            [
                '`sample_period`',
                'sent',
                'statuses',
                'planned',
                'superseded',
                'rejected',
                'plans',
                'last status',
                'one at a time',
            ],
            rows,
        )
    )


def _planner_replan(replan):
    labels = {'sim': "simulated time (`publish_clock`)", 'clock': "node clock"}
    rows = []
    for stamps, entry in replan.items():
        row = [labels.get(stamps, stamps), f"{entry['accepted']} of {entry['count']}"]
        if entry['accepted']:  # the figures are the accepted takeovers'
            row += [
                f"{entry['takeover_delay_s']:.3f} s",
                f"{entry['velocity_step_at_switch']:.2f} "
                f"({entry['worst_velocity_step_at_switch']:.2f})",
                f"{entry['velocity_step_before']:.2f}",
                f"{entry['position_step_at_switch']:.2f}",
            ]
        else:
            row += [''] * 4
        rows.append(row)
    return (
        "## 5c. Replanning at full speed\n\n"
        "Planner, real-time bridge and client on one `SingleThreadedExecutor`; a request sends "
        "joint 1 back near its velocity limit. Steps between `joint_states` at the switch (*v "
        "before*: before it): velocity over `max_acceleration` × 10 ms, position over "
        "`max_velocity` × 10 ms; medians.\n\n"
        + _table(
            ['stamps', 'taken over', 'delay', 'v step (worst)', 'v before', 'q step'],
            rows,
        )
    )


def _planner_listening(listening):
    rows = [
        [label, f"{listening[key]['cpu_percent']:.2f} %", f"{listening[key]['achieved_rate']:.0f}"]
        for key, label in (
            ('planner_alone', "`planner_node`, no `joint_states`"),
            ('planner_beside_driver', "`planner_node` beside the driver"),
            ('baseline_beside_driver', "baseline: an executor takes every message"),
        )
    ]
    goal = listening['goal']
    return (
        "## 5d. Listening: an idle planner beside a driver\n\n"
        f"Process CPU time over {listening['window_s']:g} s, nothing planned, without and then "
        f"with `joint_states` from another process at {listening['rate_hz']:g} Hz; the baseline: "
        "a node of the same QoS whose executor takes every message.\n\n"
        + _table(['listener', 'CPU of one core', 'states/s sent'], rows)
        + f"\n\n{goal['status']}: {goal['name']} ({goal['value']:.2f} %)."
    )


def _sim_bridge(bridge):
    arms = list(bridge['robots'].values())
    headers = ['arrangement']
    for arm in arms:
        headers += [f"{arm['title']}: sim s / wall s", '÷ sim', 'states', 'lag']
    rows = []
    for key in arms[0]['arrangements']:
        row = [ARRANGEMENT_LABELS.get(key, key)]
        for arm in arms:
            entry = arm['arrangements'][key]
            factor = entry['real_time_factor']
            row += [
                f"{factor['median']:.1f} ({factor['min']:.1f}–{factor['max']:.1f})",
                f"{factor['median'] / arm['simulator_only']['real_time_factor']['median']:.2f}",
                f"{entry['states_received_min']}/{entry['states_published']}",
                f"{entry['client_lag_s_max']:.2f} s",
            ]
        rows.append(row)
    row = ["simulator alone"]
    for arm in arms:
        simulator = arm['simulator_only']['real_time_factor']
        row += [f"{simulator['median']:.1f} ({simulator['min']:.1f}–{simulator['max']:.1f})", '1']
        row += ['', '']
    rows.append(row)
    pace = bridge['real_time']
    kit = bridge.get('kit')
    kit_line = ''
    if kit is not None:
        lags = ', '.join(f"{name} {entry['lag_s']:.2f} s" for name, entry in kit['lags'].items())
        kit_line = (
            f"\n\nThe test kit's client (its own executor and thread, draining its subscription) "
            f"behind the youBot's motion: {lags}; {kit['goal']['status']} (goal: "
            f"{kit['goal']['threshold']:g} s in each)."
        )
    return (
        "## 6. Simulation bridge in fast mode\n\n"
        "Simulated s per wall s of a motion, the planner and a keep-all client in the process "
        "(from DDS source timestamps), median (min–max); *÷ sim*: over the simulator alone; "
        "*states*: the motion's states the client got; *lag*: from the motion's end to its last "
        "(worst run).\n\n"
        + _table(headers, rows)
        + f"\n\nThe youBot's `real_time_factor` 1.0 over {pace['wall_s']:.1f} s: achieved "
        f"{pace['real_time_factor']:.5f}." + kit_line
    )


_SECTIONS = (
    ('goals', _goals),
    ('smoothness', _smoothness),
    ('speed', _speed),
    ('scaling', _scaling),
    ('peers', _peers),
    ('peers_panda', _peers_panda),
    ('planner_node', _planner_node),
    ('planner_burst', _planner_burst),
    ('planner_replan', _planner_replan),
    ('planner_listening', _planner_listening),
    ('sim_bridge', _sim_bridge),
)
