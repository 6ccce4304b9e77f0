"""The peer comparison: time-optimal timing against TOPP-RA and ruckig, and ranges' cost.

Problems: 30 fixed-seed youBot problems (``numpy.random.default_rng(5055)``; per problem
``n = rng.integers(5, 16)``, then ``rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper,
(n, 5))``), the project's default limits (``YOUBOT.limits``: velocity, acceleration, jerk and the
joint ranges).

Peers, benchmark-only dependencies (pinned in requirements.txt, not in the packages):

* TOPP-RA 0.6.10: time-optimal path parameterisation of the cubic spline through the waypoints
  (``toppra.SplineInterpolator`` on a uniform path parameter), velocity and acceleration limits
  only (it has no jerk limit), from rest to rest: the duration yardstick.
* ruckig 0.19.4: jerk-limited time-optimal state-to-state motion, one call per interval, stopping
  at every waypoint (chained rest-to-rest calls). Never its intermediate-waypoint feature (it calls
  a cloud service).

Figures per method, over the problems: duration over TOPP-RA's (median, worst), limit violations
sampled at 10 kHz (v, a, j and the ranges, relative 1e-9), rest at the ends, ∫‖j‖²·T⁵ (a
dimensionless jerk cost: a uniform time scaling leaves it unchanged) and compute time per call.
"""

import time

import numpy as np
from core_bench import print_rows, time_interleaved
from fivebfive_planner.core import Limits, plan, plan_5b5
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.core.limits import RANGE_TOLERANCE
from fivebfive_planner.core.metrics import jerk_squared_integral

PEER_SEED = 5055
PEER_PROBLEMS = 30
WAYPOINT_RANGE = (5, 16)  # rng.integers bounds: 5..15 waypoints
VIOLATION_SAMPLE_RATE = 10_000.0  # Hz
VIOLATION_TOLERANCE = 1e-9  # relative to the limit (rad for the ranges)
REST_TOLERANCE = 1e-9  # |v|, |a| at the ends counted as rest
MEDIAN_GOAL = 1.12
WORST_GOAL = 1.30
TIME_GOAL = 0.050  # s per 10-waypoint problem
TIMING_WAYPOINTS = 10
TIMING_REPEATS = 5  # interleaved calls per 10-waypoint problem for the compute times


def peer_problems(count=PEER_PROBLEMS, seed=PEER_SEED):
    """The issue's problem set: list of waypoint arrays, shape (n, 5), n in 5..15."""
    rng = np.random.default_rng(seed)
    problems = []
    for _ in range(count):
        n = rng.integers(*WAYPOINT_RANGE)
        problems.append(
            rng.uniform(YOUBOT.position_lower, YOUBOT.position_upper, (n, len(YOUBOT.joint_names)))
        )
    return problems


# -- peers ---------------------------------------------------------------------------------------
class SampledMotion:
    """A motion to measure: ``duration`` and ``sample(grid) -> (q, v, a, j)``, each (m, dof).

    ``j`` may come from differencing ``a`` (peers that do not give it).
    """

    def __init__(self, duration, sample):
        self.duration = float(duration)
        self.sample = sample


def _differenced_jerk(grid, accelerations):
    """Jerk from accelerations on a grid (central differences, one-sided at the ends)."""
    return np.gradient(accelerations, grid, axis=0)


def toppra_motion(positions, limits):
    """TOPP-RA's time-optimal motion along the spline through ``positions`` (v and a limits)."""
    import toppra
    import toppra.algorithm
    import toppra.constraint

    toppra.setup_logging('WARNING')
    path = toppra.SplineInterpolator(np.linspace(0.0, 1.0, len(positions)), positions)
    velocity = np.stack([-limits.max_velocity, limits.max_velocity], axis=1)
    acceleration = np.stack([-limits.max_acceleration, limits.max_acceleration], axis=1)
    instance = toppra.algorithm.TOPPRA(
        [
            toppra.constraint.JointVelocityConstraint(velocity),
            toppra.constraint.JointAccelerationConstraint(acceleration),
        ],
        path,
        parametrizer='ParametrizeConstAccel',
    )
    trajectory = instance.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise RuntimeError("TOPP-RA found no parameterisation")

    def sample(grid):
        a = trajectory(grid, 2)
        return trajectory(grid, 0), trajectory(grid, 1), a, _differenced_jerk(grid, a)

    return SampledMotion(trajectory.duration, sample)


def ruckig_motion(positions, limits):
    """ruckig, one rest-to-rest call per interval: jerk-limited, stopping at every waypoint.

    Only single state-to-state calls (never the intermediate-waypoint feature, which calls a
    cloud service).
    """
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    dof = positions.shape[1]
    pieces = []
    for start, goal in zip(positions[:-1], positions[1:]):
        generator, parameters = Ruckig(dof), InputParameter(dof)
        parameters.current_position, parameters.target_position = start.tolist(), goal.tolist()
        parameters.current_velocity = parameters.current_acceleration = [0.0] * dof
        parameters.target_velocity = parameters.target_acceleration = [0.0] * dof
        parameters.max_velocity = limits.max_velocity.tolist()
        parameters.max_acceleration = limits.max_acceleration.tolist()
        parameters.max_jerk = limits.max_jerk.tolist()
        trajectory = Trajectory(dof)
        if generator.calculate(parameters, trajectory) not in (Result.Working, Result.Finished):
            raise RuntimeError("ruckig could not calculate an interval")
        pieces.append(trajectory)
    starts = np.concatenate([[0.0], np.cumsum([piece.duration for piece in pieces])])

    def sample(grid):
        index = np.clip(np.searchsorted(starts, grid, side='right') - 1, 0, len(pieces) - 1)
        local = np.minimum(grid - starts[index], [pieces[i].duration for i in index])
        states = np.array([pieces[i].at_time(t) for i, t in zip(index, local)])  # (m, 3, dof)
        q, v, a = states[:, 0], states[:, 1], states[:, 2]
        return q, v, a, _differenced_jerk(grid, a)

    return SampledMotion(starts[-1], sample)


def trajectory_motion(trajectory):
    """One of the project's trajectories, evaluated exactly (jerk included)."""

    def sample(grid):
        t = trajectory.start_time + grid
        return tuple(trajectory(t, nu) for nu in range(4))

    return SampledMotion(trajectory.duration, sample)


# -- figures -------------------------------------------------------------------------------------
def measured(motion, limits, rate=VIOLATION_SAMPLE_RATE):
    """The figures of one motion sampled at ``rate`` Hz.

    Returns
    -------
    dict
        ``duration``; ``excess``: name -> largest relative excess over the limit (velocity,
        acceleration, jerk) or over the range (rad); ``end_velocity``, ``end_acceleration``:
        largest |v|, |a| at the two ends; ``jerk_cost``: ∫‖j‖² dt · T⁵ on the samples
        (dimensionless: unchanged by a uniform time scaling).
    """
    grid = np.linspace(0.0, motion.duration, int(np.ceil(motion.duration * rate)) + 1)
    q, v, a, j = motion.sample(grid)
    excess = {
        'range': float(max((limits.position_lower - q).max(), (q - limits.position_upper).max()))
    }
    for name, values in (('velocity', v), ('acceleration', a), ('jerk', j)):
        excess[name] = float(np.max(np.abs(values) / getattr(limits, f'max_{name}'))) - 1
    squared = np.sum(j**2, axis=1)
    return {
        'duration': motion.duration,
        'excess': excess,
        'end_velocity': float(np.abs(v[[0, -1]]).max()),
        'end_acceleration': float(np.abs(a[[0, -1]]).max()),
        'jerk_cost': float(np.trapezoid(squared, grid) * motion.duration**5),
    }


def timed(call):
    """``(result, seconds)`` of one call."""
    start = time.perf_counter()
    result = call()
    return result, time.perf_counter() - start


# -- the table -----------------------------------------------------------------------------------
KINEMATIC = Limits(YOUBOT.max_velocity, YOUBOT.max_acceleration, YOUBOT.max_jerk)
RANGES = Limits(position_lower=YOUBOT.position_lower, position_upper=YOUBOT.position_upper)


def uniform_5b5(positions):
    """Assigned times scaled uniformly onto the limits: no time search, ranges not kept."""
    assigned = KINEMATIC.assign_times(positions)
    scale = KINEMATIC.scale_factor(plan_5b5(assigned, positions)) * (1 + 1e-9)
    return plan_5b5(assigned * scale, positions)


def methods():
    """Row label -> (call as a user writes it, ``positions -> motion``, keeps ranges)."""
    limits = YOUBOT.limits
    ours = {
        '5-B-5 time-optimal': (
            "plan_5b5(None, q, limits=YOUBOT.limits)  (v, a, j and ranges)",
            lambda q: plan_5b5(None, q, limits=limits),
        ),
        '5-B-5 time-optimal, no ranges': (
            "plan_5b5(None, q, limits=v, a, j only)",
            lambda q: plan_5b5(None, q, limits=KINEMATIC),
        ),
        '5-B-5 uniform scaling': (
            "plan_5b5(assigned times scaled onto v, a, j)  (no time search)",
            uniform_5b5,
        ),
        '5-B-5 d3 resized': (
            "plan_5b5(None, q, degree=3, limits=v, a, j)",
            lambda q: plan_5b5(None, q, degree=3, limits=KINEMATIC),
        ),
        'min-jerk resized': (
            "plan_minjerk(None, q, limits=v, a, j)",
            lambda q: plan('minjerk', None, q, limits=KINEMATIC),
        ),
    }
    rows = {
        label: (call, lambda q, build=build: trajectory_motion(build(q)))
        for label, (call, build) in ours.items()
    }
    rows['TOPP-RA'] = (
        "toppra 0.6.10, spline path, v and a only (no jerk limit)",
        lambda q: toppra_motion(q, limits),
    )
    rows['ruckig, stop at waypoints'] = (
        "ruckig 0.19.4, one rest-to-rest call per interval",
        lambda q: ruckig_motion(q, limits),
    )
    return rows


def peer_table(quick):
    """Table 4: durations against TOPP-RA, limit violations, rest, jerk cost, compute time.

    Parameters
    ----------
    quick : bool
        3 problems sampled at 1 kHz: proves the table runs (figures mean nothing).

    Returns
    -------
    dict
    """
    problems = peer_problems(3 if quick else PEER_PROBLEMS)
    rate = 1_000.0 if quick else VIOLATION_SAMPLE_RATE
    rows = methods()
    figures = {label: [] for label in rows}
    for positions in problems:
        for label, (_, build) in rows.items():
            motion, seconds = timed(lambda build=build, positions=positions: build(positions))
            figures[label].append({**measured(motion, YOUBOT.limits, rate), 'seconds': seconds})
    baseline = np.array([entry['duration'] for entry in figures['TOPP-RA']])
    ten_waypoints = ten_waypoint_times(rows, problems, 1 if quick else TIMING_REPEATS)
    results = {
        'problems': len(problems),
        'seed': PEER_SEED,
        'waypoint_counts': [int(len(q)) for q in problems],
        'sample_rate_hz': rate,
        'methods': {},
    }
    for label, (call, _) in rows.items():
        entries = figures[label]
        ratio = np.array([entry['duration'] for entry in entries]) / baseline
        broken = {
            name: int(
                sum(
                    entry['excess'][name] > (RANGE_TOLERANCE if name == 'range' else 1e-9)
                    for entry in entries
                )
            )
            for name in ('velocity', 'acceleration', 'jerk', 'range')
        }
        results['methods'][label] = {
            'call': call,
            'duration_ratio': {'median': float(np.median(ratio)), 'worst': float(ratio.max())},
            'problems_breaking': broken,
            'worst_excess': {
                name: float(max(entry['excess'][name] for entry in entries)) for name in broken
            },
            'end_state': float(
                max(max(entry['end_velocity'], entry['end_acceleration']) for entry in entries)
            ),
            'jerk_cost_median': float(np.median([entry['jerk_cost'] for entry in entries])),
            'seconds_median': float(np.median([entry['seconds'] for entry in entries])),
            'seconds_10_waypoints': ten_waypoints.get(label),
            'per_problem_ratio': ratio.tolist(),
        }
    results['ranges_cost'] = ranges_cost(problems, figures)
    results['goals'] = peer_goals(results)
    print_peer_table(results)
    return results


def ten_waypoint_times(rows, problems, repeats):
    """Seconds per call on the set's 10-waypoint problems: label -> median of per-problem medians.

    Every method's calls interleaved round by round (``core_bench.time_interleaved``, garbage
    collector paused), so the machine's load hits all alike. Empty when the set has none.
    """
    per_label = {label: [] for label in rows}
    for positions in problems:
        if len(positions) != TIMING_WAYPOINTS:
            continue
        calls = {
            label: (lambda build=build, positions=positions: build(positions))
            for label, (_, build) in rows.items()
        }
        for label, summary in time_interleaved(calls, repeats).items():
            per_label[label].append(summary['median'])
    return {label: float(np.median(values)) for label, values in per_label.items() if values}


def ranges_cost(problems, figures):
    """What keeping the ranges costs: time-optimal with/without them, and given times."""
    with_ranges, without = figures['5-B-5 time-optimal'], figures['5-B-5 time-optimal, no ranges']
    duration = [a['duration'] / b['duration'] for a, b in zip(with_ranges, without)]
    jerk = [a['jerk_cost'] / b['jerk_cost'] for a, b in zip(with_ranges, without)]
    left = sum(entry['excess']['range'] > RANGE_TOLERANCE for entry in without)
    # Given times (the smoothness problems' style: 0.5-2 s intervals): the C4 5-B-5 as it is
    # against the one kept inside by prescribed waypoint states.
    rng = np.random.default_rng(PEER_SEED + 1)
    given = []
    for positions in problems:
        times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 2.0, len(positions) - 1))])
        free = plan_5b5(times, positions)
        if RANGES.range_excess(free) is None:
            continue
        kept = plan_5b5(times, positions, limits=RANGES)
        given.append(jerk_squared_integral(kept) / jerk_squared_integral(free))
    return {
        'time_optimal_duration_ratio': {
            'median': float(np.median(duration)),
            'worst': float(np.max(duration)),
        },
        'time_optimal_jerk_cost_ratio': {
            'median': float(np.median(jerk)),
            'worst': float(np.max(jerk)),
        },
        'time_optimal_without_ranges_leaving': int(left),
        'given_times_leaving': len(given),
        'given_times_jerk_ratio': {
            'median': float(np.median(given)) if given else None,
            'worst': float(np.max(given)) if given else None,
        },
    }


def peer_goals(results):
    """The issue's goal lines for ``plan_5b5(None, q, limits=YOUBOT.limits)``."""
    entry = results['methods']['5-B-5 time-optimal']
    broken = sum(entry['problems_breaking'].values())
    lines = [
        (
            'duration_median',
            f"median duration <= {MEDIAN_GOAL}x TOPP-RA's",
            entry['duration_ratio']['median'],
            MEDIAN_GOAL,
        ),
        (
            'duration_worst',
            f"worst duration <= {WORST_GOAL}x TOPP-RA's",
            entry['duration_ratio']['worst'],
            WORST_GOAL,
        ),
        ('violations', "limit or range violations sampled at 10 kHz = 0", broken, 0),
    ]
    if entry['seconds_10_waypoints'] is not None:
        lines.append(
            (
                'time_10_waypoints',
                f"<= {TIME_GOAL * 1e3:.0f} ms per 10-waypoint problem (median)",
                entry['seconds_10_waypoints'],
                TIME_GOAL,
            )
        )
    return [
        {
            'key': key,
            'name': name,
            'value': float(value),
            'threshold': threshold,
            'status': 'PASS' if value <= threshold else 'FAIL',
        }
        for key, name, value, threshold in lines
    ]


def print_peer_table(results):
    """Print table 4 and its goal lines."""
    print(
        f"\n4. Time-optimal timing against peers: {results['problems']} problems "
        f"(rng {results['seed']}, 5-15 waypoints uniform in the youBot's ranges), "
        f"the youBot limits; sampled at {results['sample_rate_hz']:.0f} Hz."
    )
    print(
        "   duration / TOPP-RA's: median / worst. Problems breaking v, a, j / leaving the ranges "
        "(relative 1e-9, 1e-8 rad); TOPP-RA's and ruckig's jerk by differencing."
    )
    rows = []
    for label, entry in results['methods'].items():
        broken = entry['problems_breaking']
        ten = entry['seconds_10_waypoints']
        ratio = entry['duration_ratio']
        rows.append(
            [
                label,
                f"{ratio['median']:.3f} / {ratio['worst']:.3f}",
                f"{broken['velocity']} {broken['acceleration']} {broken['jerk']} / "
                f"{broken['range']}",
                f"{1 + entry['worst_excess']['jerk']:.3g}x",
                f"{entry['end_state']:.1e}",
                f"{entry['jerk_cost_median']:.3g}",
                f"{entry['seconds_median'] * 1e3:.1f}" + (f" ({ten * 1e3:.1f})" if ten else ""),
            ]
        )
    print_rows(
        [
            'method',
            'T / T_toppra',
            'breaking v a j / range',
            'peak j / limit',
            'end |v|,|a|',
            '∫j²·T⁵',
            'ms: all (10 wp, repeated)',
        ],
        rows,
    )
    cost = results['ranges_cost']
    print(
        "   Keeping the ranges, time-optimal: duration x"
        f"{cost['time_optimal_duration_ratio']['median']:.3f} median "
        f"(worst x{cost['time_optimal_duration_ratio']['worst']:.3f}), ∫j²·T⁵ x"
        f"{cost['time_optimal_jerk_cost_ratio']['median']:.3f}; without them "
        f"{cost['time_optimal_without_ranges_leaving']} of {results['problems']} plans leave."
    )
    if cost['given_times_leaving']:
        print(
            f"   Given times: {cost['given_times_leaving']} of {results['problems']} C4 plans "
            "leave the ranges; kept inside by waypoint states at ∫j² x"
            f"{cost['given_times_jerk_ratio']['median']:.3f} median "
            f"(worst x{cost['given_times_jerk_ratio']['worst']:.3f})."
        )
    print("   Goals (5-B-5 time-optimal):")
    for line in results['goals']:
        value = (
            f"{line['value'] * 1e3:.1f} ms"
            if line['key'].startswith('time')
            else f"{line['value']:.3g}"
        )
        print(f"   {line['status']:4}  {line['name']}: {value}")
