"""Kinematic limits and uniform time scaling that makes any planned trajectory respect them."""

from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np

from .errors import PlanningError
from .extremes import extreme_times, peak_abs
from .validation import finite_array, number_array

# The derivative order of each limit, and the power by which a uniform time scaling s divides it.
_ORDERS = (('max_velocity', 1), ('max_acceleration', 2), ('max_jerk', 3))
# Peak |v|, |a|, |j| of the rest-to-rest quintic over distance D in time T:
# 15/8 D/T, 10/sqrt(3) D/T^2, 60 D/T^3. They give each interval a duration before the exact
# scaling (Notes of assign_times).
_REST_TO_REST_PEAKS = (15 / 8, 10 / np.sqrt(3), 60.0)
_RANGE_FIELDS = ('position_lower', 'position_upper')
# A plan may touch a range end to rounding error (rad: the interpolation solves leave a few nrad
# at a waypoint on a bound); beyond it it leaves the range.
RANGE_TOLERANCE = 1e-8
# What ranges_for_dof gives a joint without a range (rad): finite, so that a range's middle and
# half width stay numbers in the timing search, and beyond any position a motion reaches.
UNREACHABLE_POSITION = 1e300
_FIELDS = tuple(name for name, _ in _ORDERS) + _RANGE_FIELDS
_MIN_INTERVAL = 1e-3
# Bisection of a non-uniform stretch: doublings to bracket it, and the relative width to stop at.
_BRACKET_STEPS = 60
_STRETCH_RTOL = 1e-6


class LimitUsage(NamedTuple):
    """Peak over limit, per joint (0 where a joint is unlimited); > 1 means the limit is broken."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    def scale_factor(self):
        """``max(v / v_max, sqrt(a / a_max), cbrt(j / j_max))``, as :meth:`Limits.scale_factor`."""
        return float(
            max(
                np.max(self.velocity),
                np.sqrt(np.max(self.acceleration)),
                np.cbrt(np.max(self.jerk)),
            )
        )

    def stretched(self, scale):
        """The usage once time is stretched uniformly by ``scale``: v / s, a / s^2, j / s^3."""
        return LimitUsage(
            self.velocity / scale, self.acceleration / scale**2, self.jerk / scale**3
        )


@dataclass(frozen=True, eq=False)
class Limits:
    """Per-joint kinematic limits and joint ranges; None means unlimited.

    Parameters
    ----------
    max_velocity : float or array_like, shape (dof,), optional
        rad/s, > 0.
    max_acceleration : float or array_like, shape (dof,), optional
        rad/s^2, > 0.
    max_jerk : float or array_like, shape (dof,), optional
        rad/s^3, > 0.
    position_lower, position_upper : float or array_like, shape (dof,), optional
        The joint ranges (rad), both or neither, ``position_lower < position_upper``: plans stay
        inside them everywhere, not only at the waypoints (see :func:`plan_within_limits`). A
        joint without a range (a continuous joint beside ranged ones) has ``-inf`` and ``inf``;
        a range has two finite ends or none.
    """

    max_velocity: Optional[np.ndarray] = None
    max_acceleration: Optional[np.ndarray] = None
    max_jerk: Optional[np.ndarray] = None
    position_lower: Optional[np.ndarray] = None
    position_upper: Optional[np.ndarray] = None

    def __post_init__(self):
        for name, _ in _ORDERS:
            array = self._frozen_vector(name)
            if array is not None and np.any(array <= 0):
                raise ValueError(f"limits.{name} must be > 0, got {array.tolist()}")
        lower, upper = (self._frozen_vector(name, infinite=True) for name in _RANGE_FIELDS)
        if (lower is None) != (upper is None):
            given, missing = _RANGE_FIELDS if upper is None else _RANGE_FIELDS[::-1]
            raise ValueError(f"limits.{given} needs limits.{missing} too (a range has two ends)")
        if lower is not None:
            if lower.shape != upper.shape and 1 not in (lower.shape[0], upper.shape[0]):
                raise ValueError(
                    f"limits.position_lower {lower.shape} and position_upper {upper.shape} "
                    f"must have the same number of joints"
                )
            low, high = np.broadcast_arrays(lower, upper)
            crossed = np.flatnonzero(~(low < high))
            if crossed.size:
                j = int(crossed[0])
                raise ValueError(
                    f"limits.position_lower must be below position_upper, got "
                    f"{low[j]} >= {high[j]} for joint {j}"
                )
            half_open = np.flatnonzero(np.isinf(low) != np.isinf(high))
            if half_open.size:
                j = int(half_open[0])
                raise ValueError(
                    f"limits.position_lower and position_upper of joint {j} must both be finite "
                    f"or be -inf and inf (no range), got [{low[j]}, {high[j]}]"
                )

    def _frozen_vector(self, name, infinite=False):
        """Field ``name`` as a read-only float vector (or None), stored back on the instance.

        ``infinite``: whether infinities are allowed (NaN never is).
        """
        value = getattr(self, name)
        if value is None:
            return None
        check = number_array if infinite else finite_array
        # A copy: freezing it must not freeze (or alias) the caller's array.
        array = np.atleast_1d(check(f"limits.{name}", value)).copy()
        if array.ndim != 1:
            raise ValueError(
                f"limits.{name} must be a scalar or shape (dof,), got shape {array.shape}"
            )
        array.setflags(write=False)
        object.__setattr__(self, name, array)
        return array

    def __eq__(self, other):
        # Arrays compare element-wise, so the dataclass's tuple equality would be ambiguous.
        if not isinstance(other, Limits):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, name), getattr(other, name))
            if getattr(self, name) is not None and getattr(other, name) is not None
            else getattr(self, name) is getattr(other, name)
            for name in _FIELDS
        )

    __hash__ = None

    def for_dof(self, dof):
        """The limits as ``[(order, array shape (dof,)), ...]`` for the set ones.

        Checks their size.
        """
        result = []
        for name, order in _ORDERS:
            value = getattr(self, name)
            if value is None:
                continue
            if value.shape[0] not in (1, dof):
                raise ValueError(
                    f"limits.{name} has {value.shape[0]} entries "
                    f"but the waypoints have {dof} joints"
                )
            result.append((order, np.broadcast_to(value, (dof,))))
        return result

    @property
    def has_ranges(self):
        """bool: True when joint ranges are set."""
        return self.position_lower is not None

    def ranges_for_dof(self, dof):
        """``(lower, upper)``, each shape (dof,), or None without ranges; checks their size.

        A joint without a range gets ``-UNREACHABLE_POSITION`` and ``UNREACHABLE_POSITION``.
        """
        if not self.has_ranges:
            return None
        for name in _RANGE_FIELDS:
            if getattr(self, name).shape[0] not in (1, dof):
                raise ValueError(
                    f"limits.{name} has {getattr(self, name).shape[0]} entries "
                    f"but the waypoints have {dof} joints"
                )
        return tuple(
            np.broadcast_to(
                np.clip(getattr(self, name), -UNREACHABLE_POSITION, UNREACHABLE_POSITION), (dof,)
            )
            for name in _RANGE_FIELDS
        )

    def range_excess(self, trajectory):
        """Where the trajectory leaves the ranges by the most (exact), or None when it stays in.

        Returns
        -------
        tuple (excess, time, joint, value, bound name) or None
            ``excess`` in rad (> ``RANGE_TOLERANCE``), the time (s) and joint where it happens.
        """
        found = self._range_extremes(trajectory)
        if found is None:
            return None
        times, values, below, above = found
        worst = np.maximum(below, above)
        k, j = np.unravel_index(int(np.argmax(worst)), worst.shape)
        if worst[k, j] <= RANGE_TOLERANCE:
            return None
        bound = 'position_lower' if below[k, j] >= above[k, j] else 'position_upper'
        return float(worst[k, j]), float(times[k]), int(j), float(values[k, j]), bound

    def range_violations(self, trajectory):
        """Every time and joint at which the trajectory is outside its ranges (exact extremes).

        Returns
        -------
        times : ndarray, shape (k,)
            s; one per piece and joint that leaves a range.
        joints : ndarray of int, shape (k,)
        """
        found = self._range_extremes(trajectory)
        if found is None:
            return np.zeros(0), np.zeros(0, dtype=np.intp)
        times, _, below, above = found
        outside = np.maximum(below, above) > RANGE_TOLERANCE
        k, j = np.nonzero(outside)
        piece = np.clip(
            np.searchsorted(trajectory.breakpoints, times[k], side='right') - 1,
            0,
            len(trajectory.breakpoints) - 2,
        )
        _, first = np.unique(np.stack([j, piece]), axis=1, return_index=True)
        return times[k[first]], j[first]

    def _range_extremes(self, trajectory):
        """Candidate times of the position extremes and how far below / above the range each is."""
        ranges = self.ranges_for_dof(trajectory.dof)
        if ranges is None:
            return None
        lower, upper = ranges
        times = extreme_times(trajectory, 0, lower, upper)
        values = trajectory(times)
        return times, values, lower - values, values - upper

    def usage(self, trajectory):
        """Peak over limit per joint and derivative.

        Returns
        -------
        LimitUsage
            Each field shape (dof,); 0 where unlimited.
        """
        usage = np.zeros((3, trajectory.dof))
        limited = self.for_dof(trajectory.dof)
        if limited:
            orders = [order for order, _ in limited]
            peaks = peak_abs(trajectory, orders)  # one pass for all orders
            usage[np.array(orders) - 1] = peaks / np.array([limit for _, limit in limited])
        return LimitUsage(*usage)

    def scale_factor(self, trajectory):
        """The uniform time scaling s that brings the largest peak exactly onto its limit.

        ``s = max(v / v_max, sqrt(a / a_max), cbrt(j / j_max))`` over joints: stretching time by s
        divides velocity by s, acceleration by s^2 and jerk by s^3. 0 when nothing is limited or
        the trajectory does not move.
        """
        return self.usage(trajectory).scale_factor()

    def assign_times(self, positions):
        """Waypoint times from the limits, before exact scaling.

        Parameters
        ----------
        positions : ndarray, shape (n, dof)

        Returns
        -------
        ndarray, shape (n,)
            Starting at 0 s.

        Notes
        -----
        Each interval gets the time a rest-to-rest quintic over the largest joint step would need
        to stay within every limit (at least 1 ms, so repeated waypoints keep strictly increasing
        times). The planner then scales the whole trajectory so its tightest limit is met exactly.
        """
        limits = self.for_dof(positions.shape[1])
        if not limits:
            raise ValueError(
                "times=None needs at least one limit to assign times from, got Limits() with none"
            )
        steps = np.abs(np.diff(positions, axis=0))  # (n - 1, dof)
        intervals = np.full(steps.shape[0], _MIN_INTERVAL)
        for order, limit in limits:
            needed = (_REST_TO_REST_PEAKS[order - 1] * steps / limit) ** (1.0 / order)
            intervals = np.maximum(intervals, needed.max(axis=1))
        return np.concatenate([[0.0], np.cumsum(intervals)])


def check_limits(limits):
    """Raise ValueError unless ``limits`` is a :class:`Limits` (None is checked by the caller)."""
    if not isinstance(limits, Limits):
        raise ValueError(f"limits must be a Limits instance or None, got {type(limits).__name__}")


def plan_within_limits(build, times, positions, limits, affine=True, tighten=False):
    """Run a planner's ``build(times)`` so the result honours ``limits``.

    Parameters
    ----------
    build : callable
        ``build(times) -> Trajectory`` for validated ``positions``.
    times : ndarray, shape (n,) or None
        Given times are only ever slowed down; None means assign them from the limits and then
        scale them so the tightest limit is met exactly (faster or slower).
    positions : ndarray, shape (n, dof)
    limits : Limits or None
    affine : bool
        True when ``build``'s result stretches uniformly with its ``times`` (every planner from
        rest): the exact factor then follows from the peaks. False (a plan from a moving start,
        whose start velocity does not stretch): the smallest factor is found by bisection.
    tighten : bool
        Given times may also be sped up, so the tightest limit is met exactly (for times a
        timing search found, whose limits are met with a little to spare).

    Returns
    -------
    Trajectory
        With ``info['time_scale']``: the factor applied to the input (or assigned) times, and
        ``info['limit_usage']``: its :meth:`Limits.usage` (exact), for reports.
    """
    if limits is None:
        if times is None:
            raise ValueError("times=None needs limits to assign times from, got limits=None")
        return build(times).with_info(time_scale=1.0)
    check_limits(limits)
    assigned = times is None or tighten
    if times is None:
        times = limits.assign_times(positions)
    limits.for_dof(positions.shape[1])
    if not affine:
        return _smallest_feasible_stretch(build, times, limits, assigned)
    trajectory = build(times)
    usage = limits.usage(trajectory)
    scale = uniform_stretch(usage, speed_up=assigned)
    if scale == 1.0:
        return trajectory.with_info(time_scale=1.0, limit_usage=usage)
    stretched = build(times[0] + (times - times[0]) * scale)
    return stretched.with_info(time_scale=scale, limit_usage=usage.stretched(scale))


def uniform_stretch(usage, speed_up):
    """The factor that stretches a plan of this :class:`LimitUsage` exactly onto its limits.

    A plan stretched uniformly in time by s has its velocity divided by s, acceleration by s^2
    and jerk by s^3 (:meth:`LimitUsage.stretched`), exactly: no second measurement is needed.
    A hair more than exact, so rounding never leaves a peak a few ulps over its limit. 1 when
    the plan does not move, or is within its limits and may not be sped up (``speed_up``
    False).
    """
    scale = usage.scale_factor()
    if scale == 0.0 or (scale <= 1.0 and not speed_up):
        return 1.0
    return scale * (1.0 + 1e-9)


def _smallest_feasible_stretch(build, times, limits, assigned):
    """The plan at the smallest uniform stretch of ``times`` that meets ``limits`` (bisection).

    Given times are only slowed down; assigned times may also be sped up. A stretch far beyond
    any motion's need (2^60) still breaking a limit means the fixed start state breaks it.
    """
    start = times[0]

    def plan_at(scale):
        trajectory = build(start + (times - start) * scale)
        usage = limits.usage(trajectory)
        return trajectory.with_info(limit_usage=usage), usage.scale_factor() <= 1.0

    trajectory, feasible = plan_at(1.0)
    if feasible and not assigned:
        return trajectory.with_info(time_scale=1.0)
    slow, fast = (1.0, None) if feasible else (None, 1.0)
    for _ in range(_BRACKET_STEPS):
        if slow is not None and fast is not None:
            break
        scale = fast * 2.0 if slow is None else slow / 2.0
        candidate, feasible = plan_at(scale)
        if feasible:
            slow, trajectory = scale, candidate
        else:
            fast = scale
    if slow is None:
        raise PlanningError(
            f"no uniform stretch up to 2^{_BRACKET_STEPS} meets the limits: the start state "
            f"itself breaks them (peaks {limits.scale_factor(trajectory):.6g} times the limits)"
        )
    while fast is not None and slow / fast - 1.0 > _STRETCH_RTOL:
        scale = np.sqrt(slow * fast)
        candidate, feasible = plan_at(scale)
        if feasible:
            slow, trajectory = scale, candidate
        else:
            fast = scale
    return trajectory.with_info(time_scale=slow)
