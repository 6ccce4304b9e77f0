"""``make bench-bag``: the demo with and without its rosbag2, timed in the same session.

Runs the demo (``python -m fivebfive_sim_bridge.demo``, the full default run unless ``--quick``)
``--repeats`` times with the bag and as often with ``--no-bag``, alternating, and prints each run's
wall time, the demo's own time (``wall_time_s`` of metrics.json: from reading the waypoints to the
last figure), the child processes' start-up (which varies most on a loaded machine and has nothing
to do with the bag) and the time left without it, then the medians' ratio with / without and the
bag's size. The goal: the bag slows the demo by at most 10 %. Figures go to
``bench_output/demo_bag.json``.

Usage::

    scripts/with-loopback .venv/bin/python bench/bench_demo_bag.py [--repeats N] [--quick]
"""

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPOSITORY = Path(__file__).resolve().parents[1]
STARTUP = re.compile(r"planner and bridge processes up in ([0-9.]+) s")
GOAL = 1.10


def run_demo(out, bag, quick):
    command = [sys.executable, '-m', 'fivebfive_sim_bridge.demo', '--out', str(out)]
    command += [] if bag else ['--no-bag']
    command += ['--quick'] if quick else []
    started = time.perf_counter()
    run = subprocess.run(command, capture_output=True, text=True, timeout=1800)
    wall = time.perf_counter() - started
    if run.returncode != 0:
        raise SystemExit(f"the demo failed ({run.returncode}):\n{run.stdout}\n{run.stderr}")
    document = json.loads((out / 'metrics.json').read_text())
    startup = float(STARTUP.search(run.stdout).group(1))
    return {
        'bag': bag,
        'wall_s': wall,
        'demo_s': document['wall_time_s'],
        'startup_s': startup,
        'demo_without_startup_s': document['wall_time_s'] - startup,
        'bag_summary': document.get('bag'),
    }


def main(argv=None):
    """Run the comparison and print it; exit status 0 (the figures say whether the goal held)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=3, help="runs of each kind (default 3)")
    parser.add_argument('--quick', action='store_true', help="time the demo's --quick run")
    parser.add_argument('--out', type=Path, default=REPOSITORY / 'bench_output')
    arguments = parser.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory() as scratch:
        for repeat in range(arguments.repeats):
            # Alternate which goes first, so a trend in the machine's load hits both alike.
            for bag in (True, False) if repeat % 2 == 0 else (False, True):
                out = Path(scratch) / f"run{repeat}-{'bag' if bag else 'nobag'}"
                runs.append(run_demo(out, bag, arguments.quick))
                r = runs[-1]
                print(
                    f"{'with bag   ' if bag else 'without bag'}  wall {r['wall_s']:6.1f} s  "
                    f"demo {r['demo_s']:6.1f} s  node start-up {r['startup_s']:5.1f} s  "
                    f"demo without start-up {r['demo_without_startup_s']:6.1f} s",
                    flush=True,
                )
    medians = {
        kind: {
            key: float(np.median([r[key] for r in runs if r['bag'] == bag]))
            for key in ('wall_s', 'demo_s', 'demo_without_startup_s')
        }
        for kind, bag in (('with_bag', True), ('without_bag', False))
    }
    ratios = {
        key: medians['with_bag'][key] / medians['without_bag'][key] for key in medians['with_bag']
    }
    bag = next(r['bag_summary'] for r in runs if r['bag'])
    verdict = 'met' if ratios['demo_without_startup_s'] <= GOAL else 'NOT met'
    print(
        f"\nmedians of {arguments.repeats} ({'quick' if arguments.quick else 'full'} demo): "
        f"with / without the bag: wall {ratios['wall_s']:.3f}x, demo {ratios['demo_s']:.3f}x, "
        f"demo without node start-up {ratios['demo_without_startup_s']:.3f}x "
        f"(goal <= {GOAL:.2f}x: {verdict})"
    )
    print(
        f"bag: {bag['bytes'] / 1e6:.2f} MB, {sum(bag['messages'].values())} messages, "
        f"{bag['duration_s']:.1f} s of simulated time, written in {bag['write_s']:.2f} s"
    )
    arguments.out.mkdir(parents=True, exist_ok=True)
    results = {'runs': runs, 'medians': medians, 'ratios': ratios, 'goal': GOAL}
    (arguments.out / 'demo_bag.json').write_text(json.dumps(results, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
