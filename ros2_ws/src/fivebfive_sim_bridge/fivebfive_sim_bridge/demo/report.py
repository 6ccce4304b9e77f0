"""The demo's report: the metrics table and its reading, metrics.json, report.md and figures.

:func:`method_record` is a method's entry of metrics.json, :func:`metrics_document` the whole of
it; :func:`metrics_table` and :func:`reading` put the figures in a table and in words;
:func:`write_figures` draws the paper's Fig. 5-10 (with :mod:`.plots`), :func:`write_report` and
:func:`write_metrics` write the files.
"""

import json
from pathlib import Path

import numpy as np

from . import plots
from .experiment import BRIDGE_VELOCITY_TOLERANCE, SETTLE_TIME
from .methods import BOUND, smoothness

PLOT_SAMPLES = 2000


TABLE_COLUMNS = (
    ('method', ''),
    ('start/end |v|', 'rad/s'),
    ('start/end |a|', 'rad/s²'),
    ('peak |v|', 'rad/s'),
    ('peak |a|', 'rad/s²'),
    ('peak |j|', 'rad/s³'),
    ('∫jerk² dt', 'rad²/s⁵'),
    ('÷ min-jerk', ''),
    ('track RMS', 'mrad'),
    ('track max', 'mrad'),
    ('peak |τ|', 'N·m'),
    ('peak |dτ/dt|', 'N·m/s'),
    ('∫τ² dt', 'N²m²s'),
    ('plan', 'ms'),
)


# Table entries below this are rounding noise of an exact zero (end states of rest-to-rest plans).
_ZERO = 1e-9


def _number(value):
    if value is None:
        return '–'
    if abs(value) < _ZERO:
        return '0'
    if abs(value) >= 1000 or abs(value) < 0.001:
        return f"{value:.2e}"
    return f"{value:.3g}"


def table_cells(record):
    """The table cells (strings) of a method's record (see :func:`method_record`)."""
    plan = record['plan']
    execution = record.get('execution') or {}
    cells = [
        record['label'],
        '/'.join(_number(v) for v in plan['boundary_velocity_max']),
        '/'.join(_number(v) for v in plan['boundary_acceleration_max']),
        _number(plan['peak_velocity_max']),
        _number(plan['peak_acceleration_max']),
        _number(plan['peak_jerk_max']),
        _number(plan['jerk_squared_integral']),
        f"{plan['jerk_ratio_to_minjerk']:.3f}",
        _number(1e3 * execution['rms_error_max']) if 'rms_error_max' in execution else '–',
        _number(1e3 * execution['max_error_max']) if 'max_error_max' in execution else '–',
        _number(execution.get('peak_effort_max')),
        _number(execution.get('peak_effort_rate_max')),
        _number(execution.get('effort_squared_integral_total')),
        _number(record['planning_time_ms']),
    ]
    return cells


def metrics_table(records, markdown=True):
    """The per-method table, the min-jerk bound included, columns aligned.

    Parameters
    ----------
    records : list of dict
    markdown : bool
        Escape the header's ``|`` (as in ``|v|``) so Markdown renders one cell per column; False
        for the terminal.

    Returns
    -------
    str
    """
    header = [f"{name} ({unit})" if unit else name for name, unit in TABLE_COLUMNS]
    if markdown:
        header = [cell.replace('|', '\\|') for cell in header]
    rows = [header, *(table_cells(record) for record in records)]
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]

    def line(cells):
        return (
            '| '
            + ' | '.join(
                cell.ljust(width) if i == 0 else cell.rjust(width)
                for i, (cell, width) in enumerate(zip(cells, widths))
            )
            + ' |'
        )

    rule = '|' + '|'.join('-' * (w + 1) + (':' if i else '-') for i, w in enumerate(widths)) + '|'
    return (
        '\n'.join([line(header), rule, *(line(row) for row in rows[1:])])
        + f"\n\nPeaks: largest over joints; 0: below {_ZERO:g}; –: not measured."
    )


def method_record(method, trajectory, planning_seconds, times, positions, bound_jerk, limits):
    """A method's entry of metrics.json before execution: settings, core figures, planning time.

    ``limits`` (core Limits) are the arm's, for the peak fraction of each.
    """
    return {
        'key': method.key,
        'label': method.label,
        'planner_parameters': method.parameters(),
        'plan': smoothness(trajectory, times, positions, bound_jerk, limits),
        'planning_time_ms': 1e3 * planning_seconds,
        'planning_time_source': 'core, in the demo process (best of 3)',
        'execution': None,
    }


def metrics_document(robot, taught, times, needed, records, simulated):
    """metrics.json's content before the figures: robot, waypoints, limits, mode and the records.

    Parameters
    ----------
    robot : DemoRobot
    taught : TaughtWaypoints
    times : ndarray, shape (n,)
        The common waypoint times every method used.
    needed : dict of str to float
        The stretch of the file's times each method needed (see ``methods.common_times``).
    records : list of dict
        :func:`method_record` entries, filled in by the execution when simulated.
    simulated : bool
        Whether the plans were executed on the simulated arm.

    Returns
    -------
    dict
    """
    limits = robot.limits
    return {
        'robot': robot.key,
        'waypoints': {
            'name': taught.name,
            'source': taught.source,
            'labels': list(taught.labels),
            'joint_names': list(taught.joint_names),
            'times': times.tolist(),
            'positions': taught.positions.tolist(),
            'file_times': None if taught.times is None else taught.times.tolist(),
            'time_stretch_needed': needed,
        },
        'limits': {
            'max_velocity': _listed(limits.max_velocity),
            'max_acceleration': _listed(limits.max_acceleration),
            'max_jerk': _listed(limits.max_jerk),
            'max_effort': robot.max_effort.tolist(),
        },
        'simulated': simulated,
        'methods': records,
    }


def _listed(values):
    return None if values is None else np.asarray(values, dtype=float).tolist()


def write_metrics(out, document):
    """metrics.json in ``out``: the document, indented, strict JSON (no NaN or infinity)."""
    with open(out / 'metrics.json', 'w', encoding='utf-8') as stream:
        json.dump(document, stream, indent=1, allow_nan=False)


def write_figures(out, robot, taught, times, trajectories, bound, recordings, labels):
    """The PNG figures of the paper's Fig. 5-10 (and the tracking error).

    Returns ``{name: path}``.
    """
    grid = np.linspace(times[0], times[-1], PLOT_SAMPLES)
    shown = dict(trajectories)
    shown.setdefault(BOUND.key, bound)
    files = {}
    for nu, (quantity, _) in plots.QUANTITIES.items():
        curves = {key: (grid, trajectory(grid, nu)) for key, trajectory in shown.items()}
        files[quantity] = plots.plot_joint_quantity(
            out / f"{quantity}.png",
            nu,
            curves,
            labels,
            taught.joint_names,
            times,
            waypoint_positions=taught.positions if nu == 0 else None,
        )
    planned_paths = {key: robot.tool_paths(trajectory(grid)) for key, trajectory in shown.items()}
    files['tool_path'] = plots.plot_tool_paths(
        out / 'tool_path.png',
        planned_paths,
        labels,
        robot.tool_paths(taught.positions),
        taught.labels,
        executed={key: r.tool_positions for key, r in recordings.items()},
    )
    if recordings:
        files['torques'] = plots.plot_joint_series(
            out / 'torques.png',
            {key: (r.state_times, r.state_efforts) for key, r in recordings.items()},
            labels,
            taught.joint_names,
            times,
            'torque',
            'N·m',
            title="Joint torques applied by the simulated arm's controller",
        )
        files['tracking_error'] = plots.plot_joint_series(
            out / 'tracking_error.png',
            {
                key: (r.state_times, 1e3 * (trajectories[key](r.state_times) - r.state_positions))
                for key, r in recordings.items()
            },
            labels,
            taught.joint_names,
            times,
            'planned − measured',
            'mrad',
            title="Tracking error of the simulated arm",
        )
    return files


def reading(records, robot):
    """A few sentences that read the table in plain words (only what the numbers say)."""
    compared = [r for r in records if r['key'] != BOUND.key]
    moving = [r for r in compared if max(r['plan']['boundary_velocity_max']) > _ZERO]
    resting = [r for r in compared if r not in moving]
    sentences = []
    if resting:
        sentences.append(f"{_names(resting)} start and end at rest (|v| = |a| = 0 at both ends).")
    for r in moving:
        start, stop = r['plan']['boundary_velocity_max']
        sentences.append(
            f"{r['label']} starts at {start:.3g} rad/s and stops from {stop:.3g} rad/s: the "
            "start–stop defect of the paper's Fig. 6."
        )
    if resting:
        ratios = ', '.join(
            f"{r['label']} {r['plan']['jerk_ratio_to_minjerk']:.3g}×" for r in resting
        )
        sentence = (
            "∫jerk² dt against the min-jerk bound (the least any rest-to-rest plan can have): "
            + ratios
        )
        if moving:
            sentence += f"; {_names(moving)} can go below 1× only because it does not come to rest"
        sentences.append(sentence + '.')
    executed = [r for r in records if r.get('execution')]
    if len(executed) > 1:

        def extremes(figure):
            ordered = sorted(executed, key=lambda r: r['execution'][figure])
            return ordered[0], ordered[-1]

        (calm, hard), (tight, loose) = extremes('peak_effort_max'), extremes('rms_error_max')
        sentences.append(
            f"On the simulated arm the peak torque ranges from "
            f"{calm['execution']['peak_effort_max']:.3g} N·m ({calm['label']}) to "
            f"{hard['execution']['peak_effort_max']:.3g} N·m ({hard['label']}), and the "
            f"RMS tracking error from {1e3 * tight['execution']['rms_error_max']:.3g} mrad "
            f"({tight['label']}) to {1e3 * loose['execution']['rms_error_max']:.3g} mrad "
            f"({loose['label']})."
        )
        calm, shock = extremes('peak_effort_rate_max')
        joint = shock['execution']['peak_effort_rate_joint']
        sentences.append(
            f"The fastest torque change, a shock, is {shock['label']}'s: "
            f"{shock['execution']['peak_effort_rate_max']:.3g} N·m/s on "
            f"{robot.joint_names[joint]}, where "
            f"{calm['label']} needs {calm['execution']['peak_effort_rate'][joint]:.3g} N·m/s."
        )
    return ' '.join(sentences)


def _names(records):
    return ', '.join(r['label'] for r in records)


MEASUREMENT_NOTES = (
    "Plan columns come from the core (`fivebfive_planner.core.metrics`) on the plan the planner "
    "node published (re-planned here with the same settings; the two agree to `plan_match_rad` in "
    "metrics.json). Tracking and torque columns come from the recorded `joint_states` (100 Hz of "
    "simulated time) over the motion and the {settle:g} s after it, tracking error against the "
    "plan itself; the bridge's own execution report (errors against its command, every 1 ms step) "
    "is in metrics.json as `bridge_report`. `plan`: the planner node's planning_time_ms (from its "
    "diagnostics)."
)


def write_report(out, robot, document, files, table):
    """report.md: the set-up, the table, its reading, notes and the figures."""
    waypoints = document['waypoints']
    records = document['methods']
    tool = robot.tool_paths(np.array(waypoints['positions']))
    how = (
        f"Executed on the simulated {robot.title}: planner node and PyBullet bridge as separate "
        "ROS processes."
        if document['simulated']
        else "Planned with the core only (`--plan-only`): no execution figures."
    )
    lines = [
        f"# fivebfive demo: {waypoints['name']}",
        '',
        f"Waypoints from `{waypoints['source']}`; every method uses the same times. {how}",
        '',
        '| waypoint | time (s) | '
        + ' | '.join(f"{name} (rad)" for name in waypoints['joint_names'])
        + ' | tool x, y, z (mm) |',
        '|---|---:|' + '---:|' * len(waypoints['joint_names']) + '---:|',
    ]
    for label, t, q, p in zip(
        waypoints['labels'], waypoints['times'], waypoints['positions'], tool
    ):
        lines.append(
            f"| {label} | {t:.3f} | "
            + ' | '.join(f"{v:.3f}" for v in q)
            + f" | {', '.join(f'{1e3 * c:.0f}' for c in p)} |"
        )
    stretched = {
        key: scale for key, scale in waypoints['time_stretch_needed'].items() if scale > 1
    }
    if stretched:
        lines += [
            '',
            "Stretch of the file's times each method needs to stay within the limits: "
            + ', '.join(f"{key} {scale:.3g}×" for key, scale in stretched.items())
            + " (all methods use the largest).",
        ]
    lines += [
        '',
        '## Metrics',
        '',
        table,
        '',
        reading(records, robot),
        '',
        MEASUREMENT_NOTES.format(settle=SETTLE_TIME),
        '',
    ]
    for record in records:
        if record.get('rejected'):
            rejection = record['rejected']
            lines.append(
                f"- {record['label']}: rejected by the {rejection['by']}: {rejection['reason']}"
            )
        if record.get('bridge_start_velocity_tolerance', 0) > BRIDGE_VELOCITY_TOLERANCE:
            lines.append(
                f"- {record['label']}: the bridge refuses to start or stop faster than "
                f"{BRIDGE_VELOCITY_TOLERANCE} rad/s (a jump); for this method its "
                f"start_velocity_tolerance was raised to "
                f"{record['bridge_start_velocity_tolerance']:.3g} rad/s so the jump could be "
                "executed and measured."
            )
    lines += ['', '## Figures', '']
    for name, path in files.items():
        lines += [f"### {name.replace('_', ' ')}", '', f"![{name}]({Path(path).name})", '']
    (out / 'report.md').write_text('\n'.join(lines), encoding='utf-8')
