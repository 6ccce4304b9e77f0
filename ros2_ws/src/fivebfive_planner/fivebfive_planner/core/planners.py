"""5-B-5 and the methods it is measured against: 3-5-3, the cubic B-spline and the min-jerk bound.

Every planner takes waypoint ``times`` (s, shape (n,), or None to let the core time the plan from
``limits``) and ``positions`` (rad, shape (n, dof)), and returns a :class:`Trajectory` that passes
through every waypoint at its time. All are affine-invariant in time, so :func:`plan_within_limits`
can slow them uniformly. ``times=None`` is timed by :mod:`~fivebfive_planner.core.timing`
(time-optimal for 5-B-5 of degree 5, resized intervals for the others); limits with joint ranges
are kept everywhere: by 5-B-5 through prescribed waypoint states, by the others or a PlanningError.
See ``docs/timing.md``.
"""

import numpy as np
from scipy.interpolate import PPoly, make_interp_spline

from .errors import PlanningError
from .fivebfive import bessel_junction_states, build_5b5, nurbs_weight_count
from .hermite import make_hermite
from .limits import check_limits, plan_within_limits, uniform_stretch
from .optimize import optimize_jerk
from .timing import TIME_OPTIMAL_MAX_WAYPOINTS, HermiteTiming, need_and_usage, resized_times
from .trajectory import Trajectory, spline_to_ppoly
from .validation import finite_array
from .validation import start_state as check_start_state
from .validation import waypoints as check_waypoints

NURBS_DEGREES = (3, 5)
OPTIMIZE_MODES = (None, 'jerk')
# Largest accepted waypoint miss of a solve, relative to max(1, largest |position|).
WAYPOINT_TOLERANCE = 1e-9


def plan_5b5(
    times, positions, *, degree=5, weights=None, limits=None, optimize=None, start_state=None
):
    """Plan the 5-B-5 trajectory: quintic, NURBS through the inner waypoints, quintic.

    Parameters
    ----------
    times : array_like, shape (n,), or None
        Strictly increasing waypoint times (s). None: the shortest plan the limits allow (degree 5
        without ``optimize``, up to ``TIME_OPTIMAL_MAX_WAYPOINTS`` waypoints: the time-optimal
        search over interval durations and waypoint states,
        :class:`~fivebfive_planner.core.timing.HermiteTiming`; otherwise resized intervals).
    positions : array_like, shape (n, dof)
        Waypoints (rad), n >= 2.
    degree : {3, 5}
        Degree of the NURBS middle segment: 5 (default) is the paper's quintic NURBS (its abstract
        and keywords); 3 the cubic one.
    weights : array_like, shape (n - 3 + degree,), optional
        NURBS weights (> 0), one per control point, shared by all joints (the curve is one NURBS in
        joint space, as in the paper). Default: all ones. Only for n >= 4.
    limits : Limits, optional
        When given, the result never exceeds them, exactly (see :func:`plan_within_limits`). With
        joint ranges the plan stays inside them everywhere: at degree 5 through prescribed
        waypoint states where the plan would leave them (``info['range_states']``), at degree 3 or
        with unequal weights a PlanningError.
    optimize : {None, 'jerk'}
        None: junction states from the Bessel rule, ``weights`` as given. ``'jerk'``: junction
        states and weights (within 0.2..5, starting from ``weights``) that minimise
        ``∫||q'''||^2 dt``, see :mod:`fivebfive_planner.core.optimize`. With ``degree=5`` this
        reaches the min-jerk bound.
    start_state : (velocity, acceleration), optional
        rad/s and rad/s^2 at the first waypoint, each shape (dof,): a plan that takes over a
        moving arm (the first quintic starts from this state; default: rest). Not with
        ``optimize='jerk'``. With ``limits`` the times are stretched by bisection (a moving start
        does not stretch with them) and a start state that itself breaks a limit is a
        PlanningError.

    Returns
    -------
    Trajectory
        ``info`` holds ``method='5b5'``, ``degree``, ``weights``, ``segment_times`` (t0, t1,
        t_{n-2}, t_{n-1}), ``junction_velocities`` and ``junction_accelerations`` (shape (2, dof),
        at t1 and t_{n-2}), ``nurbs`` (the middle :class:`NurbsCurve`, None for n < 4), when
        optimised ``optimization`` (cost before and after, iterations), with limits
        ``time_scale`` and ``limit_usage``, with ``times=None`` ``timing`` (method, durations
        before and after, iterations) and with ranges kept by prescribed states ``range_states``
        (their waypoint indices).

    Notes
    -----
    For n >= 4 (the paper's steps 1-5 of section 3.2):

    1. The NURBS (time is its parameter) interpolates waypoints 1..n-2. Its end derivatives are
       those of the parabola through the waypoint and its two neighbours: the Bessel tangent, and
       for degree 5 also the parabola's acceleration (a quintic NURBS needs both, see
       :func:`make_interp_nurbs`).
    2. The first quintic goes from rest at waypoint 0 to the NURBS's position, velocity and
       acceleration at t1; the last from the NURBS's state at t_{n-2} to rest at waypoint n-1.

    The result is C2 everywhere, at rest (zero velocity and acceleration) at both ends.

    n = 3: the NURBS shrinks to the single inner waypoint, so two quintics meet there with the
    Bessel velocity and parabola acceleration. n = 2: one rest-to-rest quintic.
    """
    times, positions = check_waypoints(times, positions)
    if degree not in NURBS_DEGREES:
        raise ValueError(f"degree must be one of {NURBS_DEGREES}, got {degree!r}")
    n = positions.shape[0]
    if weights is not None:
        if n < 4:
            raise ValueError(f"weights need n >= 4 waypoints (a NURBS middle segment), got n={n}")
        weights = finite_array('weights', weights, ndim=1)
        expected = nurbs_weight_count(n, degree)
        if weights.shape[0] != expected:
            raise ValueError(
                f"weights must have n - 3 + degree = {expected} entries "
                f"for n={n}, degree={degree}, got {weights.shape[0]}"
            )
        if np.any(weights <= 0):
            raise ValueError(f"weights must be > 0, got {weights.tolist()}")
    if optimize not in OPTIMIZE_MODES:
        raise ValueError(f"optimize must be one of {OPTIMIZE_MODES}, got {optimize!r}")
    start_state = check_start_state(start_state, positions.shape[1])
    if start_state is not None and optimize is not None:
        raise ValueError(
            f"optimize={optimize!r} plans from rest: it takes no start_state (use optimize=None)"
        )

    if limits is not None:
        check_limits(limits)
    if (
        times is None
        and limits is not None
        and degree == 5
        and optimize is None
        and n <= TIME_OPTIMAL_MAX_WAYPOINTS
    ):
        limits.assign_times(positions)  # the same checks as every planner's times=None
        return _time_optimal_5b5(positions, limits, start_state)

    def build(t, shape=None):
        junction_states, waypoint_states, plan_weights = None, None, weights
        report = None
        if optimize is not None and n > 2:
            plan_weights, junction_states, report = optimize_jerk(
                t, positions, degree, initial_weights=weights
            )
        if shape is not None:
            junction_states, waypoint_states = shape.states_for(t, junction_states)
            plan_weights = _weights_for_prescribed_states(plan_weights)
        trajectory = build_5b5(
            t,
            positions,
            degree,
            plan_weights,
            junction_states=junction_states,
            start_state=start_state,
            waypoint_states=waypoint_states,
        )
        return trajectory if report is None else trajectory.with_info(optimization=report)

    guarded = _guarded(build, '5b5', positions)
    affine = start_state is None
    timing = None
    if times is None and limits is not None:
        times, timing = resized_times(guarded, limits.assign_times(positions), limits)
    trajectory = plan_within_limits(guarded, times, positions, limits, affine=affine)
    if limits is not None and limits.has_ranges:
        if degree != 5 and limits.range_excess(trajectory) is not None:
            _raise_outside_ranges(
                trajectory,
                limits,
                f"5b5 degree {degree}",
                "use degree 5, whose waypoint states keep the ranges",
            )
        trajectory = _keep_ranges(
            lambda shape: plan_within_limits(
                lambda t: guarded(t, shape), times, positions, limits, affine=affine
            ),
            trajectory,
            times,
            positions,
            limits,
            start_state,
        )
    return trajectory if timing is None else trajectory.with_info(timing=timing)


def plan_353(times, positions, *, limits=None):
    """Plan the classic 3-5-3 trajectory, generalised to any n >= 4.

    Parameters
    ----------
    times : array_like, shape (n,), or None
        Strictly increasing waypoint times (s); None: assigned from ``limits``.
    positions : array_like, shape (n, dof)
        Waypoints (rad), n >= 4.
    limits : Limits, optional

    Returns
    -------
    Trajectory
        ``info['method'] == '353'``.

    Notes
    -----
    A cubic from rest at waypoint 0 to waypoint 1, a cubic from waypoint n-2 to rest at waypoint
    n-1, and quintics in between. For n = 4 this is the textbook 3-5-3 (14 conditions: positions,
    rest at both ends, C2 at the two junctions). Each end cubic is fixed by its three rest
    conditions and its far waypoint; its velocity and acceleration at the junction are then imposed
    on the quintic part. For n > 4 the quintic pieces are joined with C4 continuity (the quintic
    spline with those end states), which is the count that makes the system square.
    """
    times, positions = check_waypoints(times, positions, min_points=4)
    return _plan_fixed_shape(
        _guarded(lambda t: _build_353(t, positions), '353', positions), times, positions, limits
    )


def _build_353(times, positions):
    h_first, h_last = times[1] - times[0], times[-1] - times[-2]
    rise_first = positions[1] - positions[0]
    fall_last = positions[-2] - positions[-1]
    zeros = np.zeros_like(positions[0])
    # q0 + D (t/T)^3 and q_end + D' (1 - t/T)^3, in the power basis PPoly uses.
    first = np.stack([rise_first / h_first**3, zeros, zeros, positions[0]])[:, None, :]
    last = np.stack(
        [-fall_last / h_last**3, 3 * fall_last / h_last**2, -3 * fall_last / h_last, positions[-2]]
    )[:, None, :]
    start_state = [(1, 3 * rise_first / h_first), (2, 6 * rise_first / h_first**2)]
    end_state = [(1, -3 * fall_last / h_last), (2, 6 * fall_last / h_last**2)]
    middle = make_interp_spline(
        times[1:-1], positions[1:-1], k=5, bc_type=(start_state, end_state)
    )
    pieces = [
        Trajectory(PPoly.construct_fast(first, times[:2])),
        _spline_trajectory(middle),
        Trajectory(PPoly.construct_fast(last, times[-2:])),
    ]
    return Trajectory.concatenate(pieces, info={'method': '353'})


def plan_bspline(times, positions, *, limits=None):
    """Plan the paper's B-spline baseline: the natural cubic spline through all waypoints.

    Parameters
    ----------
    times : array_like, shape (n,), or None
    positions : array_like, shape (n, dof), n >= 2
    limits : Limits, optional

    Returns
    -------
    Trajectory
        ``info['method'] == 'bspline'``.

    Notes
    -----
    Natural ends (zero acceleration) leave the end velocities non-zero: the start-stop defect the
    paper shows in its Fig. 6. Kept on purpose: it is the baseline.
    """
    times, positions = check_waypoints(times, positions)

    def build(t):
        if positions.shape[0] == 2:  # a natural cubic through two points is the straight line
            spline = make_interp_spline(t, positions, k=1)
        else:
            spline = make_interp_spline(t, positions, k=3, bc_type='natural')
        return _spline_trajectory(spline, {'method': 'bspline'})

    return _plan_fixed_shape(_guarded(build, 'bspline', positions), times, positions, limits)


def plan_minjerk(times, positions, *, limits=None, start_state=None):
    """Plan the minimum-jerk interpolant: the lower bound for every rest-to-rest method.

    Parameters
    ----------
    times : array_like, shape (n,), or None
    positions : array_like, shape (n, dof), n >= 2
    limits : Limits, optional
    start_state : (velocity, acceleration), optional
        The state at the first waypoint, as in :func:`plan_5b5` (default: rest).

    Returns
    -------
    Trajectory
        ``info['method'] == 'minjerk'``.

    Notes
    -----
    Among all C2 functions through the waypoints at their times with zero velocity and acceleration
    at both ends, ``∫ ||q'''||^2 dt`` is least for the quintic spline with knots at the waypoints
    and C4 continuity there (its Euler-Lagrange equation is q^(6) = 0 on each interval; the natural
    interior conditions give C4). That is scipy's ``make_interp_spline(k=5)`` with first and second
    derivatives zero at both ends.
    """
    times, positions = check_waypoints(times, positions)
    start_state = check_start_state(start_state, positions.shape[1])
    rest = [(1, np.zeros(positions.shape[1])), (2, np.zeros(positions.shape[1]))]
    start = rest if start_state is None else [(1, start_state[0]), (2, start_state[1])]

    def build(t):
        spline = make_interp_spline(t, positions, k=5, bc_type=(start, rest))
        return _spline_trajectory(spline, {'method': 'minjerk'})

    return _plan_fixed_shape(
        _guarded(build, 'minjerk', positions), times, positions, limits, start_state is None
    )


# The planners by method name (what the node's ``method`` parameter and the demo choose from), and
# the keyword options each accepts besides ``limits``.
METHODS = {
    '5b5': plan_5b5,
    '353': plan_353,
    'bspline': plan_bspline,
    'minjerk': plan_minjerk,
}
METHOD_OPTIONS = {
    '5b5': ('degree', 'weights', 'optimize', 'start_state'),
    '353': (),
    'bspline': (),
    'minjerk': ('start_state',),
}


def plan(method, times, positions, *, limits=None, **options):
    """Plan with the planner registered as ``method``: one entry point for nodes and the demo.

    Parameters
    ----------
    method : str
        A key of :data:`METHODS`: ``'5b5'``, ``'353'``, ``'bspline'`` or ``'minjerk'``.
    times : array_like, shape (n,), or None
    positions : array_like, shape (n, dof)
    limits : Limits, optional
    **options
        The method's own options (:data:`METHOD_OPTIONS`), e.g. ``degree`` and ``optimize`` of
        :func:`plan_5b5`.

    Returns
    -------
    Trajectory
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
    unknown = sorted(set(options) - set(METHOD_OPTIONS[method]))
    if unknown:
        raise ValueError(
            f"method {method!r} has no option {unknown[0]!r} "
            f"(its options: {list(METHOD_OPTIONS[method])})"
        )
    return METHODS[method](times, positions, limits=limits, **options)


def _spline_trajectory(spline, info=None):
    """A scipy ``BSpline`` as a Trajectory, without re-checking what scipy computed."""
    ppoly = spline_to_ppoly(spline)
    return Trajectory.assemble(ppoly.c, ppoly.x, info=info)


def _guarded(build, method, positions):
    """``build`` that reports a failed solve, a non-finite result or a missed waypoint.

    Each is reported as PlanningError. An ill-conditioned solve (waypoint times far closer than
    their spread) can return finite numbers that no longer pass the waypoints; such a result is
    never returned.
    """
    tolerance = WAYPOINT_TOLERANCE * max(1.0, float(np.max(np.abs(positions))))

    def guarded_build(times, *options):
        try:
            trajectory = build(times, *options)
        except np.linalg.LinAlgError as error:
            raise PlanningError(
                f"{method}: the interpolation system is singular ({error})"
            ) from error
        # Finite coefficients mean finite values: a NURBS denominator with weights > 0 never
        # vanishes.
        if not np.all(np.isfinite(trajectory.coefficients)):
            raise PlanningError(
                f"{method}: the solve produced a non-finite trajectory (ill-conditioned times)"
            )
        miss = np.abs(trajectory(times) - positions)
        if np.max(miss) > tolerance:
            i, j = np.unravel_index(np.argmax(miss), miss.shape)
            raise PlanningError(
                f"{method}: the solve misses waypoint {i} (joint {j}) by {miss[i, j]:.3g} rad, "
                f"more than {tolerance:.3g} (ill-conditioned times)"
            )
        return trajectory

    return guarded_build


# -- timing and ranges ---------------------------------------------------------------------------
_EXACT_ROUNDS = 8  # per-interval corrections of the sampled time-optimal search
_RANGE_SHRINKS = 6  # shrinks of a state that carries a joint out of range, before rest
_RANGE_SHRINK = 0.7  # the factor of each
_EXACT_ENOUGH = 1.01  # an interval this close to its limits is left to the uniform stretch


def _plan_fixed_shape(build, times, positions, limits, affine=True):
    """A planner whose shape its times fix: resized times when none are given, ranges checked.

    Their shape has no free control, so a plan that leaves the ranges is a PlanningError.
    """
    timing = None
    if times is None and limits is not None:
        times, timing = resized_times(build, limits.assign_times(positions), limits)
    trajectory = plan_within_limits(build, times, positions, limits, affine=affine)
    if limits is not None and limits.range_excess(trajectory) is not None:
        _raise_outside_ranges(
            trajectory,
            limits,
            trajectory.info.get('method', '?'),
            "its shape has no free control; 5b5 keeps the ranges through its waypoint states",
        )
    return trajectory if timing is None else trajectory.with_info(timing=timing)


class _PrescribedStates:
    """5-B-5 waypoint states prescribed at ``base_times`` (rad/s, rad/s^2), for any stretch.

    A uniform stretch of the times by s divides velocities by s and accelerations by s^2, so a
    prescribed plan keeps its shape when :func:`plan_within_limits` slows it.
    """

    def __init__(self, positions, base_times, prescribed, velocities, accelerations):
        self.positions = positions
        self.base_times = base_times
        self.prescribed = prescribed
        self.velocities = velocities
        self.accelerations = accelerations

    def states_for(self, times, junction_states):
        """``(junction_states, waypoint_states)`` for :func:`build_5b5` at ``times``.

        ``junction_states`` are the defaults (None: Bessel) where t1 or t_{n-2} is not
        prescribed.
        """
        scale = (times[-1] - times[0]) / (self.base_times[-1] - self.base_times[0])
        velocities, accelerations = self.velocities / scale, self.accelerations / scale**2
        n = len(self.prescribed)
        if junction_states is None:
            junction_states = bessel_junction_states(times, self.positions)
        junction_v, junction_a = (np.array(x, dtype=float) for x in junction_states)
        for row, waypoint in ((0, 1), (1, n - 2)):
            if self.prescribed[waypoint]:
                junction_v[row], junction_a[row] = velocities[waypoint], accelerations[waypoint]
        inside = np.flatnonzero(self.prescribed[2 : n - 2]) + 2
        return (junction_v, junction_a), (inside, velocities[inside], accelerations[inside])


def _weights_for_prescribed_states(weights):
    """Weights usable with prescribed states: None (equal weights cancel) or a PlanningError.

    Each prescribed state adds control points, so unequal weights no longer fit.
    """
    if weights is None or np.ptp(weights) == 0:
        return None
    raise PlanningError(
        "5b5: keeping the joint ranges needs prescribed waypoint states, which add NURBS control "
        f"points, and the weights {np.round(weights, 3).tolist()} are not all equal: plan "
        "without weights (or without optimize='jerk' at degree 3)"
    )


def _raise_outside_ranges(trajectory, limits, method, advice):
    excess, when, joint, value, bound = limits.range_excess(trajectory)
    limit = getattr(limits, bound)
    raise PlanningError(
        f"{method}: the plan leaves the range of joint {joint} at t = {when:.6g} s: "
        f"{value:.6g} rad beyond {bound} = {np.broadcast_to(limit, (trajectory.dof,))[joint]:.6g} "
        f"rad by {excess:.3g} rad ({advice})"
    )


def _waypoint_times(trajectory, times):
    """The waypoint times of a plan of ``times`` after its uniform ``time_scale``."""
    scale = trajectory.info.get('time_scale', 1.0)
    return times[0] + (times - times[0]) * scale, scale


def _keep_ranges(plan_at, trajectory, times, positions, limits, start_state):
    """5-B-5 inside the ranges through its shape: prescribed waypoint states where it leaves them.

    Parameters
    ----------
    plan_at : callable
        ``plan_at(states) -> Trajectory``: the plan (limits applied) with these
        :class:`_PrescribedStates` at ``times``.
    trajectory : Trajectory
        The plan without prescribed states.

    Notes
    -----
    Where joint j leaves its range between waypoints i and i + 1, the end nearer in time to where
    it leaves (if interior; the other one once that holds joint j at rest) gets prescribed
    states: the plan's own there, with joint j's velocity and acceleration shrunk by
    ``_RANGE_SHRINK`` (``_RANGE_SHRINKS`` times, then set to rest). A piece whose ends hold
    joint j at rest is a monotone quintic for it, so at worst (every state of the joint at rest)
    joint j moves monotonically from waypoint to waypoint and stays inside: the loop ends within
    ``(_RANGE_SHRINKS + 1) n dof`` rounds. Only a moving start state can make the first piece
    leave anyway.
    """
    n, dof = positions.shape
    prescribed = np.zeros(n, dtype=bool)
    velocities, accelerations = np.zeros((n, dof)), np.zeros((n, dof))
    shrinks = np.zeros((n, dof), dtype=int)
    for _ in range((_RANGE_SHRINKS + 1) * n * dof + 1):
        leaving, joints = limits.range_violations(trajectory)
        if leaving.size == 0:
            return trajectory.with_info(range_states=np.flatnonzero(prescribed))
        scaled, scale = _waypoint_times(trajectory, times)
        changed = False
        ends = []
        for when, joint in zip(leaving, joints):
            # The end nearest in time to where the joint leaves first; the farther one only
            # once the nearer holds the joint at rest.
            inner = sorted(
                (w for w in _piece_ends(scaled, when) if 0 < w < n - 1),
                key=lambda w: abs(scaled[w] - when),
            )
            moving = [
                w
                for w in inner
                if velocities[w, joint] or accelerations[w, joint] or not prescribed[w]
            ]
            ends += [(w, joint) for w in moving[:1]]
        for waypoint, joint in dict.fromkeys(ends):  # each (waypoint, joint) once a round
            if not prescribed[waypoint]:
                # The plan's own states first: prescribed as they are, they change nothing.
                prescribed[waypoint] = True
                velocities[waypoint] = trajectory(scaled[waypoint], 1) * scale
                accelerations[waypoint] = trajectory(scaled[waypoint], 2) * scale**2
            if velocities[waypoint, joint] or accelerations[waypoint, joint]:
                factor = _RANGE_SHRINK if shrinks[waypoint, joint] < _RANGE_SHRINKS else 0.0
                shrinks[waypoint, joint] += 1
                velocities[waypoint, joint] *= factor
                accelerations[waypoint, joint] *= factor
                changed = True
        if not changed:
            _raise_outside_ranges(
                trajectory,
                limits,
                '5b5',
                "the start state carries it out"
                if start_state is not None
                else "no waypoint state left to hold it",
            )
        trajectory = plan_at(
            _PrescribedStates(positions, times, prescribed, velocities, accelerations)
        )
    _raise_outside_ranges(trajectory, limits, '5b5', "prescribed states did not bring it inside")


def _time_optimal_5b5(positions, limits, start_state):
    """5-B-5 (degree 5) with the waypoint times and states of the time-optimal search.

    :class:`~fivebfive_planner.core.timing.HermiteTiming` searches on sampled peaks; here each
    interval is then corrected by its exact need (and a state that takes it out of a range is set
    to rest) until every interval meets every limit exactly, and a uniform stretch makes the whole
    plan exact (:func:`uniform_stretch` from the last exact peaks; from a moving start
    :func:`plan_within_limits`' bisection). With a state
    prescribed at every waypoint the 5-B-5 plan is the quintic Hermite interpolant of those
    states, so the corrections and the stretch work on that (:func:`make_hermite`, no NURBS
    solve) and the 5-B-5 plan is built once, at the final times.
    """
    n = positions.shape[0]
    search = HermiteTiming(positions, limits, start_state)
    found = search.solve()

    def build(t, shape):
        junction_states, waypoint_states = (None, None) if n == 2 else shape.states_for(t, None)
        return build_5b5(
            t,
            positions,
            5,
            junction_states=junction_states,
            start_state=start_state,
            waypoint_states=waypoint_states,
        )

    guarded = _guarded(build, '5b5', positions)
    if found is None:
        # No duration of the first interval fits from the start state: the stretch says so when
        # it breaks a limit; otherwise it carries a joint out of range.
        trajectory = plan_within_limits(
            lambda t: guarded(t, _at_rest(positions, t)),
            limits.assign_times(positions),
            positions,
            limits,
            affine=False,
        )
        if limits.range_excess(trajectory) is not None:
            _raise_outside_ranges(trajectory, limits, '5b5', "the start state carries it out")
        return trajectory
    times, velocities, accelerations, report = found
    prescribed = np.ones(n, dtype=bool)
    prescribed[[0, -1]] = False
    intervals = np.diff(times)
    corrections = 0
    range_rounds = 0
    usage = None  # of the plan at ``times``, once measured
    while range_rounds <= velocities.size:
        shape = _PrescribedStates(positions, times, prescribed, velocities, accelerations)
        trajectory = _hermite_with(times, shape, start_state)
        leaving, joints = limits.range_violations(trajectory)
        if leaving.size:
            # Hold each joint at rest at both ends of the pieces where it leaves (a piece with
            # both ends at rest is monotone) and search again: each round holds a new state.
            range_rounds += 1
            for when, joint in zip(leaving, joints):
                search.hold(_piece_ends(times, when), joint)
            refined = search.refine()
            if refined is None:
                break  # cannot happen from rest; the check below reports it
            times, velocities, accelerations = refined
            intervals = np.diff(times)
            continue
        need, usage = need_and_usage(trajectory, limits)
        if need.max() <= _EXACT_ENOUGH or corrections == _EXACT_ROUNDS:
            break  # the uniform stretch below takes the rest
        usage = None
        intervals = intervals * np.maximum(need, 1.0)
        corrections += 1
        times = np.concatenate([[0.0], np.cumsum(intervals)])
    shape = _PrescribedStates(positions, times, prescribed, velocities, accelerations)
    if start_state is None and usage is not None:
        # From rest the plan stretches uniformly with its times: the peaks just measured give
        # the exact factor (the Hermite interpolant is not built again).
        scale = uniform_stretch(usage, speed_up=True)
        final_times, usage = times * scale, usage.stretched(scale)
    else:
        stretched = plan_within_limits(
            lambda t: _hermite_with(t, shape, start_state),
            times,
            positions,
            limits,
            affine=start_state is None,
            tighten=True,
        )
        final_times, scale = _waypoint_times(stretched, times)
        usage = stretched.info['limit_usage']
    trajectory = guarded(final_times, shape).with_info(time_scale=scale, limit_usage=usage)
    if limits.range_excess(trajectory) is not None:
        _raise_outside_ranges(
            trajectory, limits, '5b5', "the time-optimal states could not be brought inside"
        )
    report.update(
        exact_corrections=corrections, range_corrections=range_rounds, duration=trajectory.duration
    )
    return trajectory.with_info(timing=report)


def _hermite_with(times, shape, start_state):
    """The quintic Hermite interpolant of ``shape``'s states at ``times``, every one prescribed.

    The same trajectory as :func:`build_5b5` with those states (from ``start_state``, or rest, at
    the first waypoint to rest at the last), without the NURBS solve.
    """
    scale = (times[-1] - times[0]) / (shape.base_times[-1] - shape.base_times[0])
    velocities, accelerations = shape.velocities / scale, shape.accelerations / scale**2
    velocities[[0, -1]] = accelerations[[0, -1]] = 0.0
    if start_state is not None:
        velocities[0], accelerations[0] = start_state
    return make_hermite(times, shape.positions, velocities, accelerations)


def _piece_ends(times, when):
    """The waypoints at the ends of the piece holding time ``when``, both pieces at a waypoint."""
    n = len(times)
    piece = int(np.clip(np.searchsorted(times, when, side='right') - 1, 0, n - 2))
    ends = {piece, piece + 1}
    if piece > 0 and abs(when - times[piece]) <= 1e-9 * max(1.0, abs(times[-1])):
        ends.add(piece - 1)
    return sorted(ends)


def _at_rest(positions, times):
    n, dof = positions.shape
    return _PrescribedStates(
        positions, times, np.ones(n, dtype=bool), np.zeros((n, dof)), np.zeros((n, dof))
    )
