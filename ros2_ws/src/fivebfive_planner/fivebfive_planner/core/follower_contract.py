"""The follower contract: what a trajectory follower accepts and commands, as pure functions.

A trajectory follower receives samples (``times``, positions, velocities, accelerations) and must
decide what it will command and whether it may: :func:`accepted_command` does both, for the bridge
(``fivebfive_sim_bridge.scheduling``) and for a planner that wants to know, before it says OK,
that the bridge will take its plan. One function, so the two cannot disagree.

The command
-----------
Between samples the command is their quintic Hermite interpolant
(:func:`~fivebfive_planner.core.hermite.make_hermite`). It starts from the state the follower
commands at the trajectory's start (``current``):

* first sample at t = 0: the small remaining offset ``current - sample`` (within the start
  tolerances) is blended out by a rest-ending quintic over ``BLEND_TIME`` -- longer when the
  offset needs it to stay within ``BLEND_ACCELERATION_SHARE`` of the acceleration limit -- or up
  to a sample within ``BLEND_SNAP`` after that, so the command is C2 from ``current`` on;
* first sample later: the quintic Hermite connection from ``current`` over ``[0, times[0]]``.

The last sample's velocity (within ``start_velocity_tolerance``) and acceleration are taken as
zero: the command comes to rest at the last sample and holds its position from then on, with no
velocity or acceleration step (the :class:`Trajectory` convention).

The rules (one ``ValueError`` each, naming the joint and value)
----------------------------------------------------------------
* at most ``max_points`` samples, the last at most ``max_duration`` s;
* the last sample at rest within ``start_velocity_tolerance``;
* the first sample, whatever its time, within ``start_tolerance`` and ``start_velocity_tolerance``
  of ``current``: a jump is a mechanical shock;
* the command (blend or connection included) inside the position range and within the velocity
  limit and (when given) the acceleration limit everywhere, exactly: each quintic piece's extremes
  are at its ends or at the real roots of its derivative
  (:func:`~fivebfive_planner.core.extremes.extreme_times`), O(samples) work. The acceleration
  limit is what keeps a command within the motors' efforts (the arm's limits are chosen to fit
  them at the worst pose and velocity, ``tests/bridge/test_urdf_model.py``).

The limit check first asks the Bernstein hull of the pieces, straight from the command's knot
states (:func:`~fivebfive_planner.core.hermite.hermite_within`, about ten times cheaper): a
command whose hull stays within the limits is within them. Only one whose hull reaches past a
limit is built and searched exactly. :func:`check_acceptance` gives the verdict without the
command (a planner asking before it says OK), :func:`accepted_command` the command too; both
run the same checks.

A planner that checks the samples of its own piecewise-quintic plan need not read them all: the
quintic Hermite interpolant reproduces a quintic, so between two samples that no breakpoint of
the plan separates, the interpolant through those two alone is the one through all the samples
between them (the plan itself). The samples either side of each breakpoint, the first two, the
last two and those around the blend's end give the same command with O(pieces) knots
(``check_acceptance(..., plan=trajectory)``; ``tests/core/test_follower_contract.py`` compares
verdicts).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .extremes import extreme_times
from .hermite import hermite_within, make_hermite
from .trajectory import State
from .validation import finite_array, number_array

DEFAULT_START_TOLERANCE = 0.02
DEFAULT_START_VELOCITY_TOLERANCE = 0.05
# One message's cost is bounded by these (the planner's largest plan, max_samples 100 000 points,
# fits; an hour is far beyond any single motion of the arm).
DEFAULT_MAX_POINTS = 100_000
DEFAULT_MAX_DURATION = 3600.0
BLEND_TIME = 0.25
# A sample this close after the blend's end ends the blend itself (one piece fewer).
BLEND_SNAP = 0.1 * BLEND_TIME
# The blend may use this share of a joint's acceleration limit, the trajectory the rest; it is
# lengthened by BLEND_GROWTH until it does (up to BLEND_LONGEST, then the limit check decides).
BLEND_ACCELERATION_SHARE = 0.5
BLEND_GROWTH = 1.25
BLEND_LONGEST = 4.0
# Interpolating between samples may overshoot a limit the samples touch by a hair.
POSITION_SLACK = 1e-6
VELOCITY_SLACK = 1e-3
# A planner's plan touches its acceleration limit exactly; the Hermite interpolant of its samples
# may exceed it by a little more than the velocity.
ACCELERATION_SLACK = 1e-2


@dataclass(frozen=True, eq=False)
class AcceptanceRules:
    """What a sampled trajectory must satisfy to be executed.

    Parameters
    ----------
    position_lower, position_upper : array_like, shape (dof,)
        Joint ranges (rad); -inf and inf for a joint without a range (a continuous joint).
    max_velocity : array_like, shape (dof,)
        rad/s, > 0; inf for a joint without a velocity limit.
    start_tolerance : float
        Largest position offset (rad) of the first sample from the commanded state.
    start_velocity_tolerance : float
        Largest velocity offset (rad/s) there, and largest final velocity.
    max_points : int
        Largest number of samples.
    max_duration : float
        Latest sample time (s).
    joint_names : sequence of str, optional
        For the error messages; default ``joint 0``, ``joint 1``, ...
    max_acceleration : array_like, shape (dof,), optional
        rad/s^2, > 0; None leaves accelerations unchecked. The bridge uses the arm's
        (``YOUBOT.max_acceleration``, chosen to fit the effort limits in the worst case): a
        command beyond what the motors can follow would leave the arm behind, and the controller's
        catch-up would then move it faster than its velocity limit.
    """

    position_lower: np.ndarray
    position_upper: np.ndarray
    max_velocity: np.ndarray
    start_tolerance: float = DEFAULT_START_TOLERANCE
    start_velocity_tolerance: float = DEFAULT_START_VELOCITY_TOLERANCE
    max_points: int = DEFAULT_MAX_POINTS
    max_duration: float = DEFAULT_MAX_DURATION
    joint_names: tuple = ()
    max_acceleration: np.ndarray = None

    def __post_init__(self):
        arrays = [
            _limit_array(name, getattr(self, name))
            for name in ('position_lower', 'position_upper', 'max_velocity')
        ]
        if not arrays[0].shape == arrays[1].shape == arrays[2].shape:
            raise ValueError(
                f"position_lower {arrays[0].shape}, position_upper {arrays[1].shape} and "
                f"max_velocity {arrays[2].shape} must have one shape (dof,)"
            )
        if np.any(arrays[0] > arrays[1]):
            j = int(np.argmax(arrays[0] > arrays[1]))
            raise ValueError(
                f"position_lower[{j}] = {arrays[0][j]!r} is above position_upper[{j}] = "
                f"{arrays[1][j]!r}"
            )
        if np.any(arrays[2] <= 0):
            raise ValueError(f"max_velocity must be > 0, got {arrays[2].tolist()}")
        for name in ('start_tolerance', 'start_velocity_tolerance', 'max_duration'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if int(self.max_points) < 1:
            raise ValueError(f"max_points must be >= 1, got {self.max_points!r}")
        dof = arrays[0].shape[0]
        names = tuple(self.joint_names) or tuple(f'joint {j}' for j in range(dof))
        if len(names) != dof:
            raise ValueError(f"joint_names has {len(names)} names for {dof} joints: {names}")
        for name, array in zip(('position_lower', 'position_upper', 'max_velocity'), arrays):
            array = array.copy()
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        object.__setattr__(self, 'joint_names', names)
        if self.max_acceleration is not None:
            acceleration = finite_array('max_acceleration', self.max_acceleration, ndim=1).copy()
            if acceleration.shape != (dof,) or np.any(acceleration <= 0):
                raise ValueError(
                    f"max_acceleration must be {dof} values > 0, got {acceleration.tolist()}"
                )
            acceleration.setflags(write=False)
            object.__setattr__(self, 'max_acceleration', acceleration)

    @property
    def dof(self):
        """int: number of joints."""
        return self.position_lower.shape[0]


def _limit_array(name, value):
    """A per-joint bound as a 1-D float array: NaN refused, infinity meaning no bound."""
    array = number_array(name, value)
    if array.ndim != 1:
        raise ValueError(f"{name} must have 1 dimension(s), got shape {array.shape}")
    return array


def check_sample_count(count, max_points, name='times'):
    """Raise ``ValueError`` when ``count`` samples exceed ``max_points`` (before reading any)."""
    if count > max_points:
        raise ValueError(f"{name} has {count} points, more than max_points = {max_points}")


def check_duration(times, max_duration, name='times[{}]'):
    """Raise ``ValueError`` when the last of ``times`` (s) is beyond ``max_duration``.

    ``name`` formats the offending sample's index into its name in the message.
    """
    if times[-1] > max_duration:
        raise ValueError(
            f"{name.format(len(times) - 1)} = {float(times[-1])} s is beyond "
            f"max_duration = {max_duration} s"
        )


def accepted_command(samples, current, rules):
    """The command a follower makes of ``samples`` from the state ``current``, or why it refuses.

    Parameters
    ----------
    samples : Samples
        ``times`` shape (m,), >= 0, strictly increasing, relative to the trajectory's start (s);
        positions shape (m, dof) (rad); velocities and accelerations shape (m, dof) or None (zero:
        at rest at every sample).
    current : State
        Fields shape (dof,): the state commanded at the trajectory's start (rad, rad/s, rad/s^2).
    rules : AcceptanceRules

    Returns
    -------
    Trajectory
        The command from t = 0 (the trajectory's start) on: quintic Hermite pieces, at rest at its
        end and held there after it (``command.state(t)`` for any t >= 0).

    Raises
    ------
    ValueError
        Bad shapes or values, or a broken rule (module notes); the message names the rule, the
        joint and the value.
    """
    return _checked_command(samples, current, rules).trajectory


def check_acceptance(samples, current, rules, plan=None):
    """Raise the ``ValueError`` :func:`accepted_command` would raise; build no command.

    Parameters
    ----------
    samples, current, rules
        As :func:`accepted_command`.
    plan : Trajectory, optional
        The trajectory ``samples`` were taken from (``plan.sample(period)``: its states at the
        sample times). When it is polynomial of degree <= 5 only the samples that bound its
        pieces are read (module notes): O(pieces) instead of O(samples), the same verdict. A
        rational or higher-degree plan is checked from every sample.

    Notes
    -----
    A command within its limits by the Bernstein hull is never built.
    """
    piecewise_quintic = (
        plan is not None and not plan.is_rational and plan.coefficients.shape[0] <= 6
    )
    _checked_command(samples, current, rules, plan.breakpoints if piecewise_quintic else None)


class _Command:
    """The command's knot states; its trajectory is built when first asked for."""

    def __init__(self, knots, positions, velocities, accelerations):
        self.knots = knots
        self.states = (positions, velocities, accelerations)

    @cached_property
    def trajectory(self):
        return make_hermite(self.knots, *self.states)

    def state_at(self, at):
        """The command's state at time ``at`` (s), as three arrays shape (dof,)."""
        knots = self.knots
        if at >= knots[-1]:
            return State(self.states[0][-1], *(np.zeros_like(self.states[0][-1]),) * 2)
        k = int(np.searchsorted(knots, at, side='right')) - 1
        piece = make_hermite(knots[k : k + 2], *(field[k : k + 2] for field in self.states))
        return piece.state(at)


def _checked_command(samples, current, rules, plan_breakpoints=None):
    """The command, its limits checked; only from the rows bounding the plan's pieces if given."""
    rows = None if plan_breakpoints is None else _bounding_rows(samples.times, plan_breakpoints)
    times, positions, velocities, accelerations = _resting(samples, rules, rows)
    current = _checked_current(current, rules)
    _check_start(positions[0], velocities[0], current, rules)
    # Finite but huge samples (1e308) overflow the pieces' coefficients to inf or nan: no warning,
    # the limit checks refuse a command that is not finite.
    with np.errstate(over='ignore', invalid='ignore'):
        if times[0] == 0:
            offset = State(
                current.positions - positions[0],
                current.velocities - velocities[0],
                current.accelerations - accelerations[0],
            )
            blend_end = None
            if any(np.any(value != 0) for value in offset):
                blend_end = _blend_duration(offset, rules.max_acceleration)
                if rows is not None:
                    # The blend ends at a sample near this time: keep the samples around it.
                    rows = np.union1d(rows, _bounding_rows(samples.times, [blend_end]))
                    times, positions, velocities, accelerations = _resting(samples, rules, rows)
            command = _interpolant(times, positions, velocities, accelerations)
            if blend_end is not None:
                command = _blended(command, offset, blend_end)
        else:
            command = _Command(
                np.concatenate([[0.0], times]),
                np.vstack([current.positions, positions]),
                np.vstack([current.velocities, velocities]),
                np.vstack([current.accelerations, accelerations]),
            )
        # The hull of a plan's long pieces is too loose to pass: search those exactly at once.
        if rows is not None or not hermite_within(command.knots, *command.states, *_bounds(rules)):
            check_limits(command.trajectory, rules)
    return command


def _bounds(rules):
    """The limits with their slack, as :func:`hermite_within` takes them."""
    return (
        rules.position_lower - POSITION_SLACK,
        rules.position_upper + POSITION_SLACK,
        rules.max_velocity * (1 + VELOCITY_SLACK),
        None
        if rules.max_acceleration is None
        else rules.max_acceleration * (1 + ACCELERATION_SLACK),
    )


def check_limits(command, rules):
    """Raise ``ValueError`` when ``command`` leaves the range or breaks a limit (exact).

    Position is checked at the breakpoints and where the velocity is zero, velocity where the
    acceleration is zero, acceleration (when ``rules.max_acceleration``) where the jerk is zero,
    each also at the breakpoints (:func:`extreme_times`). A value that is not a number (a
    command overflowed by huge samples) breaks every limit. The message names the worst excess.
    """
    lower, upper, velocity, acceleration = _bounds(rules)
    checks = [
        ('position', 0, lower, upper, 'rad'),
        ('velocity', 1, -velocity, velocity, 'rad/s'),
    ]
    if acceleration is not None:
        checks.append(('acceleration', 2, -acceleration, acceleration, 'rad/s^2'))
    # One search for all orders; each is then judged at its own candidate times.
    candidates = extreme_times(
        command,
        [nu for _, nu, *_ in checks],
        np.stack([lower for _, _, lower, _, _ in checks]),
        np.stack([upper for _, _, _, upper, _ in checks]),
    )
    for (name, nu, lower, upper, unit), times in zip(checks, candidates):
        values = command(times, nu)
        # nan compares false with every bound: it is the worst excess of all.
        excess = np.where(np.isnan(values), np.inf, np.maximum(values - upper, lower - values))
        if np.any(excess > 0):
            k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
            raise ValueError(
                f"{name} of {rules.joint_names[j]} reaches {values[k, j]:.4f} {unit} "
                f"at t = {times[k]:.3f} s,"
                f" outside its limits [{lower[j]:.4f}, {upper[j]:.4f}] {unit}"
            )


def _bounding_rows(times, breakpoints):
    """Indices of the first two samples, the last two and those either side of each breakpoint.

    Between two of these samples no breakpoint of a piecewise quintic separates the samples, so
    its quintic Hermite interpolant through these alone is the one through all of them: on each
    span, the polynomial itself (the interpolant reproduces quintics), and across a breakpoint the
    piece between the two samples around it. The last two keep the final piece, which comes to
    rest at the last sample, as it is.
    """
    times = np.asarray(times, dtype=float)
    breakpoints = np.asarray(breakpoints, dtype=float)
    last = times.shape[0] - 1
    around = np.concatenate(
        [
            np.searchsorted(times, breakpoints, side='right') - 1,  # the last sample <= it
            np.searchsorted(times, breakpoints, side='left'),  # the first sample >= it
            [0, 1, last - 1, last],
        ]
    )
    return np.unique(np.clip(around, 0, last))


def _resting(samples, rules, rows=None):
    """The checked samples (``rows`` of them, default all), at rest at the last one."""
    times, positions, velocities, accelerations = _checked_samples(samples, rules, rows)
    _check_final_rest(velocities[-1], rules)
    # The command comes to rest at the last sample (its velocity is within tolerance of zero).
    velocities[-1] = accelerations[-1] = 0.0
    return times, positions, velocities, accelerations


def _checked_samples(samples, rules, rows=None):
    """``samples`` as float arrays (copies), velocities and accelerations zero when None.

    ``rows``: sorted indices of the samples to return (every sample is checked; only these rows
    are returned, as copies).
    """
    times = finite_array('times', samples.times, ndim=1)
    if times.size == 0:
        raise ValueError("times must hold at least one sample, got none")
    check_sample_count(times.size, rules.max_points)
    if times[0] < 0:
        raise ValueError(
            f"times must be >= 0 (relative to the start), got times[0]={float(times[0])!r}"
        )
    steps = np.diff(times)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise ValueError(
            f"times must be strictly increasing, got times[{k - 1}]={float(times[k - 1])!r} and "
            f"times[{k}]={float(times[k])!r}"
        )
    check_duration(times, rules.max_duration)
    positions = finite_array('positions', samples.positions, ndim=2)
    if positions.shape != (times.size, rules.dof):
        raise ValueError(
            f"positions must have shape ({times.size}, {rules.dof}) for {times.size} times, "
            f"got shape {positions.shape}"
        )
    arrays = [positions]
    for name in ('velocities', 'accelerations'):
        value = getattr(samples, name)
        array = np.zeros_like(positions) if value is None else finite_array(name, value, ndim=2)
        if array.shape != positions.shape:
            raise ValueError(
                f"{name} must have shape {positions.shape} like positions, got shape {array.shape}"
            )
        arrays.append(array)
    if rows is None:
        return times, positions, *(np.array(array, dtype=float) for array in arrays[1:])
    return times[rows], *(array[rows] for array in arrays)


def _checked_current(current, rules):
    fields = []
    for name, value in zip(State._fields, current):
        array = finite_array(f'current.{name}', value, ndim=1)
        if array.shape != (rules.dof,):
            raise ValueError(
                f"current.{name} has shape {array.shape}, expected ({rules.dof},) (one per joint)"
            )
        fields.append(array)
    return State(*fields)


def _check_final_rest(final_velocity, rules):
    worst = int(np.argmax(np.abs(final_velocity)))
    if abs(final_velocity[worst]) > rules.start_velocity_tolerance:
        raise ValueError(
            f"last point's velocity of {rules.joint_names[worst]} is "
            f"{float(final_velocity[worst])!r} rad/s: a trajectory must end at rest (tolerance "
            f"{rules.start_velocity_tolerance} rad/s)"
        )


def _check_start(first_positions, first_velocities, current, rules):
    """The first sample must be within tolerance of the commanded state, whatever its time."""
    for name, value, tolerance, unit in (
        ('position', current.positions - first_positions, rules.start_tolerance, 'rad'),
        (
            'velocity',
            current.velocities - first_velocities,
            rules.start_velocity_tolerance,
            'rad/s',
        ),
    ):
        worst = int(np.argmax(np.abs(value)))
        if abs(value[worst]) > tolerance:
            raise ValueError(
                f"first point's {name} of {rules.joint_names[worst]} is "
                f"{-value[worst]:+.4f} {unit} away from the commanded state "
                f"(tolerance {tolerance} {unit}): a jump is a mechanical shock"
            )


def _interpolant(times, positions, velocities, accelerations):
    """The interpolant's knots; a single sample (at rest) is held from its time."""
    if times.size == 1:
        zeros = np.zeros((2, positions.shape[1]))
        return _Command(
            np.array([times[0], times[0] + BLEND_TIME]),
            np.vstack([positions, positions]),
            zeros,
            zeros,
        )
    return _Command(times, positions, velocities, accelerations)


def _blended(command, offset, duration):
    """``command`` plus a quintic that takes ``offset`` (``current - command(0)``) to zero.

    The blend lasts ``duration`` (:func:`_blend_duration`, or up to a sample within
    ``BLEND_SNAP`` after it), also past the end of a shorter command. The sum is quintic on every
    piece between the sample times and the blend's end, so it is the Hermite interpolant of its
    own states there (exact, one piecewise polynomial for the controller and the limit check).
    """
    times = command.knots
    later = times[(times >= duration) & (times < duration + BLEND_SNAP)]
    duration = float(later[0]) if later.size else duration
    blend = _blend(offset, duration)
    # The sum's states: the command's at its knots, its own at the blend's end, plus the blend's
    # (zero from its end on).
    k = int(np.searchsorted(times, duration))
    if k < times.size and times[k] == duration:
        knots, states = times, [field.copy() for field in command.states]
    else:
        knots = np.insert(times, k, duration)
        states = [
            np.insert(field, k, value, axis=0)
            for field, value in zip(command.states, command.state_at(duration))
        ]
    inside = knots <= duration
    for field, value in zip(states, blend.state(knots[inside])):
        field[inside] += value
    return _Command(knots, *states)


def _blend(offset, duration):
    zeros = np.zeros_like(offset.positions)
    return make_hermite(
        [0.0, duration],
        [offset.positions, zeros],
        [offset.velocities, zeros],
        [offset.accelerations, zeros],
    )


def _blend_duration(offset, max_acceleration):
    """``BLEND_TIME``, lengthened until the blend alone needs at most its share of the limit."""
    duration = BLEND_TIME
    if max_acceleration is None:
        return duration
    allowed = BLEND_ACCELERATION_SHARE * max_acceleration
    while duration < BLEND_LONGEST:
        blend = _blend(offset, duration)
        times = extreme_times(blend, 2, -allowed, allowed)
        if np.all(np.abs(blend(times, 2)) <= allowed):
            break
        duration *= BLEND_GROWTH
    return duration
