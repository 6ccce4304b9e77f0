"""The 5-B-5 math core: numpy and scipy only (no ROS, no simulator, no plotting).

Every planner returns an immutable :class:`Trajectory`; bad input raises ``ValueError`` naming the
argument and value, numerical failure raises :class:`PlanningError`.
"""

from .errors import PlanningError
from .limits import Limits, LimitUsage
from .metrics import Metrics, metrics
from .nurbs import NurbsCurve, make_interp_nurbs
from .planners import METHODS, plan, plan_5b5, plan_353, plan_bspline, plan_minjerk
from .quintic import quintic_segment
from .trajectory import Samples, State, Trajectory

__all__ = [
    'NurbsCurve',
    'make_interp_nurbs',
    'quintic_segment',
    'plan',
    'METHODS',
    'plan_5b5',
    'plan_353',
    'plan_bspline',
    'plan_minjerk',
    'Trajectory',
    'Samples',
    'State',
    'Limits',
    'LimitUsage',
    'metrics',
    'Metrics',
    'PlanningError',
]
