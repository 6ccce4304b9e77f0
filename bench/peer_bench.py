"""The peer comparison: time-optimal timing against TOPP-RA and ruckig, and ranges' cost.

Two problem sets of 30 fixed-seed problems each, ``n = rng.integers(5, 16)`` waypoints drawn
uniformly in the robot's joint ranges:

* the youBot (``numpy.random.default_rng(5055)``, 5 joints, ``YOUBOT.limits``: velocity,
  acceleration, jerk and the joint ranges), results key ``peers``;
* the Panda (``default_rng(5056)``, 7 joints, the limits MoveIt's panda_moveit_config publishes
  and the ranges of pybullet_data's ``franka_panda/panda.urdf``, read by
  ``fivebfive_planner.robot`` from the shipped ``config/robots/panda/joint_limits.yaml``),
  results key ``peers_panda``.

Peers, benchmark-only dependencies (pinned in requirements.txt, not in the packages):

* TOPP-RA 0.6.10: time-optimal path parameterisation of the cubic spline through the waypoints
  (``toppra.SplineInterpolator`` on a uniform path parameter), velocity and acceleration limits
  only (it has no jerk limit), from rest to rest: the duration yardstick.
* ruckig 0.19.4: jerk-limited time-optimal state-to-state motion, one call per interval, stopping
  at every waypoint (chained rest-to-rest calls). Never its intermediate-waypoint feature (it calls
  a cloud service).

Figures per method, over the problems: duration over TOPP-RA's (median, worst), limit violations
sampled at 10 kHz (v, a, j and the ranges, relative 1e-9), rest at the ends, ∫‖j‖²·T⁵ (a
dimensionless jerk cost: a uniform time scaling leaves it unchanged) and compute time per call;
the problems on which 5-B-5 time-optimal takes longer than ruckig stopping at every waypoint, with
their margin; and its planning time for 10 and for 100 waypoints, interleaved.
"""

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from core_bench import print_rows, time_interleaved
from fivebfive_planner.core import Limits, plan, plan_5b5
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.core.limits import RANGE_TOLERANCE
from fivebfive_planner.core.metrics import jerk_squared_integral

PEER_SEED = 5055
PANDA_SEED = 5056
PEER_PROBLEMS = 30
WAYPOINT_RANGE = (5, 16)  # rng.integers bounds: 5..15 waypoints
VIOLATION_SAMPLE_RATE = 10_000.0  # Hz
QUICK_PROBLEMS, QUICK_SAMPLE_RATE = 2, 100.0  # quick mode's: it proves the table runs
VIOLATION_TOLERANCE = 1e-9  # relative to the limit (rad for the ranges)
REST_TOLERANCE = 1e-9  # |v|, |a| at the ends counted as rest
MEDIAN_GOAL = 1.03
WORST_GOAL = 1.15
# Of every PEER_PROBLEMS problems at least this many no slower than ruckig stopping at each one.
NOT_SLOWER_THAN_RUCKIG_GOAL = 28
TIME_GOAL = 0.015  # s per 10-waypoint problem
TIMING_WAYPOINTS = 10
TIMING_REPEATS = 5  # interleaved calls per 10-waypoint problem for the compute times
MANY_WAYPOINTS = 100
MANY_WAYPOINTS_GOAL = 10.0  # the 100-waypoint time over the 10-waypoint time
SCALING_PROBLEMS = 3  # problems of each size for that ratio (1 in quick mode)


@dataclass(frozen=True)
class ProblemSet:
    """A robot's problem set: where its figures go, how its limits are called, its limits, seed."""

    key: str
    robot: str
    limits_call: str
    limits: Limits
    seed: int

    @property
    def kinematic(self):
        """The velocity, acceleration and jerk limits without the ranges."""
        return Limits(self.limits.max_velocity, self.limits.max_acceleration, self.limits.max_jerk)

    @property
    def ranges(self):
        """The joint ranges alone."""
        return Limits(
            position_lower=self.limits.position_lower, position_upper=self.limits.position_upper
        )


def panda_limits():
    """The Panda's limits: MoveIt's published ones over the ranges of pybullet_data's URDF."""
    import pybullet_data
    from fivebfive_planner.robot.files import load_robot_model, shipped_joint_limits
    from fivebfive_planner.robot.joint_limits_yaml import model_limits

    urdf = Path(pybullet_data.getDataPath()) / 'franka_panda' / 'panda.urdf'
    return model_limits(load_robot_model(urdf, shipped_joint_limits('panda'), 'panda_grasptarget'))


YOUBOT_SET = ProblemSet('peers', 'youBot', 'YOUBOT.limits', YOUBOT.limits, PEER_SEED)


def problem_sets():
    """The youBot's set and the Panda's, in the order the tables print."""
    panda = ProblemSet(
        'peers_panda', 'Panda', 'model_limits(panda model)', panda_limits(), PANDA_SEED
    )
    return [YOUBOT_SET, panda]


def peer_problems(count=PEER_PROBLEMS, seed=PEER_SEED, limits=YOUBOT.limits, waypoints=None):
    """A problem set: list of waypoint arrays, shape (n, dof), n in 5..15 (or ``waypoints``)."""
    rng = np.random.default_rng(seed)
    problems = []
    for _ in range(count):
        n = rng.integers(*WAYPOINT_RANGE) if waypoints is None else waypoints
        problems.append(
            rng.uniform(
                limits.position_lower, limits.position_upper, (n, len(limits.max_velocity))
            )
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
def uniform_5b5(positions, kinematic):
    """Assigned times scaled uniformly onto the limits: no time search, ranges not kept."""
    assigned = kinematic.assign_times(positions)
    scale = kinematic.scale_factor(plan_5b5(assigned, positions)) * (1 + 1e-9)
    return plan_5b5(assigned * scale, positions)


def methods(problem_set=YOUBOT_SET):
    """Row label -> (call as a user writes it, ``positions -> motion``)."""
    limits, kinematic = problem_set.limits, problem_set.kinematic
    ours = {
        '5-B-5 time-optimal': (
            f"plan_5b5(None, q, limits={problem_set.limits_call})  (v, a, j and ranges)",
            lambda q: plan_5b5(None, q, limits=limits),
        ),
        '5-B-5 time-optimal, no ranges': (
            "plan_5b5(None, q, limits=v, a, j only)",
            lambda q: plan_5b5(None, q, limits=kinematic),
        ),
        '5-B-5 uniform scaling': (
            "plan_5b5(assigned times scaled onto v, a, j)  (no time search)",
            lambda q: uniform_5b5(q, kinematic),
        ),
        '5-B-5 d3 resized': (
            "plan_5b5(None, q, degree=3, limits=v, a, j)",
            lambda q: plan_5b5(None, q, degree=3, limits=kinematic),
        ),
        'min-jerk resized': (
            "plan_minjerk(None, q, limits=v, a, j)",
            lambda q: plan('minjerk', None, q, limits=kinematic),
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


def peer_table(quick, problem_set=YOUBOT_SET):
    """Table 4 for one problem set: durations against TOPP-RA, violations, rest, jerk, time.

    Parameters
    ----------
    quick : bool
        ``QUICK_PROBLEMS`` problems sampled at ``QUICK_SAMPLE_RATE``: proves the table runs
        (figures mean nothing).
    problem_set : ProblemSet

    Returns
    -------
    dict
    """
    limits = problem_set.limits
    problems = peer_problems(QUICK_PROBLEMS if quick else PEER_PROBLEMS, problem_set.seed, limits)
    rate = QUICK_SAMPLE_RATE if quick else VIOLATION_SAMPLE_RATE
    rows = methods(problem_set)
    figures = {label: [] for label in rows}
    for positions in problems:
        for label, (_, build) in rows.items():
            motion, seconds = timed(lambda build=build, positions=positions: build(positions))
            figures[label].append({**measured(motion, limits, rate), 'seconds': seconds})
    baseline = np.array([entry['duration'] for entry in figures['TOPP-RA']])
    ten_waypoints = ten_waypoint_times(rows, problems, 1 if quick else TIMING_REPEATS)
    results = {
        'robot': problem_set.robot,
        'problems': len(problems),
        'seed': problem_set.seed,
        'joints': int(problems[0].shape[1]),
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
    results['slower_than_ruckig'] = slower_than_ruckig(problems, figures)
    results['waypoint_scaling'] = waypoint_scaling(problem_set, quick)
    results['ranges_cost'] = ranges_cost(problems, figures, problem_set)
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


def slower_than_ruckig(problems, figures):
    """The problems on which 5-B-5 time-optimal lasts longer than ruckig stopping at each waypoint.

    Returns a list of ``{'problem', 'waypoints', 'ratio'}`` (our duration over ruckig's, > 1).
    """
    ours, ruckig = figures['5-B-5 time-optimal'], figures['ruckig, stop at waypoints']
    return [
        {
            'problem': index,
            'waypoints': int(len(positions)),
            'ratio': a['duration'] / b['duration'],
        }
        for index, (positions, a, b) in enumerate(zip(problems, ours, ruckig))
        if a['duration'] > b['duration']
    ]


def waypoint_scaling(problem_set, quick):
    """5-B-5 time-optimal's planning time for 10 and for 100 waypoints, and their ratio.

    ``SCALING_PROBLEMS`` problems of each size n drawn like the set's (seed + 1 + n), their calls
    interleaved (``core_bench.time_interleaved``); each size's figure is the median of its
    problems' median times.
    """
    count = 1 if quick else SCALING_PROBLEMS
    limits = problem_set.limits
    sizes = (TIMING_WAYPOINTS, MANY_WAYPOINTS)
    problems = {
        n: peer_problems(count, problem_set.seed + 1 + n, limits, waypoints=n) for n in sizes
    }
    calls = {
        (n, index): (lambda positions=positions: plan_5b5(None, positions, limits=limits))
        for n in sizes
        for index, positions in enumerate(problems[n])
    }
    timings = time_interleaved(calls, 1 if quick else TIMING_REPEATS)
    seconds = {
        n: float(np.median([timings[(n, index)]['median'] for index in range(count)]))
        for n in sizes
    }
    return {
        'problems_per_size': count,
        'seconds_10_waypoints': seconds[TIMING_WAYPOINTS],
        'seconds_100_waypoints': seconds[MANY_WAYPOINTS],
        'ratio_100_to_10': seconds[MANY_WAYPOINTS] / seconds[TIMING_WAYPOINTS],
    }


def ranges_cost(problems, figures, problem_set):
    """What keeping the ranges costs: time-optimal with/without them, and given times."""
    with_ranges, without = figures['5-B-5 time-optimal'], figures['5-B-5 time-optimal, no ranges']
    duration = [a['duration'] / b['duration'] for a, b in zip(with_ranges, without)]
    jerk = [a['jerk_cost'] / b['jerk_cost'] for a, b in zip(with_ranges, without)]
    left = sum(entry['excess']['range'] > RANGE_TOLERANCE for entry in without)
    # Given times (the smoothness problems' style: 0.5-2 s intervals): the C4 5-B-5 as it is
    # against the one kept inside by prescribed waypoint states.
    rng = np.random.default_rng(problem_set.seed + 1)
    given = []
    for positions in problems:
        times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 2.0, len(positions) - 1))])
        free = plan_5b5(times, positions)
        if problem_set.ranges.range_excess(free) is None:
            continue
        kept = plan_5b5(times, positions, limits=problem_set.ranges)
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
    """The goal lines for ``plan_5b5(None, q, limits=...)`` (v, a, j and ranges) on one set."""
    entry = results['methods']['5-B-5 time-optimal']
    broken = sum(entry['problems_breaking'].values())
    # The share of problems allowed slower than ruckig, scaled to the set's size.
    allowed = results['problems'] - int(
        np.ceil(NOT_SLOWER_THAN_RUCKIG_GOAL * results['problems'] / PEER_PROBLEMS)
    )
    scaling = results['waypoint_scaling']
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
        (
            'violations',
            f"limit or range violations at {results['sample_rate_hz'] / 1e3:g} kHz = 0",
            broken,
            0,
        ),
        (
            'slower_than_ruckig',
            f"slower than ruckig stopping at every waypoint <= {allowed} of {results['problems']}",
            len(results['slower_than_ruckig']),
            allowed,
        ),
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
    lines.append(
        (
            'ratio_100_to_10_waypoints',
            f"100 waypoints <= {MANY_WAYPOINTS_GOAL:g}x the 10-waypoint time "
            f"({scaling['seconds_100_waypoints'] * 1e3:.1f} ms / "
            f"{scaling['seconds_10_waypoints'] * 1e3:.1f} ms)",
            scaling['ratio_100_to_10'],
            MANY_WAYPOINTS_GOAL,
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
    """Print table 4 for one problem set and its goal lines."""
    print(
        f"\n4. Time-optimal timing against peers, {results['robot']}: {results['problems']} "
        f"problems (rng {results['seed']}, 5-15 waypoints uniform in the ranges of its "
        f"{results['joints']} joints), its limits; sampled at {results['sample_rate_hz']:.0f} Hz."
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
    slower = results['slower_than_ruckig']
    listed = ", ".join(
        f"#{entry['problem']} ({entry['waypoints']} wp) +{(entry['ratio'] - 1) * 100:.1f} %"
        for entry in slower
    )
    print(
        f"   Slower than ruckig stopping at every waypoint: {len(slower)} of "
        f"{results['problems']}" + (f": {listed}" if slower else "") + "."
    )
    scaling = results['waypoint_scaling']
    print(
        f"   5-B-5 time-optimal planning, interleaved ({scaling['problems_per_size']} problems "
        f"each): 10 waypoints {scaling['seconds_10_waypoints'] * 1e3:.1f} ms, 100 waypoints "
        f"{scaling['seconds_100_waypoints'] * 1e3:.1f} ms (x{scaling['ratio_100_to_10']:.1f})."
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
    print(f"   Goals (5-B-5 time-optimal, {results['robot']}):")
    for line in results['goals']:
        value = (
            f"{line['value'] * 1e3:.1f} ms"
            if line['key'].startswith('time')
            else f"{line['value']:.3g}"
        )
        print(f"   {line['status']:4}  {line['name']}: {value}")
