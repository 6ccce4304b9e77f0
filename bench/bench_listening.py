"""What an idle planner costs beside a fast ``joint_states`` publisher in another process.

``make bench`` (``run_bench.py``, table 5d) starts the ``planner_node`` console script and a
baseline node that takes every message with an executor (a keep-last-1 subscription, as the
planner did before it read the state on demand), and reads each process's CPU time
(``/proc/<pid>/stat``) over two windows in which nothing is planned: one with no ``joint_states``,
then one while a third process publishes them at a driver's rate (1 kHz: a Franka; 500 Hz: a UR).
The three processes start together, in the namespace ``/listening`` (so that they hear no other
benchmark's ``joint_states``); the driver waits for its go.
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# A joint_states publisher: says it is ready, waits for a line on stdin, then publishes on an
# absolute schedule for the given seconds and prints how many it sent per second.
PUBLISHER = """
import sys, time
import rclpy
from sensor_msgs.msg import JointState
rate, seconds = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node('bench_joint_state_driver')
publisher = node.create_publisher(JointState, 'joint_states', 10)
names = [f'arm_joint_{k}' for k in range(1, 6)]
print('ready', flush=True)
sys.stdin.readline()
start = time.monotonic()
sent = 0
while time.monotonic() < start + seconds:
    publisher.publish(JointState(name=names, position=[0.0, 1.5708, 0.0, 1.5708, 0.0]))
    sent += 1
    time.sleep(max(0.0, start + sent / rate - time.monotonic()))
print(sent / (time.monotonic() - start), flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""

# What the planner did before: an executor takes every message of a keep-last-1 subscription.
BASELINE = """
import rclpy
from fivebfive_planner.ros.qos import JOINT_STATE_INPUT_QOS
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('bench_taking_listener')
node.create_subscription(JointState, 'joint_states', lambda msg: None, JOINT_STATE_INPUT_QOS,
                         raw=True)
print('ready', flush=True)
rclpy.spin(node)
"""

# Every process's nodes and relative topics in this namespace.
ROS_ARGUMENTS = ['--ros-args', '-r', '__ns:=/listening']
READY_TIMEOUT = 60.0  # s for a listener to start on a loaded machine
# s after the listener is ready before the window, for the publisher to start and match
DISCOVERY = {'full': 2.0, 'quick': 0.25}
WINDOW = {'full': 20.0, 'quick': 0.5}  # s measured


def process_cpu_seconds(pid):
    """User plus system CPU time (s) of process ``pid`` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def idle_cpu_percents(rate, window, discovery):
    """CPU (% of one core) of the idle planner and the baseline, without and with a driver.

    Parameters
    ----------
    rate : float
        Messages per second from the publisher process in the second window, > 0.
    window : float
        Seconds measured, each window.
    discovery : float
        Seconds before each window: for the processes to match.

    Returns
    -------
    dict
        ``planner_alone`` (the first window), ``planner_beside_driver`` and
        ``baseline_beside_driver`` (the second): each ``cpu_percent`` and ``achieved_rate``
        (messages per second the publisher sent; 0 in the first window).
    """
    commands = {
        'planner': [str(Path(sys.executable).with_name('planner_node')), *ROS_ARGUMENTS],
        'baseline': [sys.executable, '-c', BASELINE, *ROS_ARGUMENTS],
        'driver': [
            sys.executable,
            '-c',
            PUBLISHER,
            str(rate),
            str(discovery + window + 0.5),
            *ROS_ARGUMENTS,
        ],
    }
    logs = {name: tempfile.TemporaryFile(mode='w+') for name in commands}
    processes = {}
    try:
        for name, command in commands.items():
            processes[name] = subprocess.Popen(
                command,
                stdin=subprocess.PIPE if name == 'driver' else subprocess.DEVNULL,
                stdout=logs[name],
                stderr=subprocess.STDOUT,
                text=True,
            )
        for name, process in processes.items():
            _await_ready(process, logs[name])
        listeners = {name: processes[name].pid for name in ('planner', 'baseline')}
        time.sleep(discovery)  # a benchmark's settling time, not a wait for an event
        alone = _cpu_percents(listeners, window)
        driver = processes['driver']
        driver.stdin.write('go\n')
        driver.stdin.close()
        time.sleep(discovery)
        beside = _cpu_percents(listeners, window)
        driver.wait(timeout=READY_TIMEOUT)
        logs['driver'].seek(0)
        achieved = float(logs['driver'].read().split()[-1])
        return {
            'planner_alone': {'cpu_percent': alone['planner'], 'achieved_rate': 0.0},
            'planner_beside_driver': {'cpu_percent': beside['planner'], 'achieved_rate': achieved},
            'baseline_beside_driver': {
                'cpu_percent': beside['baseline'],
                'achieved_rate': achieved,
            },
        }
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.kill()  # measured already: nothing of its shutdown matters
                process.wait(timeout=10.0)
        for log in logs.values():
            log.close()


def _cpu_percents(pids, window):
    """CPU (% of one core) of each process of ``pids`` (name -> pid) over ``window`` s."""
    before, started = (
        {name: process_cpu_seconds(pid) for name, pid in pids.items()},
        time.monotonic(),
    )
    time.sleep(window)
    used = {name: process_cpu_seconds(pid) - before[name] for name, pid in pids.items()}
    elapsed = time.monotonic() - started
    return {name: 100.0 * seconds / elapsed for name, seconds in used.items()}


def _await_ready(process, log):
    """Until ``process`` says it is ready, so that its start-up stays out of the window."""
    deadline = time.monotonic() + READY_TIMEOUT
    while time.monotonic() < deadline:
        log.seek(0)
        if 'ready' in log.read():
            return
        if process.poll() is not None:
            raise RuntimeError(f"{process.args[0]} exited with {process.returncode}")
        time.sleep(0.05)
    raise TimeoutError(f"{process.args[0]} not ready within {READY_TIMEOUT:g} s")


def measure_listening(quick, rate=1000.0):
    """Table 5d's figures: the idle planner alone and beside ``rate`` Hz, the baseline beside."""
    mode = 'quick' if quick else 'full'
    result = {'rate_hz': rate, 'window_s': WINDOW[mode]}
    result.update(idle_cpu_percents(rate, WINDOW[mode], DISCOVERY[mode]))
    planner = result['planner_beside_driver']['cpu_percent']
    result['goal'] = {
        'name': f"idle planner beside {rate:g} Hz joint_states <= 3 % of a CPU",
        'value': planner,
        'threshold': 3.0,
        'status': 'PASS' if planner <= 3.0 else 'FAIL',
    }
    return result


def print_listening(result):
    """Print the table of :func:`measure_listening`'s figures."""
    labels = {
        'planner_alone': "planner_node, no joint_states",
        'planner_beside_driver': f"planner_node beside joint_states at {result['rate_hz']:g} Hz",
        'baseline_beside_driver': "a node whose executor takes every message (baseline)",
    }
    print(f"   {'listener':<58} {'CPU of one core':>16} {'states/s':>9}")
    for key, label in labels.items():
        figures = result[key]
        print(f"   {label:<58} {figures['cpu_percent']:>14.2f} % {figures['achieved_rate']:>9.0f}")
    goal = result['goal']
    print(f"   {goal['status']}  {goal['name']}: {goal['value']:.2f} %")


def run(quick, rate=1000.0):
    """Table 5d: measure and print; return the figures."""
    result = measure_listening(quick, rate)
    print_listening(result)
    return result
