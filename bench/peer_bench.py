"""The issue-11 peer comparison: time-optimal timing against TOPP-RA and ruckig, and ranges' cost.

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
from fivebfive_planner.core import plan
from fivebfive_planner.core.kinematics import YOUBOT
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
    """A peer's motion as a sampler ``(t, nu) -> values`` with ``duration``."""

    def __init__(self, duration, evaluate):
        self.duration = float(duration)
        self._evaluate = evaluate

    def __call__(self, t, nu=0):
        """The ``nu``-th derivative at times ``t`` (s from the start), held outside."""
        return self._evaluate(np.clip(t, 0.0, self.duration), nu)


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
    return SampledMotion(trajectory.duration, lambda t, nu: trajectory(t, nu) if nu < 3 else None)


def ruckig_motion(positions, limits):
    """ruckig, one rest-to-rest call per interval: jerk-limited, stopping at every waypoint."""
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

    def evaluate(t, nu):
        t = np.atleast_1d(t)
        index = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, len(pieces) - 1)
        values = np.empty((t.size, dof))
        for k, time_point in enumerate(t):
            piece = pieces[index[k]]
            state = piece.at_time(min(time_point - starts[index[k]], piece.duration))
            values[k] = state[nu] if nu < 3 else np.nan
        return values

    return SampledMotion(starts[-1], evaluate)


# -- figures -------------------------------------------------------------------------------------
def violations(motion, limits, orders=(1, 2, 3), rate=VIOLATION_SAMPLE_RATE):
    """Which limits a motion breaks at ``rate`` Hz: dict name -> worst relative excess (> tol)."""
    grid = np.linspace(0.0, motion.duration, int(np.ceil(motion.duration * rate)) + 1)
    broken = {}
    positions = motion(grid, 0)
    below = (limits.position_lower - positions).max()
    above = (positions - limits.position_upper).max()
    if max(below, above) > VIOLATION_TOLERANCE:
        broken['range'] = float(max(below, above))
    for order, name in zip(orders, ('velocity', 'acceleration', 'jerk')):
        values = motion(grid, order)
        if values is None:
            continue
        limit = getattr(limits, f'max_{name}')
        excess = float(np.max(np.abs(values) / limit)) - 1
        if excess > VIOLATION_TOLERANCE:
            broken[name] = excess
    return broken


def toppra_jerk_usage(motion, limits, rate=VIOLATION_SAMPLE_RATE):
    """TOPP-RA's jerk, by differencing its acceleration at ``rate`` Hz, over the jerk limit."""
    grid = np.linspace(0.0, motion.duration, int(np.ceil(motion.duration * rate)) + 1)
    jerk = np.diff(motion(grid, 2), axis=0) / np.diff(grid)[:, None]
    return float(np.max(np.abs(jerk) / limits.max_jerk))


def end_state(motion):
    """Largest |v| and |a| at the two ends."""
    ends = np.array([0.0, motion.duration])
    return float(np.abs(motion(ends, 1)).max()), float(np.abs(motion(ends, 2)).max())


def planned(method, positions, limits, **options):
    """``plan(method, None, positions, limits=limits)`` with its compute time (s)."""
    start = time.perf_counter()
    trajectory = plan(method, None, positions, limits=limits, **options)
    return trajectory, time.perf_counter() - start


def trajectory_motion(trajectory):
    return SampledMotion(
        trajectory.duration, lambda t, nu: trajectory(trajectory.start_time + t, nu)
    )


def dimensionless_jerk(trajectory):
    """``∫‖q'''‖² dt · T⁵``: unchanged by a uniform time scaling."""
    return jerk_squared_integral(trajectory) * trajectory.duration**5
