"""Bridge benchmarks: simulated seconds per wall second of the simulator and of the node.

``make bench`` (``run_bench.py``) prints them: the simulator alone; the node in fast mode in every
executor arrangement of ``fivebfive_sim_bridge.arrangements.ARRANGEMENTS`` (receiving the
trajectory over DDS, stepping, publishing and delivering ``joint_states`` at 100 Hz of simulated
time, with the states the client received); and the factor the node achieves over a real-time run.
"""

import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.core import Samples
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import seconds, to_joint_trajectory_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import COMMAND_QOS, DIAGNOSTICS_QOS, STATE_CLIENT_QOS
from fivebfive_planner.ros.spinning import spin_for, spin_until
from fivebfive_sim_bridge.arrangements import Spinning
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.plant import DEFAULT_TIME_STEP
from fivebfive_sim_bridge.sim import ArmSim
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory


def benchmark_motion(sim_duration, period=0.01):
    """A smooth out-and-back motion from the candle pose, sampled like the planner's output.

    ``q(t) = candle + rise * 64 s^3 (1 - s)^3`` with ``s = t / sim_duration``: at rest at both ends
    (zero velocity and acceleration), the farthest out at mid-time, where ``rise`` heads 30 % of
    the way to the middle of every joint range (scaled down, for short motions, to 90 % of the
    arm's velocity and acceleration limits, which the bridge enforces).

    Parameters
    ----------
    sim_duration : float
        Duration (s), > 0.
    period : float
        Sample spacing (s); the last sample is at ``sim_duration``.

    Returns
    -------
    times, positions, velocities, accelerations : ndarray
        Shapes (m,) and (m, 5): s, rad, rad/s, rad/s^2.
    """
    sim_duration = float(sim_duration)
    if not (np.isfinite(sim_duration) and sim_duration > 0):
        raise ValueError(f"sim_duration must be > 0 s, got {sim_duration!r}")
    times = np.append(np.arange(0.0, sim_duration, period), sim_duration)
    s = (times / sim_duration)[:, None]
    middle = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
    rise = 0.3 * (middle - YOUBOT.candle_positions)
    bump = 64 * s**3 * (1 - s) ** 3
    rate = 192 * s**2 * (1 - s) ** 2 * (1 - 2 * s) / sim_duration
    curvature = 384 * s * (1 - s) * (5 * s**2 - 5 * s + 1) / sim_duration**2
    # Peaks over s in [0, 1] (the samples may miss them): |rate| at s = (5 -+ sqrt 5) / 10,
    # |curvature| 24 at s = 0.5.
    at = (5 - 5**0.5) / 10
    peak_rate = 192 * at**2 * (1 - at) ** 2 * (1 - 2 * at) / sim_duration
    peak_curvature = 24.0 / sim_duration**2
    moving = rise != 0
    scale = min(
        1.0,
        0.9 * float(np.min(YOUBOT.max_velocity[moving] / (peak_rate * np.abs(rise[moving])))),
        0.9
        * float(np.min(YOUBOT.max_acceleration[moving] / (peak_curvature * np.abs(rise[moving])))),
    )
    rise = scale * rise
    return times, YOUBOT.candle_positions + bump * rise, rate * rise, curvature * rise


def simulator_real_time_factor(sim_duration=5.0, time_step=DEFAULT_TIME_STEP):
    """Simulated seconds per wall second of :class:`ArmSim` executing :func:`benchmark_motion`.

    The simulator alone, stepped flat out; ``node_real_time_factor`` measures the
    node.

    Parameters
    ----------
    sim_duration : float
        Simulated time to run (s), > 0.
    time_step : float
        Physics step (s).

    Returns
    -------
    float
        Real-time factor (> 1: faster than real time).
    """
    motion = benchmark_motion(sim_duration)
    with ArmSim(time_step=time_step) as sim:
        start = time.perf_counter()
        sim.follow(*motion)
        sim.run(sim_duration)
        elapsed = time.perf_counter() - start
        return sim.time / elapsed


def node_real_time_factor(
    sim_duration=5.0, arrangement='single', domain_id=None, switch_interval=None
):
    """Simulated seconds per wall second of the bridge node in fast mode (``real_time_factor`` 0).

    Starts rclpy on a private Context, a :class:`SimBridgeNode` (``publish_clock``), a planner node
    (it subscribes to ``joint_states``, as in a real launch) and a client node that sends
    :func:`benchmark_motion` to ``planned_trajectory`` and subscribes to ``joint_states`` with
    ``STATE_CLIENT_QOS`` (keep all), spun in ``arrangement``. The factor is the motion's simulated
    time over the wall time between the publication of its first and its last state (their DDS
    source timestamps, taken by the writer in ``publish()``), so it includes stepping and
    publishing at 100 Hz of simulated time; how long the client then took to read them all is
    ``client_lag_s``. Run it on loopback (``scripts/with-loopback``) like every rclpy process of
    the project.

    Parameters
    ----------
    sim_duration : float
        Length of the executed motion (s of simulated time), > 0.
    arrangement : str
        A key of ``fivebfive_sim_bridge.arrangements.ARRANGEMENTS``.
    domain_id : int, optional
        ROS domain for the private context (default: ``ROS_DOMAIN_ID``).
    switch_interval : float, optional
        ``sys.setswitchinterval`` for the run (s; restored after it): how long a thread that
        wants the GIL waits before the holder must let go (Python's default 0.005).

    Returns
    -------
    dict
        ``real_time_factor`` (float); ``observed_real_time_factor``, the same span read from the
        bridge's simulated time by the waiting thread (a lower bound: under a
        MultiThreadedExecutor that thread waits for the GIL for up to hundreds of ms between
        readings); ``states_published`` (during the motion, from the simulated times),
        ``states_received`` (of those, by the client) and ``client_lag_s`` (wall seconds from the
        motion's end in the simulation to the client's receipt of its last state).

    Raises
    ------
    RuntimeError
        When the bridge rejects the motion.
    fivebfive_planner.ros.spinning.WaitTimeout
        When the client does not connect, or the bridge does not start or finish the motion, within
        ``30 + 10 * sim_duration`` s of wall time.
    """
    motion = Samples(*benchmark_motion(sim_duration))
    default_interval = sys.getswitchinterval()
    if switch_interval is not None:
        sys.setswitchinterval(switch_interval)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes, spinning = [], None
    try:
        # Paced until the motion is sent, so the client does not start with a backlog of idle
        # states.
        bridge = SimBridgeNode(
            context=context, parameter_overrides=[Parameter('publish_clock', value=True)]
        )
        nodes.append(bridge)
        planner = PlannerNode(context=context)
        nodes.append(planner)
        client = rclpy.create_node('bridge_benchmark_client', context=context)
        nodes.append(client)
        reports, rejections, acceptances, stamps = [], [], [], []

        def on_diagnostics(msg):
            for status in msg.status:
                if status.name.endswith(': execution'):
                    reports.append((status, msg.header.stamp))
                elif status.name.endswith(': trajectory'):
                    target = rejections if status.level == DiagnosticStatus.ERROR else acceptances
                    target.append((status.message, msg.header.stamp))

        client.create_subscription(
            DiagnosticArray, '/diagnostics', on_diagnostics, DIAGNOSTICS_QOS
        )
        # Each state's stamp and its DDS source timestamp (wall clock ns, taken by the writer at
        # publish(): the bridge's own pace, whatever the GIL makes the readers wait).
        published_at = []

        def on_state(msg, info):
            stamps.append(seconds(msg.header.stamp))
            published_at.append(info['source_timestamp'])

        client.create_subscription(JointState, 'joint_states', on_state, STATE_CLIENT_QOS)
        publisher = client.create_publisher(JointTrajectory, 'planned_trajectory', COMMAND_QOS)
        spinning = Spinning(context, arrangement, [bridge, planner, client])
        timeout = 30.0 + 10 * sim_duration
        spinning.wait_until(
            lambda: publisher.get_subscription_count() and stamps,
            timeout,
            what="the benchmark client to connect to the bridge",
        )
        bridge.set_parameters([Parameter('real_time_factor', value=0.0)])
        publisher.publish(to_joint_trajectory_msg((0, 0), '', bridge.sim.joint_names, motion))

        def not_rejected():
            if rejections:
                raise RuntimeError(f"the bridge rejected the benchmark motion: {rejections[0][0]}")

        # The bridge's simulated time against the wall clock, read as often as the client spins.
        progress = []

        def sample_progress():
            progress.append((time.monotonic(), bridge.sim.time))
            not_rejected()

        spinning.wait_until(
            lambda: reports,
            timeout,
            what="the bridge to execute the benchmark motion",
            check=sample_progress,
        )
        sample_progress()  # past the end: the report came after it
        # Idle again: real time, so the client's backlog is the motion's states.
        bridge.set_parameters([Parameter('real_time_factor', value=1.0)])
        start_sim, end_sim = seconds(acceptances[0][1]), seconds(reports[0][1])
        walls, sims = np.array(progress).T
        # The last reading before the motion's start and the first after its end: the span
        # includes the motion (a lower bound of the factor, tight when readings are frequent).
        before = max(np.searchsorted(sims, start_sim, side='right') - 1, 0)
        after = min(np.searchsorted(sims, end_sim, side='left'), len(sims) - 1)
        start_wall, end_wall = walls[before], walls[after]
        # Every state of the motion, delivered (the client may still be reading them).
        period = 1.0 / bridge.settings.state_rate
        published = int(round((end_sim - start_sim) / period)) + 1
        spinning.wait_until(
            lambda: stamps[-1] >= end_sim,
            timeout,
            what="the client to receive the states up to the motion's end",
        )
        received_stamps = np.array(stamps[:])
        in_motion = (received_stamps >= start_sim) & (received_stamps <= end_sim + 1e-9)
        received = np.count_nonzero(in_motion)
        delivered = time.monotonic()
        motion_stamps = received_stamps[in_motion]
        motion_published = np.array(published_at[: len(received_stamps)])[in_motion]
        return {
            'real_time_factor': (motion_stamps[-1] - motion_stamps[0])
            / ((motion_published[-1] - motion_published[0]) * 1e-9),
            'observed_real_time_factor': (end_sim - start_sim) / (end_wall - start_wall),
            'client_lag_s': delivered - end_wall,
            'states_published': published,
            'states_received': int(received),
        }
    finally:
        if spinning is not None:
            spinning.close()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        sys.setswitchinterval(default_interval)


def real_time_accuracy(wall_duration=60.0, domain_id=None):
    """The bridge's achieved real-time factor at ``real_time_factor`` 1.0 over ``wall_duration``.

    The bridge (``publish_clock``) and a client reading its ``joint_states`` in one
    ``SingleThreadedExecutor``; simulated time elapsed between the first and the last state the
    client received, over the steady-clock time between their receipts.

    Returns
    -------
    dict
        ``real_time_factor`` (float, 1.0 is exact), ``wall_s`` and ``simulated_s``.
    """
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes = []
    try:
        bridge = SimBridgeNode(
            context=context, parameter_overrides=[Parameter('publish_clock', value=True)]
        )
        nodes.append(bridge)
        client = rclpy.create_node('bridge_pace_client', context=context)
        nodes.append(client)
        received = []
        client.create_subscription(
            JointState,
            'joint_states',
            lambda m: received.append((time.monotonic(), seconds(m.header.stamp))),
            STATE_CLIENT_QOS,
        )
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        spin_until(executor, lambda: received, 30.0, what="the first state")
        spin_for(executor, wall_duration)
        (wall_0, sim_0), (wall_1, sim_1) = received[0], received[-1]
        return {
            'real_time_factor': (sim_1 - sim_0) / (wall_1 - wall_0),
            'wall_s': wall_1 - wall_0,
            'simulated_s': sim_1 - sim_0,
        }
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
