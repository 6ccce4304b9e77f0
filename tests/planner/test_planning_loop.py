"""The planning thread's loop and its replanning rule, driven without ROS."""

import threading
import time
from types import SimpleNamespace

import pytest
from fivebfive_planner.core import PlanningError
from fivebfive_planner.node import planning_loop
from fivebfive_planner.node.planning_loop import PlanningLoop, plan_in_time
from fivebfive_planner.node.request_queue import RequestQueue

SETTINGS = object()  # the loop passes its snapshot on untouched


class Recorder:
    """The loop's functions: requests are strings, 'bad...' invalid, 'fails...' unplannable."""

    def __init__(self, expected):
        self.answers = []
        self.expected = expected
        self.done = threading.Event()

    def _answer(self, *answer):
        self.answers.append(answer)
        if len(self.answers) >= self.expected:
            self.done.set()

    def loop(self, queue):
        def validate(msg, settings):
            assert settings is SETTINGS
            if msg.startswith('bad'):
                raise ValueError(f"{msg} is invalid")
            return msg.upper()

        def plan(request, settings):
            if request.startswith('FAILS'):
                raise PlanningError(f"{request} cannot be planned")
            return f"plan of {request}"

        return PlanningLoop(
            queue,
            settings=lambda: SETTINGS,
            validate=validate,
            plan=plan,
            publish=lambda item, request, settings, planned, seconds: self._answer(
                'OK', item.msg, planned
            ),
            reject=lambda item, error: self._answer('ERROR', item.msg, str(error)),
            supersede=lambda item, newer: self._answer('WARN', item.msg, newer.msg),
            before_planning=lambda: None,
        )


def answered(messages, expected):
    """The answers to ``messages``, all put at once (one burst), in the order given."""
    queue = RequestQueue()
    start = time.perf_counter()
    for k, msg in enumerate(messages):
        queue.put(msg, k, start + k * 1e-6)
    recorder = Recorder(expected)
    thread = threading.Thread(target=recorder.loop(queue).run)
    thread.start()
    try:
        assert recorder.done.wait(10.0), recorder.answers
    finally:
        queue.close()
        thread.join(10.0)
    assert not thread.is_alive()
    return recorder.answers


def test_a_burst_plans_its_newest_valid_request_and_answers_every_other():
    answers = answered(['a', 'bad b', 'c', 'bad d'], 4)
    assert sorted(answers) == sorted(
        [
            ('WARN', 'a', 'c'),
            ('ERROR', 'bad b', 'bad b is invalid'),
            ('ERROR', 'bad d', 'bad d is invalid'),
            ('OK', 'c', 'plan of C'),
        ]
    )
    assert answers[-1][0] == 'OK'  # the others are answered before the plan is made


def test_a_request_that_cannot_be_planned_is_rejected_with_the_reason():
    assert answered(['fails e'], 1) == [('ERROR', 'fails e', 'FAILS E cannot be planned')]


def test_a_burst_of_invalid_requests_gets_one_error_each_and_no_plan():
    assert answered(['bad x', 'bad y'], 2) == [
        ('ERROR', 'bad x', 'bad x is invalid'),
        ('ERROR', 'bad y', 'bad y is invalid'),
    ]


class FakeClock:
    """The node's clock (ns), advanced by each plan by the time it "takes"."""

    def __init__(self):
        self.now = 0

    def __call__(self):
        return self.now


def test_a_plan_ready_in_time_is_made_once():
    clock, leads = FakeClock(), []

    def plan_at(now, lead):
        leads.append(lead)
        clock.now += 10_000_000  # 10 ms
        return SimpleNamespace(start_time=now + round(lead * 1e9))

    assert plan_in_time(plan_at, clock, 0.4).start_time == 400_000_000
    assert leads == [0.4]


def test_a_plan_too_late_for_its_start_is_made_again_with_a_longer_lead():
    clock, leads = FakeClock(), []
    took = [0.5, 0.01]  # s: the first attempt leaves less than DELIVERY_MARGIN before its start

    def plan_at(now, lead):
        leads.append(lead)
        clock.now += round(took[len(leads) - 1] * 1e9)
        return SimpleNamespace(start_time=now + round(lead * 1e9))

    plan_in_time(plan_at, clock, 0.4)
    assert leads == [0.4, pytest.approx(0.4 + 2 * 0.5)]


def test_a_plan_never_in_time_is_a_planning_error_naming_the_lead():
    clock = FakeClock()

    def plan_at(now, lead):
        clock.now += round((lead + 1.0) * 1e9)  # always slower than its own lead
        return SimpleNamespace(start_time=now + round(lead * 1e9))

    with pytest.raises(
        PlanningError, match=r"too long to publish the plan 0.1 s before its start"
    ):
        plan_in_time(plan_at, clock, 0.4)


def test_a_plan_that_starts_on_receipt_is_never_made_again():
    clock = FakeClock()

    def plan_at(now, lead):
        clock.now += 10**12  # however long it takes
        return SimpleNamespace(start_time=None)

    assert plan_in_time(plan_at, clock, 0.4).start_time is None
    assert planning_loop.PLANNING_ATTEMPTS > 1


class FakeFollower:
    """A follower view on another clock (or not), holding still (or not)."""

    def __init__(self, conflict, still):
        self.conflict, self.still = conflict, still

    def time_base_conflict(self, uses_sim_time):
        return self.conflict

    def rules(self, settings):
        return 'rules', 'the follower'

    def arm_state(self, settings):
        return 'arm'

    def holds_still(self):
        return self.still


@pytest.mark.parametrize(
    'conflict, still, stamp, planned',
    [
        (None, False, (5, 0), True),
        ('use_sim_time differs: set it', True, (0, 0), True),
        ('use_sim_time differs: set it', False, (0, 0), False),
        ('use_sim_time differs: set it', True, (5, 0), False),
    ],
)
def test_on_another_clock_only_a_plan_on_receipt_from_a_still_follower_is_made(
    monkeypatch, conflict, still, stamp, planned
):
    def plan_request(request, settings, arm, now, lead, rules):
        assert (arm, rules) == ('arm', 'rules')
        return SimpleNamespace(start_time=None, stamp=stamp)

    monkeypatch.setattr(planning_loop, 'plan_request', plan_request)
    settings = SimpleNamespace(takeover_lead=0.4)
    follower = FakeFollower(conflict, still)
    if planned:
        plan, source = planning_loop.plan_for_follower(
            'request', settings, follower, FakeClock(), True
        )
        assert (plan.stamp, source) == (stamp, 'the follower')
    else:
        with pytest.raises(ValueError, match='use_sim_time differs: set it'):
            planning_loop.plan_for_follower('request', settings, follower, FakeClock(), True)
