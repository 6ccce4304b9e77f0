"""The demo's command line: arguments, the run from waypoints to report, exit status, SIGTERM.

:func:`main` is ``python -m fivebfive_sim_bridge.demo`` and the ``fivebfive_demo`` console script.
:func:`run` plans every method (:mod:`.methods`), executes the plans on the simulated arm
(:mod:`.experiment`) unless ``--plan-only``, and writes the report (:mod:`.report`) and, unless
``--no-bag``, the run as a rosbag2 in ``OUT/bag`` (:mod:`.bag`).
"""

import argparse
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np
from fivebfive_planner.client.waypoints_yaml import (
    TaughtWaypoints,
    WaypointFileError,
    default_waypoints_path,
    load_waypoints,
)
from fivebfive_planner.core import metrics

# The package's docstring says what the demo is: its first paragraph describes it in --help.
from . import __doc__ as DEMO_DOCUMENTATION
from .bag import BagRecorder, PlannedPath
from .bag_process import BagWriting
from .errors import DemoError
from .experiment import Experiment, measured_execution
from .methods import BOUND, METHODS, QUICK_METHODS, common_times, timed_plan
from .report import (
    method_record,
    metrics_document,
    metrics_table,
    reading,
    write_figures,
    write_metrics,
    write_report,
)
from .robots import ROBOTS, demo_robot

QUICK_WAYPOINTS = 4


def _method_list(text):
    keys = [key.strip() for key in text.split(',') if key.strip()]
    unknown = [key for key in keys if key not in METHODS]
    if unknown or not keys:
        raise argparse.ArgumentTypeError(
            f"unknown method(s) {unknown or [text]}; choose from {', '.join(METHODS)} "
            "(comma-separated)"
        )
    return tuple(dict.fromkeys(keys))


def parse_arguments(argv):
    """The command line ``argv`` (without the program name) as an argparse namespace."""
    parser = argparse.ArgumentParser(
        prog='fivebfive_demo',
        description=DEMO_DOCUMENTATION.split('\n\n')[0],
        epilog="Waypoint file format: fivebfive_planner/client/waypoints_yaml.py or docs/demo.md.",
    )
    parser.add_argument(
        '--robot',
        choices=ROBOTS,
        default='youbot',
        help="the arm: the paper's youBot (default), or the Panda or the iiwa of pybullet_data "
        "with their shipped joint_limits.yaml",
    )
    parser.add_argument(
        '--waypoints',
        type=Path,
        default=None,
        help="YAML waypoint file (default: the robot's packaged pick-and-place, "
        f"{default_waypoints_path().name} for the youBot, ROBOT_waypoints.yaml beside it)",
    )
    parser.add_argument(
        '--methods',
        type=_method_list,
        default=tuple(METHODS),
        help=f"comma-separated, from {', '.join(METHODS)} (default: all; min-jerk is "
        "always computed as the bound)",
    )
    parser.add_argument(
        '--out',
        type=Path,
        default=Path('demo_output'),
        help="output directory (default: %(default)s)",
    )
    parser.add_argument(
        '--quick',
        action='store_true',
        help=f"the methods {', '.join(QUICK_METHODS)} on the first {QUICK_WAYPOINTS} "
        "waypoints only (for tests: real processes and figures, shorter run)",
    )
    parser.add_argument(
        '--plan-only',
        action='store_true',
        help="plan and measure with the core only: no ROS processes, no simulation",
    )
    parser.add_argument(
        '--no-bag',
        action='store_true',
        help="do not write the run as a rosbag2 (MCAP) in OUT/bag (see docs/demo.md)",
    )
    return parser.parse_args(argv)


def _progress(message):
    print(f"[demo] {message}", flush=True)


def _quick_waypoints(taught):
    count = min(QUICK_WAYPOINTS, taught.positions.shape[0])
    return TaughtWaypoints(
        taught.joint_names,
        None if taught.times is None else taught.times[:count].copy(),
        taught.positions[:count].copy(),
        taught.labels[:count],
        f"{taught.name} (first {count} waypoints)",
        taught.source,
    )


def execute(experiment, methods, trajectories, records, times, positions, robot):
    """Run every method on the simulated arm.

    Fills each record's ``execution`` (and more) in place.

    Returns
    -------
    dict of str to Recording
        The methods that were executed.
    """
    recordings = {}
    for method, record in zip(methods, records):
        boundary = max(record['plan']['boundary_velocity_max'])
        _progress(f"executing {method.label} ...")
        outcome, recording = experiment.execute_plan(method, times, positions, boundary)
        record['bridge_start_velocity_tolerance'] = outcome['bridge_start_velocity_tolerance']
        if 'planner' in outcome:
            record['planner_node'] = outcome['planner']
            record['planning_time_ms'] = float(outcome['planner']['planning_time_ms'])
            record['planning_time_source'] = 'planner node diagnostics (planning_time_ms)'
        if 'rejected' in outcome:
            record['rejected'] = outcome['rejected']
            _progress(
                f"  rejected by the {outcome['rejected']['by']}: {outcome['rejected']['reason']}"
            )
            continue
        trajectory = trajectories[method.key]
        record['bridge_report'] = outcome['bridge']
        record['execution'] = figures = measured_execution(recording, trajectory, robot.max_effort)
        record['plan_match_rad'] = float(
            np.max(np.abs(recording.plan_positions - trajectory(recording.plan_times)))
        )
        recordings[method.key] = recording
        _progress(
            f"  done: tracking RMS {1e3 * figures['rms_error_max']:.3g} mrad, max "
            f"{1e3 * figures['max_error_max']:.3g} mrad, peak torque "
            f"{figures['peak_effort_max']:.3g} N·m "
            f"({figures['peak_effort_fraction']:.0%} of a limit), "
            f"{figures['samples']} states"
        )
        back = experiment.return_to_start(recording.plan_positions[-1])
        if back:
            _progress(f"  returned to the first waypoint ({back:.2f} s)")
    return recordings


def run(args):
    """The demo; returns the metrics document (also written to ``args.out``)."""
    started = time.monotonic()
    robot = demo_robot(args.robot)
    taught = load_waypoints(args.waypoints or robot.waypoints_path, **robot.waypoint_rules())
    methods = [METHODS[key] for key in args.methods]
    if args.quick:
        taught = _quick_waypoints(taught)
        methods = [METHODS[key] for key in QUICK_METHODS]
    _progress(f"waypoints: {taught.name} ({taught.positions.shape[0]} waypoints, {taught.source})")
    times, needed = common_times(taught, [*methods, BOUND], robot.limits)
    for key, scale in needed.items():
        if scale > 1.0:
            _progress(
                f"{METHODS[key].label} needs the times stretched {scale:.3g}x to stay within "
                "the limits"
            )
    if taught.times is None or not np.array_equal(times, taught.times):
        _progress(f"every method uses the same times: {np.array2string(times, precision=3)} s")
    positions = taught.positions

    bound_trajectory = BOUND.plan(times, positions, robot.limits)
    bound_jerk = metrics(bound_trajectory).jerk_squared_integral
    trajectories, records = {}, []
    for method in methods:
        trajectory, planning_seconds = timed_plan(method, times, positions, robot.limits)
        trajectories[method.key] = trajectory
        records.append(
            method_record(
                method, trajectory, planning_seconds, times, positions, bound_jerk, robot.limits
            )
        )
        _progress(
            f"planned {method.label}: {trajectory.duration:.3g} s, ∫jerk² "
            f"{records[-1]['plan']['jerk_ratio_to_minjerk']:.3g}x the min-jerk bound"
        )

    recordings = {}
    args.out.mkdir(parents=True, exist_ok=True)
    recorder = None if args.plan_only or args.no_bag else BagRecorder()
    if not args.plan_only:
        with Experiment(args.out, robot, positions[0], recorder) as experiment:
            _progress(
                f"planner and bridge processes up in {experiment.startup_seconds:.1f} s "
                f"(namespace {experiment.namespace}, logs in {experiment.log_dir})"
            )
            recordings = execute(
                experiment, methods, trajectories, records, times, positions, robot
            )
            if recorder is not None:
                experiment.end_recording()
    # The bag is written in a process of its own while the figures are drawn: the planner and
    # bridge have stopped, so a CPU is free, and the figures take longer than the bag.
    bag = _write_bag(args.out / 'bag', recorder, robot, taught, methods, recordings)
    if BOUND.key not in trajectories:
        records.append(
            method_record(BOUND, bound_trajectory, 0.0, times, positions, bound_jerk, robot.limits)
            | {'planning_time_ms': None, 'role': 'bound only (not executed)'}
        )
    document = metrics_document(
        robot, taught, times, needed, records, simulated=not args.plan_only
    )
    _progress("drawing the figures ...")
    labels = {method.key: method.label for method in METHODS.values()}
    try:
        files = write_figures(
            args.out, robot, taught, times, trajectories, bound_trajectory, recordings, labels
        )
    finally:
        summary = None if bag is None else bag.result()
    if summary is not None:
        document['bag'] = _written(summary)
    document['figures'] = {name: Path(path).name for name, path in files.items()}
    document['wall_time_s'] = time.monotonic() - started
    write_metrics(args.out, document)
    write_report(args.out, robot, document, files, metrics_table(records))
    print(f"\n{metrics_table(records, markdown=False)}\n\n{reading(records, robot)}\n", flush=True)
    _progress(
        f"wrote {args.out / 'report.md'}, metrics.json and {len(files)} figures in "
        f"{document['wall_time_s']:.1f} s"
    )
    return document


def _write_bag(path, recorder, robot, taught, methods, recordings):
    """Start writing the recorded run to ``path`` (:class:`.bag_process.BagWriting`).

    None without a recorder; a bag of an earlier run in ``path`` is then removed.
    """
    if recorder is None:
        if path.exists():
            shutil.rmtree(path)
            _progress(f"removed the bag of an earlier run, {path} (--no-bag)")
        return None
    paths = [
        PlannedPath(method.key, method.label, recordings[method.key].plan_positions)
        for method in methods
        if method.key in recordings
    ]
    return BagWriting(path, recorder, robot.key, taught, paths)


def _written(summary):
    """Say that the bag was written; return its summary."""
    _progress(
        f"wrote the run as a rosbag2 (MCAP): {summary['path']}, {summary['bytes'] / 1e6:.2f} MB, "
        f"{sum(summary['messages'].values())} messages over {summary['duration_s']:.1f} s of "
        f"simulated time, in {summary['write_s']:.1f} s (while the figures were drawn)"
    )
    return summary


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)  # runs every finally: the child processes are stopped


def main(argv=None):
    """Entry point of ``python -m fivebfive_sim_bridge.demo``.

    Also of the ``fivebfive_demo`` console script.
    """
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
    except KeyboardInterrupt:
        print("fivebfive_demo: interrupted", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0
