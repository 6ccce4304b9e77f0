"""Faults: a stopped bridge, a dead simulator, slow and stopped readers in another process."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import ros_helpers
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
from fivebfive_planner.ros.qos import COMMAND_QOS, STATE_CLIENT_QOS
from fivebfive_planner.ros.spinning import SpinThread, spin_for
from fivebfive_sim_bridge.conversions import report_from_diagnostics
from motions import rest_to_rest
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

# --- faults ---


def bridge_process(domain_id, *parameters):
    return subprocess.Popen(
        [str(Path(sys.executable).parent / 'bridge_node'), '--ros-args']
        + [arg for parameter in parameters for arg in ('-p', parameter)],
        env={**os.environ, 'ROS_DOMAIN_ID': str(domain_id)},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


@pytest.mark.slow
@pytest.mark.parametrize('stop', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
def test_a_stopped_bridge_reports_the_motion_it_aborts_and_a_restarted_one_where_it_starts(
    ros_context, stop
):
    """The console script stopped mid-motion: an aborted report arrives, then it exits 0."""
    home = '[' + ', '.join(repr(float(v)) for v in HOME) + ']'
    process = bridge_process(ros_context.get_domain_id(), f'initial_positions:={home}')
    client = rclpy.create_node('fault_client', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(client)
    diagnostics = []
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, COMMAND_QOS)
    publisher = client.create_publisher(JointTrajectory, 'planned_trajectory', COMMAND_QOS)

    def statuses(task):
        return [
            s for a in diagnostics for s in a.status if s.name == f'/fivebfive_sim_bridge: {task}'
        ]

    def alive():
        assert process.poll() is None, f"the bridge exited: {process.communicate()[0]}"

    def spin_until_checked(predicate, timeout=30.0):
        ros_helpers.spin_until(executor, predicate, timeout, check=alive)

    outputs = []
    try:
        spin_until_checked(lambda: publisher.get_subscription_count() and statuses('start'))
        # Real time: 4 s of motion, stopped after about 1 s.
        publisher.publish(trajectory_msg(*move_then_hold(HOME, ABOVE_PICK, move=4.0, hold=1.0)))
        spin_until_checked(lambda: statuses('trajectory'))
        assert statuses('trajectory')[0].level == DiagnosticStatus.OK
        spin_for(executor, 1.0)
        process.send_signal(stop)
        ros_helpers.spin_until(executor, lambda: statuses('execution'), 15.0)
        outputs.append(process.communicate(timeout=15)[0])
    finally:
        if process.poll() is None:
            process.kill()
            outputs.append(process.communicate()[0])
    assert process.returncode == 0, outputs
    (aborted,) = statuses('execution')
    assert aborted.level == DiagnosticStatus.ERROR
    assert 'aborted after' in aborted.message and 'the bridge is stopping' in aborted.message
    report = report_from_diagnostics(aborted)
    assert report['outcome'] == 'aborted' and not report['completed']
    assert 0.5 < report['duration'] < 4.0
    assert np.all(report['rms_error'] > 0) and np.all(report['rms_error'] < RMS_GOAL)
    assert 'trajectory aborted after' in outputs[0]
    # Restarted: it says where it starts, on the log and on /diagnostics.
    restarted = bridge_process(ros_context.get_domain_id(), 'initial_positions:=' + home)
    try:
        ros_helpers.spin_until(executor, lambda: len(statuses('start')) == 2, 30.0)
    finally:
        restarted.send_signal(signal.SIGTERM)
        output = restarted.communicate(timeout=15)[0]
        executor.shutdown()
        client.destroy_node()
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
    ros_context, per_state
):
    """Fast mode, a keep-all reader taking 1 or 5 ms per state: the bridge waits, none is lost.

    The bridge (the console script) runs thousands of states per second and its writers keep the
    last 10 000; unless it waits for this reader's acknowledgements (which come only when a writer
    heartbeat asks), it runs ever further ahead and the reader loses the states the writer dropped.
    A best-effort probe in its own executor sees how far the bridge is. At 5 ms (fewer than 200
    states/s with the executor's own cost) a full reader history takes longer than 0.5 s to
    acknowledge 200 states: the bridge must wait for it, not count it as stuck.
    """
    process = bridge_process(
        ros_context.get_domain_id(), 'real_time_factor:=0.0', 'publish_clock:=true'
    )
    reader = rclpy.create_node('slow_reader', context=ros_context)
    probe = rclpy.create_node('bridge_probe', context=ros_context)
    read, newest = [], []

    def slow(msg):
        read.append(seconds(msg.header.stamp))
        time.sleep(per_state)

    reader.create_subscription(JointState, 'joint_states', slow, STATE_CLIENT_QOS)
    probe.create_subscription(
        JointState, 'joint_states', lambda msg: newest.append(seconds(msg.header.stamp)), 1
    )
    slow_executor, probe_executor = (SingleThreadedExecutor(context=ros_context) for _ in range(2))
    slow_executor.add_node(reader)
    probe_executor.add_node(probe)
    probing = SpinThread(probe_executor)
    leads = []
    try:
        deadline = time.monotonic() + 12.0
        while time.monotonic() < deadline:
            assert process.poll() is None, f"the bridge exited: {process.communicate()[0]}"
            slow_executor.spin_once(timeout_sec=0.1)
            if read and newest:
                leads.append(newest[-1] - read[-1])
    finally:
        probing.stop()
        slow_executor.shutdown()
        process.send_signal(signal.SIGTERM)
        output = process.communicate(timeout=15)[0]
        reader.destroy_node()
        probe.destroy_node()
    steps = np.diff(read)
    assert len(read) > 500, output
    # Every state, in order: one state period (10 ms of simulated time) apart.
    np.testing.assert_allclose(steps, 0.01, atol=1e-6, err_msg=f"states lost: {output}")
    # The reader fell behind (the case under test), and was held back for: the bridge never ran
    # further ahead than the reader's history (5000 states, 50 s) and the states awaiting
    # acknowledgement, while unheld it would be minutes ahead.
    assert max(leads) > 10.0, f"the reader kept up: at most {max(leads):.1f} s behind"
    assert max(leads) < 70.0, f"the bridge ran {max(leads):.0f} s of simulated time ahead"


STUCK_READER = """
import rclpy
from fivebfive_planner.ros.qos import STATE_CLIENT_QOS
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('stuck_reader')
node.create_subscription(JointState, 'joint_states', lambda msg: None, STATE_CLIENT_QOS)
print('subscribed', flush=True)
rclpy.spin(node)
"""


@pytest.mark.slow
def test_a_stopped_reader_in_another_process_does_not_stop_the_fast_bridge(ros_context):
    """A reader that never acknowledges (SIGSTOP): after a few waits the bridge steps on, warned.

    Its joint_states reader stuck, the bridge's tool_position readers (none here) acknowledge at
    once: the stuck stream alone decides.
    """
    env = {**os.environ, 'ROS_DOMAIN_ID': str(ros_context.get_domain_id())}
    process = bridge_process(
        ros_context.get_domain_id(), 'real_time_factor:=0.0', 'publish_clock:=true'
    )
    stuck = subprocess.Popen(
        [sys.executable, '-c', STUCK_READER], env=env, stdout=subprocess.PIPE, text=True
    )
    probe = rclpy.create_node('bridge_probe', context=ros_context)
    newest = []
    probe.create_subscription(
        JointState, 'joint_states', lambda msg: newest.append(seconds(msg.header.stamp)), 1
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(probe)
    try:
        assert stuck.stdout.readline() == 'subscribed\n'
        ros_helpers.spin_until(executor, lambda: len(newest) > 10, 30.0)
        spin_for(executor, 2.0)  # the reader's DDS has matched and is acknowledging
        stuck.send_signal(signal.SIGSTOP)
        stopped_at = newest[-1]
        spin_for(executor, 8.0)
        progress = newest[-1] - stopped_at
    finally:
        executor.shutdown()
        probe.destroy_node()
        stuck.kill()
        stuck.wait(10)
        process.send_signal(signal.SIGTERM)
        output = process.communicate(timeout=15)[0]
    # Held for one wait of ACKNOWLEDGEMENT_TIMEOUT (2 s), then at most 50 ms per 200 states (2 s).
    assert progress > 60.0, f"{progress:.1f} simulated s in 8 wall s:\n{output}"
    assert 'reader has not acknowledged the states' in output, output
