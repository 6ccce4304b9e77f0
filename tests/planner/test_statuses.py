"""What the planner node says on /diagnostics, built without a node."""

from dataclasses import replace

from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.core import PlanningError
from fivebfive_planner.node.conversions import Waypoints
from fivebfive_planner.node.follower_view import DEFAULT_RULES
from fivebfive_planner.node.request_queue import Received, RequestQueue
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters
from fivebfive_planner.node.statuses import (
    RobotState,
    ignored_fields_note,
    is_internal,
    readiness_status,
    rejected_status,
    superseded_status,
)

SETTINGS = settings_from_parameters({spec.name: spec.default for spec in PLANNER_PARAMETERS})
FIRST = Received(3, None, 1_000_000_000, 1.0, publication=7)
LATER = Received(4, None, 1_002_500_000, 1.0025)


def test_a_rejection_names_the_request_and_its_reason():
    message, values = rejected_status(FIRST, ValueError("points[0].positions[1] = nan"))
    assert message == "points[0].positions[1] = nan"
    assert values == {'request': 3, 'publication_sequence_number': 7}
    assert not is_internal(PlanningError('x')) and is_internal(KeyError('k'))
    message, _ = rejected_status(FIRST, KeyError('k'))
    assert message == "internal error while planning: KeyError: 'k'"


def test_a_superseded_request_names_the_newer_one_and_how_much_later_it_came():
    message, values = superseded_status(FIRST, LATER)
    assert message.startswith("superseded by request 4 (received 2.5 ms later) before")
    assert values['superseded_by'] == 4 and values['request'] == 3


def test_ignored_waypoint_fields_are_noted_once_each():
    reported = set()
    request = Waypoints(None, None, (0, 0), '', ('velocities',))
    assert 'waypoint velocities given: method 5b5' in ignored_fields_note(request, '5b5', reported)
    assert ignored_fields_note(request, '5b5', reported) is None
    both = replace(request, ignored_fields=('velocities', 'effort'))
    assert ignored_fields_note(both, '5b5', reported).startswith('waypoint effort given')


YOUBOT_ARM = RobotState(SETTINGS.arm)


def test_readiness_says_which_acceptance_rules_check_the_plans():
    queue = RequestQueue()
    queue.put('waiting', 0, 0.0)
    rules = replace(SETTINGS.acceptance_rules, start_tolerance=0.005)
    answers = {'planned': 2, 'superseded': 1, 'rejected': 0}
    level, message, values = readiness_status(
        True, queue, answers, 'none', rules, '/bridge: follower contract', 1.0, YOUBOT_ARM
    )
    assert level == DiagnosticStatus.OK
    assert message == 'ready: 1 requests waiting, start state from none'
    assert values['acceptance_rules'] == '/bridge: follower contract'
    assert values['start_tolerance'] == 0.005 and values['planned'] == 2
    assert values['received'] == 1
    level, message, values = readiness_status(
        False, queue, answers, 'none', SETTINGS.acceptance_rules, DEFAULT_RULES, 1.0, YOUBOT_ARM
    )
    assert level == DiagnosticStatus.ERROR and message == "the planning thread has stopped"
    assert values['acceptance_rules'] == DEFAULT_RULES
