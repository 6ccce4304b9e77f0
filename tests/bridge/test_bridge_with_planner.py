"""The planner, the bridge and a client: in one process, as console scripts, in any executor.

The taught motion's first four waypoints (7.5 s: home, above the pick, the pick, the lift) are the
request: long enough to move every joint and to be refused while it runs, four times cheaper to
execute, stream and read than all nine (20 s).
"""

import signal
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
from bridge_harness import (
    DEADLINE,
    FINAL_GOAL,
    HOME,
    RMS_GOAL,
    TAUGHT,
    spin_until,
    status_stamp,
    trajectory_msg,
)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.node.conversions import seconds
from fivebfive_planner.ros.qos import COMMAND_QOS, COMMANDED_TRAJECTORY_QOS, STATE_CLIENT_QOS
from fivebfive_planner.ros.spinning import WaitTimeout
from fivebfive_sim_bridge.arrangements import ARRANGEMENTS, Spinning
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.conversions import report_from_diagnostics
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

TIMES, POSITIONS = TAUGHT.times[:4], TAUGHT.positions[:4]


def waypoints_msg():
    return trajectory_msg(TIMES, POSITIONS)


def request_until_the_bridge_hears(executor, waypoints, bridge_statuses, attempts=5):
    """Publish the waypoints until the bridge reports on the planned trajectory.

    The client sees the planner's and the bridge's endpoints, but not whether the planner's
    ``planned_trajectory`` publisher has matched the bridge yet (volatile: a trajectory published
    before that is lost), so an unheard request is repeated.
    """
    for _ in range(attempts):
        waypoints.publish(waypoints_msg())
        try:
            spin_until(executor, bridge_statuses, timeout=5.0)
            return
        except WaitTimeout:
            continue
    raise AssertionError(f"the bridge heard no planned trajectory after {attempts} requests")


def test_planner_bridge_and_client_in_one_process(ros_context, harness_factory):
    from fivebfive_planner.node.planner_node import PlannerNode

    planner = PlannerNode(context=ros_context)
    harness = harness_factory(
        overrides={'initial_positions': HOME.tolist()}, extra_nodes=(planner,)
    )
    waypoints = harness.client.create_publisher(JointTrajectory, 'waypoints', COMMAND_QOS)
    spin_until(harness.executor, lambda: waypoints.get_subscription_count())
    request_until_the_bridge_hears(
        harness.executor, waypoints, lambda: harness.statuses('trajectory')
    )
    (status,) = harness.wait_for_reports(1)
    report = report_from_diagnostics(status)
    assert report['completed'] and np.all(report['rms_error'] <= RMS_GOAL)
    assert np.all(report['final_error'] <= FINAL_GOAL)
    assert report['duration'] == pytest.approx(TIMES[-1], abs=0.02)
    final = harness.wait_for_state_after(status_stamp(harness, status))
    np.testing.assert_allclose(final.position, POSITIONS[-1], atol=FINAL_GOAL)
    assert np.all(np.abs(report['peak_effort'][1:4]) > 0.5)


def test_a_planner_on_another_clock_plans_only_while_the_follower_holds_still(
    ros_context, harness_factory
):
    # At twice real time the bridge's motion does not follow the system clock it stamps with.
    from fivebfive_planner.client.planner_client import PlannerClient
    from fivebfive_planner.node.planner_node import PlannerNode

    planner = PlannerNode(context=ros_context)
    harness = harness_factory(
        overrides={'initial_positions': HOME.tolist(), 'real_time_factor': 2.0},
        extra_nodes=(planner,),
    )
    client = PlannerClient(harness.client, planner.get_fully_qualified_name())
    spin_until(harness.executor, lambda: client.publisher.get_subscription_count())
    # Held still at HOME: the plan starts on receipt where the arm is, whatever the clock.
    request_until_the_bridge_hears(
        harness.executor,
        SimpleNamespace(publish=client.send),
        lambda: harness.statuses('trajectory'),
    )
    accepted = harness.statuses('trajectory')
    assert all(s.level == DiagnosticStatus.OK for s in accepted), accepted
    # While the 7.5 s motion runs (3.75 s of wall time): refused, saying how to fix it.
    moving = client.send(waypoints_msg())
    spin_until(harness.executor, lambda: client.answered(moving))
    refusal = client.status(moving)
    assert refusal.level == DiagnosticStatus.ERROR
    assert 'real_time_factor 2 but stamps with its system clock' in refusal.message
    assert 'publish_clock:=true' in refusal.message and 'use_sim_time:=true' in refusal.message
    *_, last = harness.wait_for_reports(len(accepted))
    assert report_from_diagnostics(last)['completed']
    # The follower's hold reaches the planner on its own topic, after the report perhaps.
    spin_until(harness.executor, planner._follower.holds_still)
    # Held still again, at the last waypoint: planned.
    back = client.send(trajectory_msg(TIMES, POSITIONS[::-1]))
    spin_until(harness.executor, lambda: client.answered(back))
    assert client.status(back).level == DiagnosticStatus.OK, client.status(back).message


@pytest.mark.slow
def test_planner_and_bridge_as_separate_processes(process_probe):
    """Both console scripts as subprocesses on this test's domain; this process is the client."""
    home = '[' + ', '.join(repr(float(v)) for v in HOME) + ']'
    processes = [
        process_probe.start('planner_node'),
        process_probe.start(
            'bridge_node', '-p', 'real_time_factor:=0.0', '-p', f'initial_positions:={home}'
        ),
    ]
    client, executor = process_probe.node, process_probe.executor
    states, diagnostics = [], []
    client.create_subscription(JointState, 'joint_states', states.append, COMMAND_QOS)
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    waypoints = client.create_publisher(JointTrajectory, 'waypoints', COMMAND_QOS)

    def statuses(task):
        return [
            s for a in diagnostics for s in a.status if s.name == f'/fivebfive_sim_bridge: {task}'
        ]

    def reports():
        return statuses('execution')

    def connected():
        return (
            waypoints.get_subscription_count()
            and states
            and client.count_subscribers('planned_trajectory')
        )

    process_probe.spin_until(connected, 30.0, what="the nodes' endpoints")
    request_until_the_bridge_hears(executor, waypoints, lambda: statuses('trajectory'))
    process_probe.spin_until(reports, 60.0, what="the execution report")
    process_probe.spin_until(
        lambda: np.allclose(states[-1].position, POSITIONS[-1], atol=FINAL_GOAL),
        DEADLINE,
        what="the arm at the last waypoint",
    )
    outputs = [process.stop(signal.SIGINT) for process in processes]
    assert [p.returncode for p in processes] == [0, 0], outputs
    assert 'ready:' in outputs[1] and 'trajectory completed' in outputs[1]
    report = report_from_diagnostics(reports()[0])
    assert report['completed'] and np.all(report['rms_error'] <= RMS_GOAL)


# --- any executor arrangement ---


@pytest.mark.parametrize('arrangement', list(ARRANGEMENTS))
def test_a_full_plan_runs_in_every_executor_arrangement(ros_context, closing, arrangement):
    """Planner, bridge (fast mode) and client in one executor of either kind, or one each.

    No timing is asserted (``make bench`` measures the speed): the plan completes, tracks, ends
    at the last waypoint, and the client gets every state of the motion.
    """
    from fivebfive_planner.node.planner_node import PlannerNode

    # Real time while idle, fast for the plan: the client's backlog is the plan's states.
    bridge = closing(
        NodeCloser(
            SimBridgeNode(
                context=ros_context,
                parameter_overrides=[
                    Parameter('publish_clock', value=True),
                    Parameter('initial_positions', value=HOME.tolist()),
                ],
            )
        )
    ).node
    # On the bridge's simulated time, as a planner of a bridge that publishes /clock must be.
    planner = closing(
        NodeCloser(
            PlannerNode(
                context=ros_context, parameter_overrides=[Parameter('use_sim_time', value=True)]
            )
        )
    ).node
    client = closing(NodeCloser(rclpy.create_node('arrangement_client', context=ros_context))).node
    stamps, diagnostics, timelines = [], [], []
    client.create_subscription(
        JointState,
        'joint_states',
        lambda m: stamps.append(seconds(m.header.stamp)),
        STATE_CLIENT_QOS,
    )
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    client.create_subscription(
        JointTrajectory, 'commanded_trajectory', timelines.append, COMMANDED_TRAJECTORY_QOS
    )
    waypoints = client.create_publisher(JointTrajectory, 'waypoints', COMMAND_QOS)
    spinning = closing(Spinning(ros_context, arrangement, [bridge, planner, client]))

    def statuses(task):
        return [
            s
            for a in list(diagnostics)
            for s in a.status
            if s.name == f'{bridge.get_fully_qualified_name()}: {task}'
        ]

    spinning.wait_until(lambda: waypoints.get_subscription_count() and stamps, DEADLINE)
    bridge.set_parameters([Parameter('real_time_factor', value=0.0)])
    for _ in range(5):  # until the planner's publisher has matched the bridge (volatile)
        waypoints.publish(waypoints_msg())
        try:
            spinning.wait_until(lambda: statuses('trajectory'), 5.0)
            break
        except WaitTimeout:
            continue
    (accepted,) = statuses('trajectory')
    assert accepted.level == DiagnosticStatus.OK, accepted.message
    spinning.wait_until(lambda: statuses('execution'), 120.0, what="the execution report")
    bridge.set_parameters([Parameter('real_time_factor', value=1.0)])
    (status,) = statuses('execution')
    report = report_from_diagnostics(status)
    assert report['completed'] and np.all(report['rms_error'] <= RMS_GOAL)
    assert np.all(report['final_error'] <= FINAL_GOAL)
    assert report['duration'] == pytest.approx(TIMES[-1], abs=0.02)
    # Holding at the last waypoint afterwards, says the command timeline.
    spinning.wait_until(
        lambda: timelines and len(timelines[-1].points) == 1, DEADLINE, what="the final hold"
    )
    np.testing.assert_allclose(timelines[-1].points[0].positions, POSITIONS[-1], atol=1e-9)
    # Every state of the motion reaches the keep-all client, whatever the executors.
    start = seconds(next(a.header.stamp for a in diagnostics if accepted in a.status))
    end = seconds(next(a.header.stamp for a in diagnostics if status in a.status))
    # No speed asserted: rclpy's MultiThreadedExecutor takes a backlog of states slowly (72 s
    # for 2 000 on a quiet 2-CPU machine with 2 threads, over 120 s under load; 1.5 s in a
    # SingleThreadedExecutor, docs/bridge.md), so the wait is long.
    spinning.wait_until(lambda: stamps[-1] >= end, 600.0, what="the motion's last state")
    received = np.array(stamps[:])
    during = received[(received >= start) & (received <= end + 1e-9)]
    np.testing.assert_allclose(np.diff(during), 0.01, atol=1e-9)
    assert len(during) == round((end - start) / 0.01) + 1


class NodeCloser:
    """A node destroyed with ``close()`` (for the ``closing`` fixture)."""

    def __init__(self, node):
        self.node = node

    def close(self):
        self.node.destroy_node()
