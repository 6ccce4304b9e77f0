"""The planner node in operation: bursts under every executor arrangement, superseding, liveness.

In-process tests spin the planner and a client (:class:`PlannerClient`) in a
SingleThreadedExecutor, a MultiThreadedExecutor, or separate executors in separate threads; one
subprocess test kills a planner with SIGKILL and shows that its client tells within seconds.
"""

import signal
import threading
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.client.planner_client import LIVENESS_PERIODS, PlannerClient
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node import planning_loop
from fivebfive_planner.node.conversions import seconds, to_waypoints_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.spinning import SpinThread, spin_for, spin_until
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from trajectory_msgs.msg import JointTrajectory

NAMES = list(YOUBOT.joint_names)
MIDDLE = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
BURST = 200
DEADLINE = 120.0  # s for a whole burst to be answered on a loaded machine
# The planner's first readiness comes one heartbeat after its start, and every test waits for it.
HEARTBEAT_PERIOD = 0.2  # s


def ten_waypoints(k):
    """The k-th request of a burst: 10 waypoints 1.5 s apart, a different motion each time."""
    rng = np.random.default_rng(k)
    positions = MIDDLE + rng.uniform(-0.3, 0.3, (10, len(NAMES)))
    return to_waypoints_msg(NAMES, 1.5 * np.arange(10), positions)


class Arrangement:
    """A planner node and a client node spun as users arrange them.

    ``single``: both in one SingleThreadedExecutor; ``multi``: both in one
    MultiThreadedExecutor(num_threads=4); ``separate``: the planner in its own executor spinning
    in a thread, the client in another. :meth:`spin_until` drives the client's executor. The
    client keeps the plans as bytes (:meth:`plan` reads one): deserializing every plan of a burst
    (13 501 points each at 1 ms, seconds apiece in rclpy) would starve the executor that also
    hands the planner its requests.
    """

    def __init__(self, context, kind, overrides=None):
        overrides = {'heartbeat_period': HEARTBEAT_PERIOD, **(overrides or {})}
        overrides = [Parameter(name, value=value) for name, value in overrides.items()]
        self.planner = PlannerNode(context=context, parameter_overrides=overrides)
        self.node = rclpy.create_node('client', context=context)
        self.client = PlannerClient(
            self.node, self.planner.get_fully_qualified_name(), raw_plans=True
        )
        self._thread = None
        if kind == 'single':
            self.executor = SingleThreadedExecutor(context=context)
        elif kind == 'multi':
            self.executor = MultiThreadedExecutor(num_threads=4, context=context)
        else:
            self.executor = SingleThreadedExecutor(context=context)
            planner_executor = SingleThreadedExecutor(context=context)
            planner_executor.add_node(self.planner)
            self._thread = SpinThread(planner_executor)
        if self._thread is None:
            self.executor.add_node(self.planner)
        self.executor.add_node(self.node)
        self.spin_until(
            lambda: self.client.alive() and self.client.publisher.get_subscription_count(),
            what="the planner's readiness",
        )

    def spin_until(self, predicate, timeout=DEADLINE, what='the condition'):
        spin_until(self.executor, predicate, timeout, what=what, step=0.02)

    def plan(self, index):
        """The plan received ``index``-th (negative from the newest), as a message."""
        return deserialize_message(self.client.plans[index], JointTrajectory)

    def close(self):
        self.executor.shutdown()
        if self._thread is not None:
            self._thread.stop()
        self.planner.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def arrangement(ros_context, closing):
    return lambda kind, **overrides: closing(Arrangement(ros_context, kind, overrides))


@pytest.mark.parametrize('sample_period', [0.01, 0.001])
@pytest.mark.parametrize('kind', ['single', 'multi', 'separate'])
def test_every_request_of_a_burst_gets_exactly_one_status(arrangement, kind, sample_period):
    setup = arrangement(kind, sample_period=sample_period)
    client = setup.client
    for k in range(BURST):
        client.send(ten_waypoints(k))
    setup.spin_until(client.answered, what=f"statuses of {BURST} requests")
    levels = {number: status.level for number, status in client.statuses.items()}
    assert sorted(levels) == list(range(1, BURST + 1)) and not client.extra_statuses
    planned = [number for number, level in levels.items() if level == DiagnosticStatus.OK]
    superseded = [number for number, level in levels.items() if level == DiagnosticStatus.WARN]
    assert len(planned) + len(superseded) == BURST, [
        client.statuses[n].message for n in levels if n not in planned + superseded
    ]
    # Nothing arrives after the newest request, so it is always planned.
    assert BURST in planned
    for number in superseded:
        values = {pair.key: pair.value for pair in client.statuses[number].values}
        assert int(values['superseded_by']) > number
        assert int(values['request']) == number
    # One plan per OK, in order, none for a superseded request.
    setup.spin_until(lambda: len(client.plans) >= len(planned), what='the plans')
    spin_for(setup.executor, 0.3)
    assert len(client.plans) == len(planned)
    last = setup.plan(-1)
    np.testing.assert_allclose(
        last.points[-1].positions, ten_waypoints(BURST - 1).points[-1].positions, atol=1e-9
    )
    assert seconds(last.points[1].time_from_start) == pytest.approx(sample_period)


def _held_first_plan(monkeypatch):
    """Make the first plan wait until the returned event is set (the other entered)."""
    entered, release = threading.Event(), threading.Event()
    real = planning_loop.plan_request

    def held_first_time(*args):
        if not entered.is_set():
            entered.set()
            release.wait(30.0)
        return real(*args)

    monkeypatch.setattr(planning_loop, 'plan_request', held_first_time)
    return entered, release


def test_requests_that_arrive_while_a_plan_is_made_are_superseded_by_the_newest(
    arrangement, monkeypatch
):
    entered, release = _held_first_plan(monkeypatch)
    setup = arrangement('single')
    client = setup.client
    client.send(ten_waypoints(1))
    setup.spin_until(entered.is_set, what='the first plan to begin')
    # Well after the first request: not its burst (planning_loop.BURST_GAP), so it is planned.
    time.sleep(10 * planning_loop.BURST_GAP)
    for k in (2, 3, 4):
        client.send(ten_waypoints(k))
    client.send(to_waypoints_msg(NAMES[:4], [0.0, 1.0], np.zeros((2, 4))))  # invalid: 4 joints
    setup.spin_until(lambda: setup.planner._queue.received == 5, what='five requests received')
    release.set()
    setup.spin_until(client.answered, what='five statuses')
    levels = [client.status(n).level for n in range(1, 6)]
    assert levels == [
        DiagnosticStatus.OK,
        DiagnosticStatus.WARN,
        DiagnosticStatus.WARN,
        DiagnosticStatus.OK,
        DiagnosticStatus.ERROR,
    ], [client.status(n).message for n in range(1, 6)]
    assert client.status(2).message.startswith('superseded by request 4 (received ')
    assert "joint_names" in client.status(5).message
    setup.spin_until(lambda: len(client.plans) == 2, what='two plans')


@pytest.mark.parametrize(
    'followers, expected',
    [
        ('valid, valid, invalid', ['WARN', 'WARN', 'OK', 'ERROR']),
        ('invalid, invalid', ['OK', 'ERROR', 'ERROR']),
    ],
)
def test_a_burst_first_planned_at_once_is_superseded_by_the_burst(
    arrangement, monkeypatch, followers, expected
):
    """A lone request is planned at once; followers within BURST_GAP make it a burst's first.

    It is then superseded by the newest valid follower, and planned if there is none.
    """
    monkeypatch.setattr(planning_loop, 'BURST_GAP', 2.0)  # the followers surely come within it
    entered, release = _held_first_plan(monkeypatch)
    setup = arrangement('single')
    client = setup.client
    client.send(ten_waypoints(1))
    setup.spin_until(entered.is_set, what='the first plan to begin')
    invalid = to_waypoints_msg(NAMES[:4], [0.0, 1.0], np.zeros((2, 4)))  # 4 joints
    kinds = followers.split(', ')
    for k, kind in enumerate(kinds, start=2):
        client.send(ten_waypoints(k) if kind == 'valid' else invalid)
    count = 1 + len(kinds)
    setup.spin_until(lambda: setup.planner._queue.received == count, what='all requests received')
    release.set()
    setup.spin_until(client.answered, what='every status')
    names = {
        DiagnosticStatus.OK: 'OK',
        DiagnosticStatus.WARN: 'WARN',
        DiagnosticStatus.ERROR: 'ERROR',
    }
    assert [names[client.status(n).level] for n in range(1, count + 1)] == expected
    planned = expected.index('OK') + 1
    for number in range(1, count + 1):
        if expected[number - 1] == 'WARN':
            assert client.status(number).message.startswith(f'superseded by request {planned} ')
    setup.spin_until(lambda: len(client.plans) >= 1, what='the plan')
    spin_for(setup.executor, 0.3)
    assert len(client.plans) == 1
    np.testing.assert_allclose(
        setup.plan(0).points[-1].positions,
        ten_waypoints(planned).points[-1].positions,
        atol=1e-9,
    )


def test_readiness_reports_the_counts_and_the_start_state_source(arrangement):
    setup = arrangement('single', heartbeat_period=0.3)
    client = setup.client
    client.send(ten_waypoints(0))
    client.send(to_waypoints_msg(NAMES, [0.0], [[np.nan] * 5]))
    setup.spin_until(client.answered)
    before = client.readiness
    setup.spin_until(lambda: client.readiness is not before, what='the next heartbeat')
    values = {pair.key: pair.value for pair in client.readiness.values}
    assert client.readiness.level == DiagnosticStatus.OK
    assert client.readiness.message == 'ready: 0 requests waiting, start state from none'
    assert values['received'] == '2' and values['planned'] == '1' and values['rejected'] == '1'
    assert values['heartbeat_period_s'] == '0.3'


def test_a_killed_planner_is_told_from_a_live_one_within_seconds(process_probe):
    """SIGKILL: no goodbye, the DDS reader stays matched; the heartbeat stops at once."""
    period = HEARTBEAT_PERIOD
    planner = process_probe.start('planner_node', '-p', f'heartbeat_period:={period}')
    client = PlannerClient(process_probe.node)
    process_probe.spin_until(client.alive, 30.0, what="the planner's first heartbeat")
    process_probe.spin_until(client.publisher.get_subscription_count, 10.0, what='the match')
    planner.stop(signal.SIGKILL)
    # Told by the missing heartbeats, after LIVENESS_PERIODS of them: not by DDS, whose
    # participant lease (~20 s) keeps the dead reader matched meanwhile.
    spin_until(
        process_probe.executor, lambda: not client.alive(), 5.0, what='the client to notice'
    )
    assert client.silence() > LIVENESS_PERIODS * period
