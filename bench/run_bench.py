"""``make bench``: print the benchmark tables, write every figure to bench_output/results.json.

Tables: 1. smoothness against the min-jerk bound, 2. planning speed against scipy, 3. scaling with
the number of waypoints (``core_bench``); 4. time-optimal timing against TOPP-RA and ruckig and the
cost of keeping the joint ranges, on the youBot's problems and on the Panda's (``peer_bench``);
then 5. the planner node's benchmarks (``bench_node.py``: 5 the publish path, for the youBot and
the Panda, 5b bursts of requests; ``bench_replan.py``: 5c replanning at full speed;
``bench_listening.py``: 5d an idle planner's CPU beside a 1 kHz ``joint_states``) and 6. the
simulation bridge node's real-time factor in fast mode in each executor arrangement (with the
simulator's alone beside it), for the youBot and the Panda, and its achieved factor in real time.
``--quick`` runs everything once on small sizes: it proves the benchmark works (the test suite uses
it), its figures mean nothing. Each section's wall time is printed at the end and kept in
``section_seconds``. The figures are rendered to markdown by ``report.py``: a full run
writes docs/benchmarks.md, a quick run benchmarks.md beside results.json (``--page`` overrides
both).

Usage::

    scripts/with-loopback .venv/bin/python bench/run_bench.py [--quick] [--profile] [--out DIR]
        [--page FILE]
"""

import argparse
import contextlib
import datetime
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy
from fivebfive_planner.ros.node_main import prepare_process
from fivebfive_sim_bridge.arrangements import ARRANGEMENTS
from fivebfive_sim_bridge.demo.robots import demo_robot
from fivebfive_sim_bridge.testing import ARRANGEMENTS as KIT_ARRANGEMENTS

BENCH_DIR = Path(__file__).resolve().parent
REPOSITORY = BENCH_DIR.parent
# The bench modules sit beside this file; a test loads this file by path, so put them on the path
# here.
if str(BENCH_DIR) not in sys.path:
    sys.path.insert(0, str(BENCH_DIR))

import bench_bridge  # noqa: E402
import bench_kit  # noqa: E402
import bench_listening  # noqa: E402
import bench_node  # noqa: E402
import bench_replan  # noqa: E402
import core_bench  # noqa: E402
import peer_bench  # noqa: E402
import report  # noqa: E402

SIZES = {
    'full': {
        'problems': 50,
        'timing_problems': 10,
        'timing_repeats': 20,
        'speed_repeats': 300,
        'scaling_waypoints': (10, 100, 1_000, 10_000, 100_000),
        'scaling_budget_s': 1.5,
        'profile_repeats': 200,
        'sim_duration_s': 10.0,
        'sim_repeats': 3,
        'pace_duration_s': 60.0,
    },
    'quick': {
        'problems': 2,
        'timing_problems': 1,
        'timing_repeats': 2,
        'speed_repeats': 3,
        'scaling_waypoints': (10, 100, 1_000),
        'scaling_budget_s': 0.0,
        'profile_repeats': 2,
        'sim_duration_s': 0.2,
        'sim_repeats': 1,
        'pace_duration_s': 0.5,
    },
}


def parse_arguments(argv):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument(
        '--quick',
        action='store_true',
        help='small sizes, one pass: proves the benchmark runs (figures are meaningless)',
    )
    parser.add_argument(
        '--profile',
        action='store_true',
        help='profile the 5-B-5 planning pipeline even when the speed goal passes',
    )
    parser.add_argument(
        '--out',
        type=Path,
        default=REPOSITORY / 'bench_output',
        help='directory for results.json (default: %(default)s)',
    )
    parser.add_argument(
        '--page',
        type=Path,
        help='the markdown page of the figures (default: docs/benchmarks.md for a full run, '
        'benchmarks.md in --out for a quick one)',
    )
    return parser.parse_args(argv)


def utc_now():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')


def machine():
    """CPU, operating system, library versions and the state of the checkout.

    The checkout is the one the figures come from.
    """
    model = next(
        (
            line.split(':', 1)[1].strip()
            for line in _read_lines('/proc/cpuinfo')
            if line.startswith('model name')
        ),
        platform.processor(),
    )
    return {
        'cpu_count': os.cpu_count(),
        'cpus_usable': len(os.sched_getaffinity(0))
        if hasattr(os, 'sched_getaffinity')
        else os.cpu_count(),
        'cpu_model': model,
        'platform': platform.platform(),
        'python': platform.python_version(),
        'numpy': np.__version__,
        'scipy': scipy.__version__,
        # Set on some machines to work around old OpenBLAS builds; they slow a current numpy.
        'openblas_env': {
            name: os.environ.get(name) for name in ('OPENBLAS_CORETYPE', 'OPENBLAS_L2_SIZE')
        },
        'git_commit': _git('rev-parse', 'HEAD'),
        'git_dirty': bool(_git('status', '--porcelain', '--untracked-files=no')),
    }


def _read_lines(path):
    try:
        return Path(path).read_text().splitlines()
    except OSError:
        return []


def _git(*args):
    try:
        return subprocess.run(
            ['git', *args], cwd=REPOSITORY, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ''


def planner_node_benchmark(quick):
    """The planner node's receipt-to-publish benchmark, for the arms of table 6.

    Runs ``bench_node.run``, which prints its own table.
    """
    print("\n5. Planner node")
    return bench_node.run(quick=quick, robots=bench_bridge.ROBOTS)


def sim_bridge_benchmark(quick):
    """The bridge node's real-time factor in fast mode per arm and executor arrangement, and more.

    Each figure is the median of repeats: per arm of ``bench_bridge.ROBOTS``, the simulator alone
    (no ROS) and the node in fast mode (``real_time_factor`` 0, a motion sent over DDS,
    ``joint_states`` at 100 Hz of simulated time to the planner and to a keep-all client) in each
    arrangement of ``fivebfive_sim_bridge.arrangements.ARRANGEMENTS``, with the states the client
    received and how long after the motion's end it had them; for the youBot also the factor
    achieved at ``real_time_factor`` 1.0 and the test kit's client lag.
    """
    size = SIZES['quick' if quick else 'full']
    duration, repeats = size['sim_duration_s'], size['sim_repeats']
    print(
        f"\n6. Simulation bridge node in fast mode (a {duration:g} s motion in, joint_states out "
        f"over DDS to the planner and a keep-all client), {repeats} runs each"
    )
    print(f"   {'arm, arrangement':<72} {'sim s / wall s':>16} {'states':>11} {'client lag':>11}")
    variants = [(arrangement, label, None) for arrangement, label in ARRANGEMENTS.items()]
    variants.append(('multi-4', f"{ARRANGEMENTS['multi-4']}, switch interval 0.5 ms", 0.0005))
    result = {'robots': {}}
    for robot in bench_bridge.ROBOTS:
        title = demo_robot(robot).title
        arm = bench_bridge.bridge_robot(robot)
        simulator = core_bench.summarise(
            [
                bench_bridge.simulator_real_time_factor(sim_duration=duration, arm=arm)
                for _ in range(repeats)
            ]
        )
        figures = result['robots'][robot] = {
            'title': title,
            'simulator_only': {
                'call': f"bench_bridge.simulator_real_time_factor(sim_duration={duration}, "
                f"arm=bench_bridge.bridge_robot({robot!r}))",
                'real_time_factor': simulator,
            },
            'arrangements': {},
        }
        print(
            f"   {title + ', simulator alone, no ROS':<72} {simulator['median']:>7.1f} "
            f"({simulator['min']:.1f}-{simulator['max']:.1f})"
        )
        with bench_bridge.FastModeRig(robot) as rig:
            for arrangement, label, switch_interval in variants:
                runs = [
                    rig.fast_mode_run(duration, arrangement, switch_interval)
                    for _ in range(repeats)
                ]
                key = arrangement
                if switch_interval is not None:
                    key = f"{arrangement}-switch-{switch_interval}"
                figures['arrangements'][key] = entry = _fast_mode_figures(runs)
                factor = entry['real_time_factor']
                states = f"{entry['states_received_min']}/{entry['states_published']}"
                print(
                    f"   {title + ', ' + label:<72} {factor['median']:>7.1f} "
                    f"({factor['min']:.1f}-{factor['max']:.1f})"
                    f" x{factor['median'] / simulator['median']:.2f}"
                    f" {states:>11} {entry['client_lag_s_max']:>9.2f} s"
                )
            if robot == 'youbot':
                result['real_time'] = pace = rig.real_time_accuracy(size['pace_duration_s'])
    lags = {
        name: bench_kit.kit_client_lag(name, sim_duration=duration) for name in KIT_ARRANGEMENTS
    }
    worst = max(entry['lag_s'] for entry in lags.values())
    result['kit'] = {
        'lags': lags,
        'goal': {
            'name': f"the kit's client within {bench_kit.LAG_GOAL:g} s in every arrangement",
            'value': worst,
            'threshold': bench_kit.LAG_GOAL,
            'status': 'PASS' if worst <= bench_kit.LAG_GOAL else 'FAIL',
        },
    }
    for name, entry in lags.items():
        print(f"   {'test kit client, ' + name:<72} {'':>16} {'':>11} {entry['lag_s']:>9.2f} s")
    print(f"   {result['kit']['goal']['status']}  {result['kit']['goal']['name']}: {worst:.2f} s")
    print(
        f"   youBot, real_time_factor 1.0 over {pace['wall_s']:.1f} s of wall time: achieved "
        f"{pace['real_time_factor']:.5f} ({(pace['real_time_factor'] - 1) * 100:+.3f} %)"
    )
    return result


def _fast_mode_figures(runs):
    """Medians and extremes of ``FastModeRig.fast_mode_run`` results."""
    return {
        'real_time_factor': core_bench.summarise([run['real_time_factor'] for run in runs]),
        'observed_real_time_factor': core_bench.summarise(
            [run['observed_real_time_factor'] for run in runs]
        ),
        'states_published': min(run['states_published'] for run in runs),
        'states_received_min': min(run['states_received'] for run in runs),
        'client_lag_s_max': max(run['client_lag_s'] for run in runs),
    }


@contextlib.contextmanager
def timed_section(seconds, name):
    """Record the wall time (s) of the ``with`` body as ``seconds[name]``."""
    start = time.perf_counter()
    try:
        yield
    finally:
        seconds[name] = time.perf_counter() - start


def json_ready(value):
    """Numpy scalars and arrays as plain Python numbers and lists.

    For ``json.dump``'s ``default``.
    """
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} to JSON: {value!r}")


def main(argv=None):
    """Run the benchmarks; returns the process exit status.

    The status is 0 when they ran; goals are reported, not enforced.
    """
    args = parse_arguments(argv)
    # As the nodes' entry points set their processes up, before any rclpy context.
    prepare_process()
    mode = 'quick' if args.quick else 'full'
    size = SIZES[mode]
    results = {'mode': mode, 'sizes': size, 'started': utc_now(), 'machine': machine()}
    info = results['machine']
    print(
        f"fivebfive benchmark ({mode}) at {results['started']}: {info['cpu_count']} CPUs "
        f"({info['cpu_model']}), Python {info['python']}, numpy {info['numpy']}, "
        f"scipy {info['scipy']}, "
        f"commit {info['git_commit'][:12] or '?'}{' (modified)' if info['git_dirty'] else ''}"
    )
    if mode == 'quick':
        print(
            "QUICK MODE: one pass on small sizes to prove the benchmark runs; "
            "the figures mean nothing."
        )

    seconds = results['section_seconds'] = {}
    with timed_section(seconds, 'core'):
        results['smoothness'] = core_bench.smoothness_table(
            size['problems'], size['timing_problems'], size['timing_repeats']
        )
        results['speed'] = core_bench.speed_table(size['speed_repeats'])
        results['scaling'] = core_bench.scaling_table(
            size['scaling_waypoints'], size['scaling_budget_s']
        )
        results['goals'] = core_bench.goals(results['smoothness'], results['speed'])
        speed_goal_failed = any(
            goal['key'] == 'speed_ratio' and goal['status'] == 'FAIL' for goal in results['goals']
        )
        if args.profile or speed_goal_failed:
            results['speed_profile'] = core_bench.profile_speed(size['profile_repeats'])
    for problem_set in peer_bench.problem_sets():
        with timed_section(seconds, problem_set.key):
            results[problem_set.key] = peer_bench.peer_table(args.quick, problem_set)
    with timed_section(seconds, 'planner_node'):
        results['planner_node'] = planner_node_benchmark(args.quick)
    with timed_section(seconds, 'planner_burst'):
        print("\n5b. Planner node: bursts of requests")
        results['planner_burst'] = bench_node.run_burst(quick=args.quick)
    with timed_section(seconds, 'planner_replan'):
        print("\n5c. Planner node and bridge: replanning at full speed")
        results['planner_replan'] = bench_replan.run_replan(quick=args.quick)
    with timed_section(seconds, 'planner_listening'):
        print("\n5d. Planner node: idle beside a 1 kHz joint_states driver in another process")
        results['planner_listening'] = bench_listening.run(args.quick)
    with timed_section(seconds, 'sim_bridge'):
        results['sim_bridge'] = sim_bridge_benchmark(args.quick)
    print(
        "\nWall time per section: "
        + ', '.join(f"{name} {value:.1f} s" for name, value in seconds.items())
    )

    results['finished'] = utc_now()
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / 'results.json'
    with open(path, 'w', encoding='utf-8') as stream:
        json.dump(results, stream, indent=1, default=json_ready, allow_nan=False)
    print(f"\nAll figures: {path}")
    page = args.page or (
        args.out / 'benchmarks.md' if args.quick else REPOSITORY / 'docs' / 'benchmarks.md'
    )
    print(f"Their page: {report.write_page(results, page)}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
