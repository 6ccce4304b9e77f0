"""What an idle planner costs beside a fast ``joint_states`` publisher in another process.

``make bench`` (``run_bench.py``, table 5d) starts the ``planner_node`` console script, lets a
second process publish ``joint_states`` at a driver's rate (1 kHz: a Franka; 500 Hz: a UR), and
reads the planner's process CPU time (``/proc/<pid>/stat``) over a window in which nothing is
planned. Beside it, in the same run: the planner with no publisher, and a baseline node that
takes every message with an executor (a keep-last-1 subscription, as the planner did before it
read the state on demand).
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# A joint_states publisher on an absolute schedule for the given seconds after it says it is ready;
# then prints how many it sent per second.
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

READY_TIMEOUT = 60.0  # s for a listener to start on a loaded machine
# s after the listener is ready before the window, for the publisher to start and match
DISCOVERY = {'full': 2.0, 'quick': 0.5}
WINDOW = {'full': 20.0, 'quick': 1.0}  # s measured


def process_cpu_seconds(pid):
    """User plus system CPU time (s) of process ``pid`` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def idle_cpu_percent(listener, rate, window, discovery):
    """CPU (% of one core) of ``listener`` over ``window`` s, ``joint_states`` coming at ``rate``.

    Parameters
    ----------
    listener : {'planner', 'baseline'}
        The ``planner_node`` console script, or :data:`BASELINE`.
    rate : float
        Messages per second from the publisher process; 0: no publisher.
    window : float
        Seconds measured.
    discovery : float
        Seconds between the listener's readiness and the window.

    Returns
    -------
    dict
        ``cpu_percent`` and ``achieved_rate`` (messages per second the publisher sent).
    """
    if listener == 'planner':
        command = [str(Path(sys.executable).with_name('planner_node'))]
    else:
        command = [sys.executable, '-c', BASELINE]
    logs = [tempfile.TemporaryFile(mode='w+') for _ in range(2)]
    listening = subprocess.Popen(command, stdout=logs[0], stderr=subprocess.STDOUT)
    publishing = None
    try:
        _await_ready(listening, logs[0])
        if rate > 0:
            publishing = subprocess.Popen(
                [sys.executable, '-c', PUBLISHER, str(rate), str(discovery + window + 0.5)],
                stdout=logs[1],
                stderr=subprocess.STDOUT,
            )
            _await_ready(publishing, logs[1])
        time.sleep(discovery)  # a benchmark's settling time, not a wait for an event
        before, started = process_cpu_seconds(listening.pid), time.monotonic()
        time.sleep(window)
        used = process_cpu_seconds(listening.pid) - before
        elapsed = time.monotonic() - started
        achieved = 0.0
        if publishing is not None:
            publishing.wait(timeout=READY_TIMEOUT)
            logs[1].seek(0)
            achieved = float(logs[1].read().split()[-1])
        return {'cpu_percent': 100.0 * used / elapsed, 'achieved_rate': achieved}
    finally:
        for process in (publishing, listening):
            if process is not None and process.poll() is None:
                process.kill()  # measured already: nothing of its shutdown matters
                process.wait(timeout=10.0)
        for log in logs:
            log.close()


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


def run(quick, rate=1000.0):
    """Table 5d: the idle planner beside ``rate`` Hz, alone, and the baseline beside it."""
    mode = 'quick' if quick else 'full'
    window = WINDOW[mode]
    cases = {
        'planner_alone': ('planner', 0.0),
        'planner_beside_driver': ('planner', rate),
        'baseline_beside_driver': ('baseline', rate),
    }
    result = {'rate_hz': rate, 'window_s': window}
    print(f"   {'listener':<58} {'CPU of one core':>16} {'states/s':>9}")
    labels = {
        'planner_alone': "planner_node, no joint_states",
        'planner_beside_driver': f"planner_node beside joint_states at {rate:g} Hz",
        'baseline_beside_driver': "a node whose executor takes every message (baseline)",
    }
    for key, (listener, hz) in cases.items():
        result[key] = idle_cpu_percent(listener, hz, window, DISCOVERY[mode])
        figures = result[key]
        print(
            f"   {labels[key]:<58} {figures['cpu_percent']:>14.2f} % "
            f"{figures['achieved_rate']:>9.0f}"
        )
    planner = result['planner_beside_driver']['cpu_percent']
    result['goal'] = {
        'name': f"idle planner beside {rate:g} Hz joint_states <= 3 % of a CPU",
        'value': planner,
        'threshold': 3.0,
        'status': 'PASS' if planner <= 3.0 else 'FAIL',
    }
    print(f"   {result['goal']['status']}  {result['goal']['name']}: {planner:.2f} %")
    return result
