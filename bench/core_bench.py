"""Benchmarks of the math core.

Smoothness against the min-jerk bound, speed against scipy, scaling.

Each ``*_table`` function measures, prints its table and returns a JSON-ready dict of every figure.
Times are wall-clock ``time.perf_counter`` seconds with the garbage collector off during each call
(as ``timeit`` does); competitors are interleaved round by round so drifting machine load hits all
alike.
"""

import cProfile
import gc
import inspect
import pstats
import time

import numpy as np
from fivebfive_planner.core import metrics, plan_5b5, plan_353, plan_bspline, plan_minjerk
from fivebfive_planner.core.kinematics import YOUBOT
from scipy.interpolate import make_interp_spline

PROBLEM_SEED = 20261213
WAYPOINT_COUNTS = (7, 20)  # inclusive range of waypoints per smoothness problem
INTERVAL_RANGE = (0.5, 2.0)  # s, between consecutive waypoints
SPEED_WAYPOINTS = 10
SPEED_DURATION = 10.0  # s
SAMPLE_PERIOD = 1e-3  # s: the 1 kHz a joint trajectory controller runs at
SCALING_SAMPLES_PER_INTERVAL = 10
SPLINE_DEGREE = 5  # scipy's comparator: a quintic spline, as smooth as 5-B-5's ends
RATIO_GOAL = 1.10
OPTIMISATION_GOAL = 0.050  # s, for SPEED_WAYPOINTS waypoints
SPEED_RATIO_GOAL = 1.0
OPTIMISED_DEGREES = (3, 5)


# -- problems -------------------------------------------------------------------------------------
def random_problem(rng, n):
    """``n`` random waypoints of a youBot problem.

    Times from 0 with intervals uniform in INTERVAL_RANGE, positions uniform in the youBot's joint
    ranges. Returns ``times`` shape (n,) (s) and ``positions`` shape (n, 5) (rad).
    """
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(*INTERVAL_RANGE, n - 1))])
    positions = rng.uniform(
        YOUBOT.position_lower, YOUBOT.position_upper, (n, len(YOUBOT.joint_names))
    )
    return times, positions


def waypoint_problems(count, seed=PROBLEM_SEED):
    """The fixed-seed problem set of the smoothness table: ``count`` problems of 7-20 waypoints."""
    rng = np.random.default_rng(seed)
    return [
        random_problem(rng, int(rng.integers(WAYPOINT_COUNTS[0], WAYPOINT_COUNTS[1] + 1)))
        for _ in range(count)
    ]


def speed_problem(n, seed=PROBLEM_SEED):
    """``n`` waypoints at random intervals, rescaled so the motion lasts SPEED_DURATION seconds."""
    times, positions = random_problem(np.random.default_rng(seed + n), n)
    return times * (SPEED_DURATION / times[-1]), positions


# -- timing ---------------------------------------------------------------------------------------
def summarise(seconds):
    """Median, min and max of a list of timings (s), and how many there were."""
    values = np.asarray(seconds, dtype=float)
    return {
        'median': float(np.median(values)),
        'min': float(values.min()),
        'max': float(values.max()),
        'repeats': int(values.size),
    }


def time_call(call):
    """Seconds one call of ``call()`` takes, with the garbage collector paused."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.perf_counter()
        call()
        return time.perf_counter() - start
    finally:
        if enabled:
            gc.enable()


def time_interleaved(calls, repeats):
    """Time every callable of ``calls`` (name -> callable) ``repeats`` times, rotating the order.

    One untimed warm-up call each first. Returns name -> :func:`summarise` of its timings.
    """
    names = list(calls)
    for name in names:
        calls[name]()
    timings = {name: [] for name in names}
    for round_index in range(repeats):
        shift = round_index % len(names)
        for name in names[shift:] + names[:shift]:
            timings[name].append(time_call(calls[name]))
    return {name: summarise(values) for name, values in timings.items()}


def repeats_for(calls, budget, bounds=(3, 200)):
    """How many interleaved rounds of ``calls`` fit in ``budget`` seconds.

    Judged from one round.
    """
    round_seconds = sum(time_call(call) for call in calls.values())
    return int(np.clip(budget / max(round_seconds, 1e-9), *bounds))


# -- the methods ----------------------------------------------------------------------------------
def default_degree():
    """The NURBS degree ``plan_5b5`` uses when none is given."""
    return inspect.signature(plan_5b5).parameters['degree'].default


def optimised_label(degree):
    return f"5-B-5 d{degree} optimised"


def smoothness_methods():
    """Row label -> (call as a user writes it, planner ``(times, positions) -> Trajectory``)."""
    methods = {
        '5-B-5 d3': ("plan_5b5(t, q, degree=3)", lambda t, q: plan_5b5(t, q, degree=3)),
        '5-B-5 d5': ("plan_5b5(t, q, degree=5)", lambda t, q: plan_5b5(t, q, degree=5)),
    }
    for degree in OPTIMISED_DEGREES:
        methods[optimised_label(degree)] = (
            f"plan_5b5(t, q, degree={degree}, optimize='jerk')",
            lambda t, q, degree=degree: plan_5b5(t, q, degree=degree, optimize='jerk'),
        )
    methods.update(
        {
            '3-5-3': ("plan_353(t, q)", plan_353),
            'B-spline': (
                "plan_bspline(t, q)  (natural cubic: not at rest at the ends)",
                plan_bspline,
            ),
            'min-jerk': ("plan_minjerk(t, q)  (the bound)", plan_minjerk),
        }
    )
    return methods


def plan_and_sample_5b5(times, positions, period):
    """The planning pipeline of the speed table.

    Fit 5-B-5, sample q, q', q'' every ``period`` s.
    """
    return plan_5b5(times, positions).sample(period)


def plan_and_sample_scipy(times, positions, grid):
    """Scipy's counterpart of the planning pipeline.

    Fit the quintic spline, evaluate nu = 0, 1, 2 on ``grid`` (s, shape (m,)).

    The grid is the one ``Trajectory.sample`` makes, built outside the timed call (~10 µs for
    10 001 samples, a gift to scipy).
    """
    return sample_spline(make_interp_spline(times, positions, k=SPLINE_DEGREE), grid)


def sample_spline(spline, grid):
    """Positions, velocities and accelerations of a scipy spline on ``grid``.

    Each has shape (m, dof).
    """
    return spline(grid), spline(grid, 1), spline(grid, 2)


# -- table 1: smoothness --------------------------------------------------------------------------
# Per problem, each figure is reduced to one number: the worst joint (and the worse end for
# boundaries).
_FIGURES = {
    'ratio': ('∫j² / ∫j²(min-jerk)', None),
    'peak_acceleration': ('peak |a| rad/s²', lambda m: float(np.max(m.peak_acceleration))),
    'peak_jerk': ('peak |j| rad/s³', lambda m: float(np.max(m.peak_jerk))),
    'boundary_velocity': ('end |v| rad/s', lambda m: float(np.max(m.boundary_velocity))),
    'boundary_acceleration': ('end |a| rad/s²', lambda m: float(np.max(m.boundary_acceleration))),
    'waypoint_error': ('waypoint err rad', lambda m: float(m.waypoint_error)),
    'max_acceleration_jump': ('a jump rad/s²', lambda m: float(m.max_acceleration_jump)),
}
# Figures that only confirm a method is sound (zero up to rounding): one compact column.
_CHECKS = ('waypoint_error', 'max_acceleration_jump')


def smoothness_table(problem_count, timing_problems, timing_repeats):
    """Table 1: every method on the fixed-seed problem set, against the min-jerk bound.

    Parameters
    ----------
    problem_count : int
        Random problems (7-20 waypoints) in the smoothness comparison.
    timing_problems, timing_repeats : int
        Problems of SPEED_WAYPOINTS waypoints, and repeats per problem, for the optimisation time.

    Returns
    -------
    dict
        ``methods``: label -> call and, per figure, the median and worst over the problems (raw
        per-problem values included); ``planning_time``: seconds per call at 10 waypoints.
    """
    problems = waypoint_problems(problem_count)
    methods = smoothness_methods()
    per_problem = {label: {figure: [] for figure in _FIGURES} for label in methods}
    for times, positions in problems:
        measured = {
            label: metrics(plan(times, positions), (times, positions))
            for label, (_, plan) in methods.items()
        }
        bound = measured['min-jerk'].jerk_squared_integral
        for label, figures in measured.items():
            per_problem[label]['ratio'].append(figures.jerk_squared_integral / bound)
            for figure, (_, reduce) in _FIGURES.items():
                if reduce is not None:
                    per_problem[label][figure].append(reduce(figures))

    results = {
        'problems': problem_count,
        'seed': PROBLEM_SEED,
        'waypoints_per_problem': list(WAYPOINT_COUNTS),
        'interval_range_s': list(INTERVAL_RANGE),
        'waypoint_counts': [int(times.size) for times, _ in problems],
        'methods': {},
    }
    for label, (call, _) in methods.items():
        entry = {'call': call}
        for figure, values in per_problem[label].items():
            entry[figure] = {
                'median': float(np.median(values)),
                'worst': float(np.max(values)),
                'per_problem': [float(v) for v in values],
            }
        results['methods'][label] = entry

    results['planning_time'] = planning_times(methods, timing_problems, timing_repeats)
    print_smoothness(results)
    return results


def planning_times(methods, problem_count, repeats):
    """Seconds per planning call at SPEED_WAYPOINTS waypoints, over several problems.

    Returns label -> summary.
    """
    timings = {label: [] for label in methods}
    rng = np.random.default_rng(PROBLEM_SEED + 1)
    for _ in range(problem_count):
        times, positions = random_problem(rng, SPEED_WAYPOINTS)
        calls = {
            label: (lambda plan=plan, times=times, positions=positions: plan(times, positions))
            for label, (_, plan) in methods.items()
        }
        for label, summary in time_interleaved(calls, repeats).items():
            timings[label].append(summary['median'])
    return {
        label: {
            **summarise(values),
            'problems': problem_count,
            'repeats_per_problem': repeats,
            'statistic': 'median and min-max over problems of the per-problem median',
        }
        for label, values in timings.items()
    }


def print_smoothness(results):
    shown = [figure for figure in _FIGURES if figure not in _CHECKS]
    print(
        f"\n1. Smoothness against the min-jerk bound: {results['problems']} problems "
        f"(seed {results['seed']}), {WAYPOINT_COUNTS[0]}-{WAYPOINT_COUNTS[1]} waypoints, "
        f"5 youBot joints uniform in their ranges, "
        f"intervals {INTERVAL_RANGE[0]}-{INTERVAL_RANGE[1]} s."
    )
    print(
        "   Each cell: median / worst over the problems (per problem: the worst joint and end). "
        "Checks: worst waypoint error (rad) and acceleration jump at a breakpoint (rad/s²)."
    )
    print(
        f"   Planning time: one call, {SPEED_WAYPOINTS} waypoints, median (min-max) over problems."
    )
    rows = []
    for label, entry in results['methods'].items():
        cells = [f"{entry[f]['median']:.3g} / {entry[f]['worst']:.3g}" for f in shown]
        cells.append(', '.join(f"{entry[f]['worst']:.1e}" for f in _CHECKS))
        timing = results['planning_time'][label]
        cells.append(
            f"{timing['median'] * 1e3:.2f} ({timing['min'] * 1e3:.2f}-{timing['max'] * 1e3:.2f})"
        )
        rows.append([label] + cells)
    print_rows(
        ['method']
        + [_FIGURES[f][0] for f in shown]
        + ['checks', f'plan ms ({SPEED_WAYPOINTS} wp)'],
        rows,
    )


# -- tables 2 and 3: speed against scipy, scaling -------------------------------------------------
PHASES = ('fit', 'sample', 'total')
COMPETITORS = ('5-B-5', 'scipy')


def phase_timings(times, positions, period, repeats_of):
    """Time fitting, sampling and both in one call, 5-B-5 against scipy, interleaved per phase.

    Parameters
    ----------
    times : ndarray, shape (n,)
    positions : ndarray, shape (n, dof)
    period : float
        Sample spacing (s).
    repeats_of : callable
        ``repeats_of(calls) -> int``: how many rounds to time a phase's calls.

    Returns
    -------
    samples : int
        Samples per derivative.
    timings : dict
        phase -> competitor -> :func:`summarise` of seconds.
    """
    trajectory = plan_5b5(times, positions)
    spline = make_interp_spline(times, positions, k=SPLINE_DEGREE)
    grid = trajectory.sample_times(period)
    phases = {
        'fit': {
            '5-B-5': lambda: plan_5b5(times, positions),
            'scipy': lambda: make_interp_spline(times, positions, k=SPLINE_DEGREE),
        },
        'sample': {
            '5-B-5': lambda: trajectory.sample(period),
            'scipy': lambda: sample_spline(spline, grid),
        },
        'total': {
            '5-B-5': lambda: plan_and_sample_5b5(times, positions, period),
            'scipy': lambda: plan_and_sample_scipy(times, positions, grid),
        },
    }
    return int(grid.size), {
        phase: time_interleaved(calls, repeats_of(calls)) for phase, calls in phases.items()
    }


def milliseconds(timing, scale=1.0):
    """``median (min-max)`` of a timing summary, in ms after dividing by ``scale``."""
    factor = 1e3 / scale
    return (
        f"{timing['median'] * factor:.3f} "
        f"({timing['min'] * factor:.3f}-{timing['max'] * factor:.3f})"
    )


def speed_table(repeats):
    """Table 2: fit + 1 kHz sampling of q, q', q'' over 10 s, 5-B-5 vs scipy.

    10 waypoints x 5 joints.
    """
    times, positions = speed_problem(SPEED_WAYPOINTS)
    samples, timings = phase_timings(times, positions, SAMPLE_PERIOD, lambda calls: repeats)
    results = {
        'waypoints': SPEED_WAYPOINTS,
        'joints': positions.shape[1],
        'duration_s': SPEED_DURATION,
        'sample_period_s': SAMPLE_PERIOD,
        'samples': samples,
        'repeats': repeats,
        'calls': {
            '5-B-5': "plan_5b5(t, q).sample(0.001)",
            'scipy': (
                f"make_interp_spline(t, q, k={SPLINE_DEGREE}); spline(ts, nu) for nu = 0, 1, 2"
            ),
        },
        'seconds': timings,
        'ratio': timings['total']['5-B-5']['median'] / timings['total']['scipy']['median'],
    }
    print(
        f"\n2. Planning speed against scipy: fit + sampling of q, q', q'' "
        f"at {1 / SAMPLE_PERIOD:.0f} Hz over {SPEED_DURATION:g} s ({samples} samples), "
        f"{SPEED_WAYPOINTS} waypoints x {positions.shape[1]} joints; "
        f"{repeats} interleaved repeats per phase."
    )
    print(
        "   ms: median (min-max). 'total' is fit + sampling timed as one call "
        "(the goal's figure); scipy gets the sample grid for free."
    )
    print_rows(
        ['method', 'call'] + [f"{phase} ms" for phase in PHASES],
        [
            [name, results['calls'][name]]
            + [milliseconds(timings[phase][name]) for phase in PHASES]
            for name in COMPETITORS
        ],
    )
    print(f"   ratio 5-B-5 / scipy (total, medians): {results['ratio']:.3f}")
    return results


def scaling_table(waypoint_counts, budget):
    """Table 3: fit and sampling time per waypoint for growing N, 5-B-5 and scipy.

    Sampling is at a FIXED SCALING_SAMPLES_PER_INTERVAL samples per waypoint interval (period =
    duration / (10 (N - 1))), not 1 kHz: at 1 kHz 100 000 waypoints would be ~10^8 samples.

    Parameters
    ----------
    waypoint_counts : sequence of int
    budget : float
        Seconds of timing per N and phase; repeats follow from it (at least 3).
    """
    rows = []
    for n in waypoint_counts:
        times, positions = random_problem(np.random.default_rng(PROBLEM_SEED + n), n)
        period = (times[-1] - times[0]) / (SCALING_SAMPLES_PER_INTERVAL * (n - 1))
        samples, timings = phase_timings(
            times, positions, period, lambda calls: repeats_for(calls, budget)
        )
        rows.append(
            {
                'waypoints': n,
                'samples': samples,
                'period_s': float(period),
                'seconds': timings,
                'ratio_total': timings['total']['5-B-5']['median']
                / timings['total']['scipy']['median'],
            }
        )
    for previous, row in zip([None] + rows, rows):
        row['per_waypoint'] = {
            phase: {
                name: row['seconds'][phase][name]['median'] / row['waypoints']
                for name in COMPETITORS
            }
            for phase in PHASES
        }
        if previous is not None:
            # The cost of each added waypoint: flat per-waypoint time means this stays constant.
            row['marginal_per_waypoint'] = {
                name: (
                    row['seconds']['total'][name]['median']
                    - previous['seconds']['total'][name]['median']
                )
                / (row['waypoints'] - previous['waypoints'])
                for name in COMPETITORS
            }

    print(
        f"\n3. Scaling with N waypoints (5 joints). Sampling of q, q', q'' at a FIXED "
        f"{SCALING_SAMPLES_PER_INTERVAL} samples per waypoint interval (NOT 1 kHz), "
        f"period = duration / ({SCALING_SAMPLES_PER_INTERVAL} (N - 1))."
    )
    print(
        "   Time per waypoint in µs: median (min-max) of repeated runs. "
        "Marginal: 5-B-5 total time per waypoint added since the previous row "
        "(constant = linear scaling)."
    )

    def per_waypoint(timing, n):
        return (
            f"{timing['median'] / n * 1e6:.2f} "
            f"({timing['min'] / n * 1e6:.2f}-{timing['max'] / n * 1e6:.2f})"
        )

    def marginal(row):
        return (
            f"{row['marginal_per_waypoint']['5-B-5'] * 1e6:.2f}"
            if 'marginal_per_waypoint' in row
            else '-'
        )

    print_rows(
        ['N', 'samples']
        + [f"{phase} {name}" for phase in PHASES for name in COMPETITORS]
        + ['5-B-5/scipy', 'marginal µs'],
        [
            [f"{row['waypoints']}", f"{row['samples']}"]
            + [
                per_waypoint(row['seconds'][phase][name], row['waypoints'])
                for phase in PHASES
                for name in COMPETITORS
            ]
            + [f"{row['ratio_total']:.2f}", marginal(row)]
            for row in rows
        ],
    )
    return {'samples_per_interval': SCALING_SAMPLES_PER_INTERVAL, 'rows': rows}


def profile_speed(repeats, top=20):
    """CProfile of the speed table's 5-B-5 pipeline: the ``top`` functions by own time.

    Returns
    -------
    dict
        ``split``: seconds per call in fit and in sampling; ``functions``: list of dicts with
        ``function`` (file:line(name)), ``calls``, ``own_s`` and ``cumulative_s`` per pipeline
        call.
    """
    times, positions = speed_problem(SPEED_WAYPOINTS)
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(repeats):
        plan_and_sample_5b5(times, positions, SAMPLE_PERIOD)
    profiler.disable()
    stats = pstats.Stats(profiler)
    rows = []
    for (filename, line, name), (_, calls, own, cumulative, _) in stats.stats.items():
        rows.append(
            {
                'function': f"{short_path(filename)}:{line}({name})",
                'calls': calls / repeats,
                'own_s': own / repeats,
                'cumulative_s': cumulative / repeats,
            }
        )
    rows.sort(key=lambda row: row['own_s'], reverse=True)

    def cumulative(name):
        return next(
            (row['cumulative_s'] for row in rows if row['function'].endswith(f"({name})")), 0.0
        )

    split = {'fit': cumulative('plan_5b5'), 'sample': cumulative('sample')}
    print(
        f"\n   Profile of plan_5b5(t, q).sample(0.001), {repeats} calls (cProfile, per call; "
        f"fit {split['fit'] * 1e3:.3f} ms, sample {split['sample'] * 1e3:.3f} ms):"
    )
    print_rows(
        ['own ms', 'cum ms', 'calls', 'function'],
        [
            [
                f"{row['own_s'] * 1e3:.3f}",
                f"{row['cumulative_s'] * 1e3:.3f}",
                f"{row['calls']:g}",
                row['function'],
            ]
            for row in rows[:top]
        ],
    )
    return {'repeats': repeats, 'split': split, 'functions': rows[:top]}


def short_path(filename):
    """A profiled file name from its package down.

    For example ``fivebfive_planner/core/...`` or ``scipy/...``.
    """
    parts = filename.replace('\\', '/').split('/')
    for anchor in ('fivebfive_planner', 'scipy', 'numpy'):
        if anchor in parts:
            last = len(parts) - 1 - parts[::-1].index(anchor)  # the package, not its source folder
            return '/'.join(parts[last:])
    return filename


# -- goals ----------------------------------------------------------------------------------------
def goals(smoothness, speed):
    """The issue's goal lines.

    Returns a list of dicts with key, name, value, threshold, unit and status PASS or FAIL.

    The optimised goals are stated for both NURBS degrees; the name marks the one
    ``plan_5b5(t, q, optimize='jerk')`` uses by default.
    """
    lines = []
    for degree in OPTIMISED_DEGREES:
        label = optimised_label(degree)
        default = ', the default' if degree == default_degree() else ''
        lines += [
            _goal(
                f'smoothness_ratio_d{degree}',
                f"optimised 5-B-5 (degree {degree}{default}) median ratio <= {RATIO_GOAL:.2f}",
                smoothness['methods'][label]['ratio']['median'],
                RATIO_GOAL,
                '',
            ),
            _goal(
                f'optimisation_time_d{degree}',
                f"optimisation (degree {degree}) <= {OPTIMISATION_GOAL * 1e3:.0f} ms "
                f"({SPEED_WAYPOINTS} waypoints, median)",
                smoothness['planning_time'][label]['median'],
                OPTIMISATION_GOAL,
                's',
            ),
        ]
    lines.append(
        _goal(
            'speed_ratio',
            f"planning speed 5-B-5 / scipy <= {SPEED_RATIO_GOAL:.1f}",
            speed['ratio'],
            SPEED_RATIO_GOAL,
            '',
        )
    )
    print("\nGoals:")
    for line in lines:
        figure = f"{line['value'] * 1e3:.2f} ms" if line['unit'] == 's' else f"{line['value']:.3f}"
        print(f"   {line['status']:4}  {line['name']}: {figure}")
    return lines


def _goal(key, name, value, threshold, unit):
    return {
        'key': key,
        'name': name,
        'value': float(value),
        'threshold': threshold,
        'unit': unit,
        'status': 'PASS' if value <= threshold else 'FAIL',
    }


# -- printing -------------------------------------------------------------------------------------
def print_rows(headers, rows):
    """Print a left-aligned text table with a rule under the headers."""
    widths = [max(len(str(cell)) for cell in column) for column in zip(headers, *rows)]
    for line in [headers, ['-' * w for w in widths], *rows]:
        print('   ' + '  '.join(str(cell).ljust(w) for cell, w in zip(line, widths)).rstrip())
