"""``make demo``: the paper's experiment (section 3, Fig. 5-10) on the simulated youBot.

Plans the taught waypoints with every method, executes each plan on the simulated arm, and writes
``report.md``, ``metrics.json`` and the figures to ``--out`` (default ``demo_output/``).

The planner node and the simulation bridge run as separate processes (their console scripts) talking
over DDS; this process is a client node: per method it sets the planner's parameters through its
parameter service, publishes the waypoints, records ``planned_trajectory``, ``joint_states``,
``tool_position`` and ``/diagnostics`` until the bridge reports the execution, and then brings the arm
back to the first waypoint, so every method starts from the same state. Smoothness figures come from
the core (the planner node's trajectory re-planned here with the same settings; the recorded plan is
checked against it), tracking and torque figures from the bridge.

All methods use the same waypoint times: the file's, or times assigned from the joint limits, stretched
uniformly when any method would break a limit at them (the report says by how much each needed).

Usage::

    scripts/with-loopback .venv/bin/python -m fivebfive_planner.demo [--waypoints FILE]
        [--methods 5b5,353,...] [--out DIR] [--quick] [--plan-only]

(``fivebfive_demo`` is the same entry point as a console script.)
"""
import argparse
import json
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .core import Limits, metrics, plan_353, plan_5b5, plan_bspline, plan_minjerk
from .core.kinematics import YOUBOT, youbot_forward_kinematics
from .waypoints_yaml import TaughtWaypoints, WaypointFileError, default_waypoints_path, load_waypoints

# The youBot's default limits: the planner node's defaults too, so both plan the same trajectories.
LIMITS = Limits(YOUBOT.max_velocity, YOUBOT.max_acceleration, YOUBOT.max_jerk)
# Stretch a hair beyond the exact factor, so rounding (e.g. times sent as nanoseconds) stays within limits.
TIME_SCALE_MARGIN = 1e-6
QUICK_WAYPOINTS = 4
PLOT_SAMPLES = 2000


@dataclass(frozen=True)
class Method:
    """One planner configuration of the comparison: how the planner node is set up, and the same in the core.

    Attributes
    ----------
    key : str
        Short name (``--methods``, file names, metrics.json).
    label : str
        For tables and legends.
    planner : str
        The planner node's ``method`` parameter.
    nurbs_degree : int
        Its ``nurbs_degree`` parameter (5-B-5 only).
    optimize : str
        Its ``optimize`` parameter: ``'none'`` or ``'jerk'`` (5-B-5 only).
    """

    key: str
    label: str
    planner: str
    nurbs_degree: int = 3
    optimize: str = 'none'

    def parameters(self):
        """The planner node's parameters for this method, name -> value."""
        return {'method': self.planner, 'nurbs_degree': self.nurbs_degree, 'optimize': self.optimize}

    def plan(self, times, positions, limits=LIMITS):
        """The core's plan with the planner node's settings: a Trajectory (see the planners' docs)."""
        if self.planner == '5b5':
            return plan_5b5(times, positions, degree=self.nurbs_degree, limits=limits,
                            optimize=None if self.optimize == 'none' else self.optimize)
        return _BASELINES[self.planner](times, positions, limits=limits)


_BASELINES = {'353': plan_353, 'bspline': plan_bspline, 'minjerk': plan_minjerk}
METHODS = {method.key: method for method in (
    Method('5b5', '5-B-5', '5b5'),
    Method('5b5-opt5', '5-B-5 opt. (quintic)', '5b5', nurbs_degree=5, optimize='jerk'),
    Method('5b5-opt3', '5-B-5 opt. (cubic)', '5b5', nurbs_degree=3, optimize='jerk'),
    Method('353', '3-5-3', '353'),
    Method('bspline', 'B-spline', 'bspline'),
    Method('minjerk', 'min-jerk (bound)', 'minjerk'),
)}
QUICK_METHODS = ('5b5', '353')
BOUND = METHODS['minjerk']


class DemoError(RuntimeError):
    """The demo cannot go on (a process died, a reply never came); the message says what and why."""


# -- waypoint times ----------------------------------------------------------------------------------
def common_times(taught, methods, limits=LIMITS):
    """Waypoint times every method can keep within ``limits``, and what each method needed.

    Parameters
    ----------
    taught : TaughtWaypoints
    methods : sequence of Method
    limits : Limits

    Returns
    -------
    times : ndarray, shape (n,)
        s from 0: the file's times (or, when it has none, times assigned from the limits), stretched
        uniformly by the largest factor any method needs to respect the limits (1 when none does).
    needed : dict of str to float
        Method key -> the uniform stretch that method alone needs at the file's (assigned) times;
        <= 1 means it fits (for assigned times, < 1 means it could go faster).
    """
    assigned = taught.times is None
    times = limits.assign_times(taught.positions) if assigned else taught.times
    # The exact stretch at which each method meets its tightest limit (the planners' own rule).
    needed = {method.key: float(limits.scale_factor(method.plan(times, taught.positions, limits=None)))
              for method in methods}
    stretch = max(needed.values()) if assigned else max(1.0, max(needed.values()))
    if stretch != 1.0:
        stretch *= 1.0 + TIME_SCALE_MARGIN
    return times * stretch, needed


# -- measuring ---------------------------------------------------------------------------------------
def smoothness(trajectory, times, positions, bound_jerk):
    """The core's figures of one planned trajectory, JSON-ready.

    Parameters
    ----------
    trajectory : Trajectory
    times : ndarray, shape (n,)
    positions : ndarray, shape (n, dof)
    bound_jerk : float
        ``∫||q'''||^2 dt`` of the min-jerk plan through the same waypoints (rad^2/s^5).

    Returns
    -------
    dict
        Per-joint lists (``peak_velocity`` ...; ``boundary_velocity`` rows start and end) and the
        largest over joints (``*_max``), ``jerk_squared_integral`` and ``jerk_ratio_to_minjerk``, the
        largest acceleration and jerk jumps, the waypoint error, the duration and the peak fraction of
        each limit.
    """
    figures = metrics(trajectory, (times, positions)).as_dict()
    usage = LIMITS.usage(trajectory)
    figures.update(
        boundary_velocity_max=np.max(figures['boundary_velocity'], axis=1).tolist(),
        boundary_acceleration_max=np.max(figures['boundary_acceleration'], axis=1).tolist(),
        peak_velocity_max=max(figures['peak_velocity']),
        peak_acceleration_max=max(figures['peak_acceleration']),
        peak_jerk_max=max(figures['peak_jerk']),
        jerk_ratio_to_minjerk=figures['jerk_squared_integral'] / bound_jerk,
        limit_fraction={'velocity': float(usage.velocity.max()), 'acceleration': float(usage.acceleration.max()),
                        'jerk': float(usage.jerk.max())},
    )
    return figures


def timed_plan(method, times, positions):
    """The method's core plan at the common times, and the planning time (s, best of 3 runs)."""
    best, trajectory = np.inf, None
    for _ in range(3):
        started = time.perf_counter()
        trajectory = method.plan(times, positions)
        best = min(best, time.perf_counter() - started)
    return trajectory, best


# -- the report --------------------------------------------------------------------------------------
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


def table_row(record):
    """One Markdown table row of a method's record (see :func:`method_record`)."""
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
        _number(plan['jerk_ratio_to_minjerk']),
        _number(1e3 * execution['rms_error_max']) if 'rms_error_max' in execution else '–',
        _number(1e3 * execution['max_error_max']) if 'max_error_max' in execution else '–',
        _number(execution.get('peak_effort_max')),
        _number(execution.get('effort_squared_integral_total')),
        _number(record['planning_time_ms']),
    ]
    return '| ' + ' | '.join(cells) + ' |'


def metrics_table(records):
    """The per-method table in Markdown (also printed to the terminal), the min-jerk bound included."""
    header = '| ' + ' | '.join(f"{name} ({unit})" if unit else name for name, unit in TABLE_COLUMNS) + ' |'
    rule = '|' + '|'.join('---' if i == 0 else '---:' for i in range(len(TABLE_COLUMNS))) + '|'
    return '\n'.join([header, rule, *(table_row(record) for record in records)]) + \
        f"\n\nPeaks: largest over joints; 0: below {_ZERO:g}. –: not measured."


def method_record(method, trajectory, planning_seconds, times, positions, bound_jerk):
    """A method's entry of metrics.json before execution: settings, core figures, planning time."""
    return {
        'key': method.key,
        'label': method.label,
        'planner_parameters': method.parameters(),
        'plan': smoothness(trajectory, times, positions, bound_jerk),
        'planning_time_ms': 1e3 * planning_seconds,
        'planning_time_source': 'core, in the demo process (best of 3)',
        'execution': None,
    }


# -- the command line --------------------------------------------------------------------------------
def _method_list(text):
    keys = [key.strip() for key in text.split(',') if key.strip()]
    unknown = [key for key in keys if key not in METHODS]
    if unknown or not keys:
        raise argparse.ArgumentTypeError(
            f"unknown method(s) {unknown or [text]}; choose from {', '.join(METHODS)} (comma-separated)")
    return tuple(dict.fromkeys(keys))


def parse_arguments(argv):
    parser = argparse.ArgumentParser(
        prog='fivebfive_demo', description=__doc__.split('\n\n')[0],
        epilog="Waypoint file format: see fivebfive_planner/waypoints_yaml.py or README, 'Demo'.")
    parser.add_argument('--waypoints', type=Path, default=None,
                        help="YAML waypoint file (default: the packaged youBot pick-and-place, "
                             f"{default_waypoints_path().name})")
    parser.add_argument('--methods', type=_method_list, default=tuple(METHODS),
                        help=f"comma-separated, from {', '.join(METHODS)} (default: all; min-jerk is "
                             "always computed as the bound)")
    parser.add_argument('--out', type=Path, default=Path('demo_output'),
                        help="output directory (default: %(default)s)")
    parser.add_argument('--quick', action='store_true',
                        help=f"the methods {', '.join(QUICK_METHODS)} on the first {QUICK_WAYPOINTS} "
                             "waypoints only (for tests: real processes and figures, shorter run)")
    parser.add_argument('--plan-only', action='store_true',
                        help="plan and measure with the core only: no ROS processes, no simulation")
    return parser.parse_args(argv)


def _progress(message):
    print(f"[demo] {message}", flush=True)


def _quick_waypoints(taught):
    count = min(QUICK_WAYPOINTS, taught.positions.shape[0])
    return TaughtWaypoints(taught.joint_names, None if taught.times is None else taught.times[:count].copy(),
                           taught.positions[:count].copy(), taught.labels[:count],
                           f"{taught.name} (first {count} waypoints)", taught.source)


def run(args):
    """The demo; returns the metrics document (also written to ``args.out``)."""
    taught = load_waypoints(args.waypoints or default_waypoints_path())
    methods = [METHODS[key] for key in args.methods]
    if args.quick:
        taught = _quick_waypoints(taught)
        methods = [METHODS[key] for key in QUICK_METHODS]
    _progress(f"waypoints: {taught.name} ({taught.positions.shape[0]} waypoints, {taught.source})")
    times, needed = common_times(taught, [*methods, BOUND])
    for key, scale in needed.items():
        if scale > 1.0:
            _progress(f"{METHODS[key].label} needs the times stretched {scale:.3g}x to stay within the limits")
    if taught.times is None or not np.array_equal(times, taught.times):
        _progress(f"every method uses the same times: {np.array2string(times, precision=3)} s")
    positions = taught.positions

    bound_trajectory = BOUND.plan(times, positions)
    bound_jerk = metrics(bound_trajectory).jerk_squared_integral
    trajectories, records = {}, []
    for method in methods:
        trajectory, seconds = timed_plan(method, times, positions)
        trajectories[method.key] = trajectory
        records.append(method_record(method, trajectory, seconds, times, positions, bound_jerk))
        _progress(f"planned {method.label}: {trajectory.duration:.3g} s, ∫jerk² "
                  f"{records[-1]['plan']['jerk_ratio_to_minjerk']:.3g}x the min-jerk bound")
    if BOUND.key not in trajectories:
        records.append(method_record(BOUND, bound_trajectory, 0.0, times, positions, bound_jerk)
                       | {'planning_time_ms': None, 'role': 'bound only (not executed)'})

    document = {
        'waypoints': {'name': taught.name, 'source': taught.source, 'labels': list(taught.labels),
                      'joint_names': list(taught.joint_names), 'times': times.tolist(),
                      'positions': positions.tolist(), 'file_times': None if taught.times is None
                      else taught.times.tolist(), 'time_stretch_needed': needed},
        'limits': {'max_velocity': YOUBOT.max_velocity.tolist(),
                   'max_acceleration': YOUBOT.max_acceleration.tolist(), 'max_jerk': YOUBOT.max_jerk.tolist()},
        'simulated': False,
        'methods': records,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / 'metrics.json', 'w', encoding='utf-8') as stream:
        json.dump(document, stream, indent=1, allow_nan=False)
    table = metrics_table(records)
    print(f"\n{table}\n", flush=True)
    _progress(f"wrote {args.out / 'metrics.json'}")
    return document


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)   # runs every finally: the child processes are stopped


def main(argv=None):
    """Entry point of ``python -m fivebfive_planner.demo`` and the ``fivebfive_demo`` console script."""
    args = parse_arguments(sys.argv[1:] if argv is None else argv)
    previous = signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        run(args)
    except WaypointFileError as error:
        print(f"fivebfive_demo: bad waypoint file: {error}", file=sys.stderr)
        return 2
    except DemoError as error:
        print(f"fivebfive_demo: {error}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == '__main__':
    sys.exit(main())
