"""Faults: a stopped bridge, a dead simulator, slow and stopped readers in another process."""

import signal
import time

import numpy as np
import pytest
import rclpy
from bridge_harness import (
    ABOVE_PICK,
    HOME,
    NAMES,
    RMS_GOAL,
    move_then_hold,
    spin_until,
    trajectory_msg,
)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import seconds
from fivebfive_planner.ros.qos import COMMAND_QOS, STATE_CLIENT_QOS, STATE_QOS
from fivebfive_planner.ros.spinning import SpinThread
from fivebfive_sim_bridge.conversions import report_from_diagnostics
from motions import rest_to_rest
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory


def bridge_arguments(*parameters):
    """``-p name:=value`` for each of ``parameters``: ROS arguments of the bridge_node script."""
    return [arg for parameter in parameters for arg in ('-p', parameter)]


def newest_stamps(node):
    """The stamps (s) of the joint_states ``node`` takes, newest last (keep last 1: a probe)."""
    stamps = []
    node.create_subscription(
        JointState, 'joint_states', lambda msg: stamps.append(seconds(msg.header.stamp)), 1
    )
    return stamps


@pytest.mark.slow
@pytest.mark.parametrize('stop', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
def test_a_stopped_bridge_reports_the_motion_it_aborts_and_a_restarted_one_where_it_starts(
    process_probe, stop
):
    """The console script stopped mid-motion: an aborted report arrives, then it exits 0."""
    home = '[' + ', '.join(repr(float(v)) for v in HOME) + ']'
    bridge = process_probe.start('bridge_node', *bridge_arguments(f'initial_positions:={home}'))
    client = process_probe.node
    diagnostics = []
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    newest = newest_stamps(client)
    publisher = client.create_publisher(JointTrajectory, 'planned_trajectory', COMMAND_QOS)

    def statuses(task):
        return [
            s for a in diagnostics for s in a.status if s.name == f'/fivebfive_sim_bridge: {task}'
        ]

    def stamp_of(status):
        return seconds(next(a.header.stamp for a in diagnostics if status in a.status))

    process_probe.spin_until(
        lambda: publisher.get_subscription_count() and statuses('start'), 30.0, what="the start"
    )
    # Real time: 4 s of motion, stopped about 1 s into it by the bridge's own clock.
    publisher.publish(trajectory_msg(*move_then_hold(HOME, ABOVE_PICK, move=4.0, hold=1.0)))
    process_probe.spin_until(lambda: statuses('trajectory'), 30.0, what="the trajectory status")
    assert statuses('trajectory')[0].level == DiagnosticStatus.OK
    started = stamp_of(statuses('trajectory')[0])
    process_probe.spin_until(
        lambda: newest and newest[-1] >= started + 1.0, 30.0, what="a state 1 s into the motion"
    )
    bridge.process.send_signal(stop)
    spin_until(process_probe.executor, lambda: statuses('execution'), 15.0)
    outputs = [bridge.finish()]
    assert bridge.returncode == 0, outputs
    (aborted,) = statuses('execution')
    assert aborted.level == DiagnosticStatus.ERROR
    assert 'aborted after' in aborted.message and 'the bridge is stopping' in aborted.message
    report = report_from_diagnostics(aborted)
    assert report['outcome'] == 'aborted' and not report['completed']
    assert 0.5 < report['duration'] < 4.0
    assert np.all(report['rms_error'] > 0) and np.all(report['rms_error'] < RMS_GOAL)
    assert 'trajectory aborted after' in outputs[0]
    # Restarted: it says where it starts, on the log and on /diagnostics.
    restarted = process_probe.start('bridge_node', *bridge_arguments('initial_positions:=' + home))
    process_probe.spin_until(lambda: len(statuses('start')) == 2, 30.0, what="the second start")
    output = restarted.stop(signal.SIGTERM)
    start = statuses('start')[1]
    assert start.level == DiagnosticStatus.OK and 'started at rest at' in start.message
    positions = {item.key: float(item.value) for item in start.values}
    np.testing.assert_allclose([positions[f'position.{name}'] for name in NAMES], HOME, atol=1e-12)
    assert 'started at rest at' in output and restarted.returncode == 0


def test_a_dead_simulator_is_reported_and_every_trajectory_then_rejected(harness_factory):
    harness = harness_factory()
    harness.node.sim._process.kill()  # the worker process dies (out of memory, killed, ...)
    spin_until(harness.executor, lambda: harness.statuses('simulation'))
    (stopped,) = harness.statuses('simulation')
    assert stopped.level == DiagnosticStatus.ERROR
    assert 'simulation stopped: the simulator worker is gone' in stopped.message
    status = harness.send(
        trajectory_msg(*rest_to_rest(YOUBOT.candle_positions, YOUBOT.candle_positions + 0.1, 1.0))
    )
    assert status.level == DiagnosticStatus.ERROR
    assert 'internal error: the simulator worker is closed' in status.message


@pytest.mark.slow
@pytest.mark.parametrize('per_state', [0.001, 0.005])
def test_a_slow_reader_in_another_process_holds_the_fast_bridge_back_and_loses_no_state(
    ros_context, process_probe, per_state
):
    """Fast mode, a keep-all reader taking 1 or 5 ms per state: the bridge waits, none is lost.

    The bridge (the console script) runs thousands of states per second and its writers keep the
    last 10 000; unless it waits for this reader's acknowledgements (which come only when a writer
    heartbeat asks), it runs ever further ahead and the reader loses the states the writer dropped.
    A best-effort probe in its own executor sees how far the bridge is. At 5 ms (fewer than 200
    states/s with the executor's own cost) a full reader history takes longer than 0.5 s to
    acknowledge 200 states: the bridge must wait for it, not count it as stuck.
    """
    bridge = process_probe.start(
        'bridge_node', *bridge_arguments('real_time_factor:=0.0', 'publish_clock:=true')
    )
    read = []

    def slow(msg):
        read.append(seconds(msg.header.stamp))
        time.sleep(per_state)  # the reader's own slowness, the case under test

    # The slow reader is the process probe's node, spun in this thread; the best-effort probe of
    # how far the bridge is spins in a thread of its own.
    process_probe.node.create_subscription(JointState, 'joint_states', slow, STATE_CLIENT_QOS)
    probe = rclpy.create_node('bridge_probe', context=ros_context)
    newest = newest_stamps(probe)
    probe_executor = SingleThreadedExecutor(context=ros_context)
    probe_executor.add_node(probe)
    probing = SpinThread(probe_executor)
    leads = []
    try:
        # 12 s of reading from the first state on (the bridge's start-up is not the test's).
        process_probe.spin_until(lambda: read, 60.0, what="the first joint state")
        deadline = time.monotonic() + 12.0
        while time.monotonic() < deadline:
            process_probe.check_running()
            process_probe.executor.spin_once(timeout_sec=0.1)
            if read and newest:
                leads.append(newest[-1] - read[-1])
    finally:
        probing.stop()
        probe.destroy_node()
    output = bridge.stop(signal.SIGTERM)
    steps = np.diff(read)
    assert len(read) > 500, output
    # Every state, in order: one state period (10 ms of simulated time) apart.
    np.testing.assert_allclose(steps, 0.01, atol=1e-6, err_msg=f"states lost: {output}")
    # The reader fell behind (the case under test), and was held back for: the bridge never ran
    # further ahead than its writer keeps (STATE_QOS's depth, 100 s at 100 Hz), while unheld it
    # would be minutes ahead. On a quiet machine it stays within the reader's history (5000
    # states) and what awaits acknowledgement; under load an acknowledgement wait can time out
    # and the bridge then waits shorter (flow_control.STUCK_READER_TIMEOUT), closer to the bound.
    assert max(leads) > 10.0, f"the reader kept up: at most {max(leads):.1f} s behind"
    writer_keeps = STATE_QOS.depth * 0.01
    assert max(leads) < writer_keeps, f"the bridge ran {max(leads):.0f} s of simulated time ahead"


STUCK_READER = """
import rclpy
from fivebfive_planner.ros.qos import STATE_CLIENT_QOS
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('stuck_reader')
received = []


def on_state(msg):
    if not received:
        print('receiving', flush=True)
    received.append(None)


node.create_subscription(JointState, 'joint_states', on_state, STATE_CLIENT_QOS)
print('subscribed', flush=True)
rclpy.spin(node)
"""


@pytest.mark.slow
def test_a_stopped_reader_in_another_process_does_not_stop_the_fast_bridge(process_probe):
    """A reader that never acknowledges (SIGSTOP): after a few waits the bridge steps on, warned.

    Its joint_states reader stuck, the bridge's tool_position readers (none here) acknowledge at
    once: the stuck stream alone decides. The reader is stopped once it has received a state, so
    the bridge's writer has matched it and waits for it.
    """
    bridge = process_probe.start(
        'bridge_node', *bridge_arguments('real_time_factor:=0.0', 'publish_clock:=true')
    )
    stuck = process_probe.start_python('-c', STUCK_READER)
    newest = newest_stamps(process_probe.node)
    process_probe.spin_until(
        lambda: 'receiving\n' in stuck.printed() and len(newest) > 10,
        30.0,
        what="the stuck reader's first state",
    )
    assert 'subscribed\n' in stuck.printed()
    stuck.process.send_signal(signal.SIGSTOP)
    stopped_at = newest[-1]
    # Held for one wait of ACKNOWLEDGEMENT_TIMEOUT (2 s), then at most 50 ms per 200 states (2 s
    # of simulated time): 60 simulated s in well under 30 wall s, however loaded the machine. A
    # bridge that waited the full timeout every time would make 1 simulated s per wall s.
    try:
        process_probe.spin_until(
            lambda: newest[-1] - stopped_at > 60.0, 30.0, what="60 simulated s past the stop"
        )
    finally:
        progress = newest[-1] - stopped_at
        stuck.process.kill()
        stuck.finish()
        output = bridge.stop(signal.SIGTERM)
    assert progress > 60.0, f"{progress:.1f} simulated s in 30 wall s:\n{output}"
    assert 'reader has not acknowledged the states' in output, output
