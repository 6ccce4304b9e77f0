"""The compared methods: their catalogue, the common waypoint times and the smoothness analysis.

A :class:`Method` is one planner configuration: the core plans it
(``fivebfive_planner.core.plan``) and the planner node gets the same settings as parameters.
:func:`common_times` finds waypoint times that every method keeps within the limits;
:func:`smoothness` gives the core's figures of a plan.
"""

import time
from dataclasses import dataclass

import numpy as np
from fivebfive_planner.core import YOUBOT, PlanningError, metrics
from fivebfive_planner.core import plan as core_plan
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters

from .errors import DemoError

# The youBot's default limits: the planner node's defaults too, so both plan the same trajectories.
LIMITS = YOUBOT.limits
# Stretch a hair beyond the exact factor, so rounding (e.g. times sent as nanoseconds) stays within
# limits.
TIME_SCALE_MARGIN = 1e-6


# The node parameters a method sets, at the node's defaults: every method sets all of them, so none
# is left over from the method before.
_METHOD_PARAMETERS = {
    spec.name: spec.default
    for spec in PLANNER_PARAMETERS
    if spec.name in ('method', 'nurbs_degree', 'optimize')
}
_DEFAULTS = {spec.name: spec.default for spec in PLANNER_PARAMETERS}


@dataclass(frozen=True)
class Method:
    """One planner configuration of the comparison: node parameters, and the same in the core.

    The node's own settings code turns the parameters into the core's options, so the demo's plans
    and the node's are made with the same settings by construction.

    Attributes
    ----------
    key : str
        Short name (``--methods``, file names, metrics.json).
    label : str
        For tables and legends.
    planner : str
        The planner node's ``method`` parameter (the core's method name).
    overrides : tuple of (str, value)
        Further node parameters, e.g. ``(('nurbs_degree', 3), ('optimize', 'jerk'))``; the others
        stay at the node's defaults.
    """

    key: str
    label: str
    planner: str
    overrides: tuple = ()

    def parameters(self):
        """The planner node's parameters for this method, name -> value."""
        return {**_METHOD_PARAMETERS, 'method': self.planner, **dict(self.overrides)}

    def options(self):
        """The core planner's options for this method, as the node derives them."""
        return settings_from_parameters({**_DEFAULTS, **self.parameters()}).method_options()

    def plan(self, times, positions, limits=LIMITS):
        """The core's plan with the planner node's settings: a Trajectory (see the planners' docs).

        Raises
        ------
        DemoError
            When the method cannot plan these waypoints (e.g. 3-5-3 needs at least 4), saying so.
        """
        try:
            return core_plan(self.planner, times, positions, limits=limits, **self.options())
        except (ValueError, PlanningError) as error:
            raise DemoError(
                f"{self.label} cannot plan these waypoints: {error} (leave it out with --methods)"
            ) from error


METHODS = {
    method.key: method
    for method in (
        Method('5b5', '5-B-5', '5b5'),
        Method(
            '5b5-opt5', '5-B-5 opt. (quintic)', '5b5', (('nurbs_degree', 5), ('optimize', 'jerk'))
        ),
        Method(
            '5b5-opt3', '5-B-5 opt. (cubic)', '5b5', (('nurbs_degree', 3), ('optimize', 'jerk'))
        ),
        Method('353', '3-5-3', '353'),
        Method('bspline', 'B-spline', 'bspline'),
        Method('minjerk', 'min-jerk (bound)', 'minjerk'),
    )
}
QUICK_METHODS = ('5b5', '353')
BOUND = METHODS['minjerk']


def common_times(taught, methods, limits=LIMITS):
    """Waypoint times every method can keep within ``limits``, and what each method needed.

    Parameters
    ----------
    taught : TaughtWaypoints
    methods : sequence of Method
    limits : Limits

    Returns
    -------
    times : ndarray, shape (n,)
        s from 0: the file's times (or, when it has none, times assigned from the limits),
        stretched uniformly by the largest factor any method needs to respect the limits (1 when
        none does).
    needed : dict of str to float
        Method key -> the uniform stretch that method alone needs at the file's (assigned) times;
        <= 1 means it fits (for assigned times, < 1 means it could go faster).
    """
    assigned = taught.times is None
    times = limits.assign_times(taught.positions) if assigned else taught.times
    # The exact stretch at which each method meets its tightest limit (the planners' own rule).
    needed = {
        method.key: float(limits.scale_factor(method.plan(times, taught.positions, limits=None)))
        for method in methods
    }
    stretch = max(needed.values()) if assigned else max(1.0, max(needed.values()))
    if stretch != 1.0:
        stretch *= 1.0 + TIME_SCALE_MARGIN
    return times * stretch, needed


def smoothness(trajectory, times, positions, bound_jerk, limits=LIMITS):
    """The core's figures of one planned trajectory, JSON-ready.

    Parameters
    ----------
    trajectory : Trajectory
    times : ndarray, shape (n,)
    positions : ndarray, shape (n, dof)
    bound_jerk : float
        ``∫||q'''||^2 dt`` of the min-jerk plan through the same waypoints (rad^2/s^5).
    limits : Limits
        The arm's, for the peak fraction of each.

    Returns
    -------
    dict
        Per-joint lists (``peak_velocity`` ...; ``boundary_velocity`` rows start and end) and the
        largest over joints (``*_max``), ``jerk_squared_integral`` and ``jerk_ratio_to_minjerk``,
        the largest acceleration and jerk jumps, the waypoint error, the duration and the peak
        fraction of each limit.
    """
    figures = metrics(trajectory, (times, positions)).as_dict()
    usage = limits.usage(trajectory)
    figures.update(
        boundary_velocity_max=np.max(figures['boundary_velocity'], axis=1).tolist(),
        boundary_acceleration_max=np.max(figures['boundary_acceleration'], axis=1).tolist(),
        peak_velocity_max=max(figures['peak_velocity']),
        peak_acceleration_max=max(figures['peak_acceleration']),
        peak_jerk_max=max(figures['peak_jerk']),
        jerk_ratio_to_minjerk=figures['jerk_squared_integral'] / bound_jerk,
        limit_fraction={
            kind: float(np.max(fractions)) for kind, fractions in usage._asdict().items()
        },
    )
    return figures


def timed_plan(method, times, positions, limits=LIMITS):
    """The method's core plan at the common times, and the planning time (s, best of 3 runs)."""
    best, trajectory = np.inf, None
    for _ in range(3):
        started = time.perf_counter()
        trajectory = method.plan(times, positions, limits)
        best = min(best, time.perf_counter() - started)
    return trajectory, best
