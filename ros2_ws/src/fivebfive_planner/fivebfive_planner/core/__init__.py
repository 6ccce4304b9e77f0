"""The 5-B-5 math core: numpy and scipy only (no ROS, no simulator, no plotting).

Every planner returns an immutable :class:`Trajectory`; bad input raises ``ValueError`` naming the
argument and value, numerical failure raises :class:`PlanningError`.

What the nodes and the simulator use is exported here: the planners and their results, the
follower contract (what a trajectory follower accepts and commands, :mod:`.follower_contract`),
the quintic Hermite command between samples, and the youBot's model numbers.
"""

from .errors import PlanningError
from .follower_contract import (
    DEFAULT_MAX_DURATION,
    DEFAULT_MAX_POINTS,
    DEFAULT_START_TOLERANCE,
    DEFAULT_START_VELOCITY_TOLERANCE,
    AcceptanceRules,
    accepted_command,
    check_acceptance,
    check_duration,
    check_sample_count,
)
from .hermite import MIN_KNOT_GAP, knot_samples, make_hermite
from .kinematics import DOF, YOUBOT, youbot_forward_kinematics
from .limits import Limits, LimitUsage
from .metrics import Metrics, metrics
from .nurbs import NurbsCurve
from .nurbs_interpolation import make_interp_nurbs
from .planners import METHODS, plan, plan_5b5, plan_353, plan_bspline, plan_minjerk
from .quintic import quintic_segment
from .trajectory import Samples, State, Trajectory
from .validation import finite_array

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
    'AcceptanceRules',
    'accepted_command',
    'check_acceptance',
    'check_duration',
    'check_sample_count',
    'DEFAULT_MAX_DURATION',
    'DEFAULT_MAX_POINTS',
    'DEFAULT_START_TOLERANCE',
    'DEFAULT_START_VELOCITY_TOLERANCE',
    'make_hermite',
    'knot_samples',
    'MIN_KNOT_GAP',
    'YOUBOT',
    'DOF',
    'youbot_forward_kinematics',
    'finite_array',
]
