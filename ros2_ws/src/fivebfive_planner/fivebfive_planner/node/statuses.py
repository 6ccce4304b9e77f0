"""What the planner node says on ``/diagnostics``: each status's level, message and values, pure.

Every request gets one answer -- :func:`planned_status` (OK), :func:`superseded_status` (WARN) or
:func:`rejected_status` (ERROR) -- whose values say which request it answers
(:func:`request_identity`); every ``heartbeat_period`` :func:`readiness_status` says whether the
node plans, for which arm, what waits, where a plan would start and which acceptance rules check
the plans. The node publishes them (``diagnostic_array``); tests call them without ROS.
"""

import traceback
from dataclasses import dataclass
from typing import Optional

from diagnostic_msgs.msg import DiagnosticStatus

from fivebfive_planner.core import PlanningError
from fivebfive_planner.node.policy import NANOSECONDS, planned_summary


def request_identity(item):
    """The status values that say which request it answers.

    ``request``: the node's receipt number; ``publication_sequence_number``: the sender's own
    count of its publications on its writer (1, 2, ...; empty when the RMW does not tell), by
    which a client matches statuses to what it sent.

    Parameters
    ----------
    item : fivebfive_planner.node.request_queue.Received

    Returns
    -------
    dict of str to object
    """
    number = '' if item.publication is None else item.publication
    return {'request': item.sequence, 'publication_sequence_number': number}


def is_internal(error):
    """Whether ``error`` is a bug rather than a reason to refuse the request (bad input, core)."""
    return not isinstance(error, (ValueError, PlanningError))


def traceback_of(error):
    """The traceback of an internal error, for the log (the status has only its type and text)."""
    return ''.join(traceback.format_exception(type(error), error, error.__traceback__))


def ignored_fields_note(request, method, reported):
    """The log line for waypoint fields ``method`` does not use, once per field.

    Parameters
    ----------
    request : fivebfive_planner.node.conversions.Waypoints
    method : str
    reported : set of str
        The fields reported before; the new ones are added to it.

    Returns
    -------
    str or None
        None when every ignored field of ``request`` was reported before.
    """
    new = [field for field in request.ignored_fields if field not in reported]
    if not new:
        return None
    reported.update(new)
    return (
        f"waypoint {', '.join(new)} given: method {method} plans through positions and times "
        "only and does not use them (logged once)"
    )


def rejected_status(item, error):
    """The ERROR of a request: the reason is the error's own message, or an internal error's type.

    Returns
    -------
    message : str
    values : dict of str to object
    """
    reason = str(error)
    if is_internal(error):
        reason = f"internal error while planning: {type(error).__name__}: {error}"
    return reason, request_identity(item)


def superseded_status(item, newer):
    """The WARN of a request superseded by the ``newer`` one (both ``Received``) before planning.

    Returns
    -------
    message : str
    values : dict of str to object
    """
    later = (newer.received - item.received) / NANOSECONDS
    message = (
        f"superseded by request {newer.sequence} (received {later * 1e3:.1f} ms later) before "
        "it was planned: of the requests that arrive while a plan is made, only the newest is "
        "planned"
    )
    return message, {**request_identity(item), 'superseded_by': newer.sequence}


def planned_status(item, planned, request, settings, timings, rules_source):
    """The OK of a planned request: what was planned, how long it took, which rules passed it.

    Parameters
    ----------
    item : fivebfive_planner.node.request_queue.Received
    planned : fivebfive_planner.node.policy.Plan
    request : fivebfive_planner.node.conversions.Waypoints
    settings : fivebfive_planner.node.settings.PlannerSettings
    timings : mapping of str to float
        Measured durations (s) by name (:func:`~fivebfive_planner.node.policy.planned_summary`).
    rules_source : str
        Where the acceptance rules that checked the plan come from (``FollowerView.rules``).

    Returns
    -------
    message : str
    values : dict of str to object
    """
    message, values = planned_summary(planned, request, settings, timings)
    if planned.start_time is not None:
        values['start_delay_s'] = f"{(planned.start_time - item.received) / NANOSECONDS:.6g}"
    values['acceptance_rules'] = rules_source
    return message, {**request_identity(item), **values}


def readiness_status(
    alive,
    queue,
    answers,
    start_source,
    rules,
    rules_source,
    period,
    robot,
    time_base_conflict=None,
):
    """The node's heartbeat: OK while the planning thread lives and plans for an arm.

    WARN while it has no arm yet, or while the follower's stamps cannot be read on the node's
    clock (it refuses every request then, with the same reason); ERROR once the planning thread
    has stopped. Its values name the arm (``robot``, ``robot_source``, ``tip_link``, ``joints``;
    ``robot_description_refused``: why the last one received was not taken) and say which
    acceptance rules check the plans (``acceptance_rules``: their source; the tolerances and
    budgets by name).

    Parameters
    ----------
    alive : bool
        Whether the planning thread runs.
    queue : fivebfive_planner.node.request_queue.RequestQueue
        Its requests waiting now, and received in all.
    answers : mapping of str to int
        Answers given so far by kind (``planned``, ``superseded``, ``rejected``).
    start_source : str
        Where a plan from the current state would start (``ArmState.source``).
    rules : fivebfive_planner.core.AcceptanceRules or None
        The rules the next plan is checked with (None without an arm).
    rules_source : str
        Where they come from: a follower contract's status name, or the planner's defaults.
    period : float
        ``heartbeat_period`` (s).
    robot : RobotState
        The arm, or what the node waits for.
    time_base_conflict : str, optional
        Why the follower's time base is not the node's (``FollowerView.time_base_conflict``).

    Returns
    -------
    level : bytes
    message : str
    values : dict of str to object
    """
    waiting = len(queue)
    values = {
        'heartbeat_period_s': period,
        'waiting': waiting,
        'received': queue.received,
        **answers,
        **robot.values(),
        'start_state_source': start_source,
        'acceptance_rules': rules_source,
    }
    if rules is not None:
        values.update(
            start_tolerance=rules.start_tolerance,
            start_velocity_tolerance=rules.start_velocity_tolerance,
            max_points=rules.max_points,
            max_duration=rules.max_duration,
        )
    if not alive:
        return DiagnosticStatus.ERROR, "the planning thread has stopped", values
    if robot.arm is None:
        return DiagnosticStatus.WARN, robot.no_arm_reason(), values
    if time_base_conflict is not None:
        return DiagnosticStatus.WARN, f"not ready: {time_base_conflict}", values
    message = f"ready: {waiting} requests waiting, start state from {start_source}"
    return DiagnosticStatus.OK, message, values


@dataclass(frozen=True)
class RobotState:
    """The arm the node plans for (or none yet) and why the last description was refused.

    Attributes
    ----------
    arm : fivebfive_planner.node.robot_arm.Arm or None
    topic : str
        The full name of the robot_description topic the node reads ('' when it reads none).
    refused : str
        Why the last robot_description received was not taken ('' when it was, or none came).
    """

    arm: Optional[object]
    topic: str = ''
    refused: str = ''

    def no_arm_reason(self):
        """Why a request cannot be planned without an arm (str)."""
        reason = f"no robot model yet: waiting for a URDF on {self.topic}"
        return f"{reason} (the last one was refused: {self.refused})" if self.refused else reason

    def values(self):
        """The arm by name, tip and joints, as status values (dict of str to str)."""
        values = {}
        if self.arm is not None:
            model = self.arm.model
            values = {
                'robot': model.name,
                'robot_source': self.arm.source,
                'tip_link': model.tip_link,
                'joints': ' '.join(model.joint_names),
            }
        if self.refused:
            values['robot_description_refused'] = self.refused
        return values
