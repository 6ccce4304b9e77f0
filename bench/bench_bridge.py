"""Bridge benchmarks: simulated seconds per wall second of the simulator alone and of the node.

``make bench`` (``run_bench.py``) prints both; the node's figure includes receiving the trajectory
over DDS, stepping, and publishing and delivering ``joint_states`` at 100 Hz of simulated time.
"""

import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.conversions import to_joint_trajectory_msg
from fivebfive_planner.core import Samples
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.qos import COMMAND_QOS, DIAGNOSTICS_QOS, STATE_QOS
from fivebfive_planner.spinning import spin_until
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.sim import DEFAULT_TIME_STEP, YoubotSim
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory


def benchmark_motion(sim_duration, period=0.01):
    """A smooth out-and-back motion from the candle pose, sampled like the planner's output.

    ``q(t) = candle + rise * 64 s^3 (1 - s)^3`` with ``s = t / sim_duration``: at rest at both ends
    (zero velocity and acceleration), the farthest out at mid-time, where ``rise`` heads 30 % of
    the way to the middle of every joint range (scaled down for motions shorter than 5 s, to stay
    in the limits).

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
    rise = 0.3 * min(1.0, sim_duration / 5.0) * (middle - YOUBOT.candle_positions)
    bump = 64 * s**3 * (1 - s) ** 3
    rate = 192 * s**2 * (1 - s) ** 2 * (1 - 2 * s) / sim_duration
    curvature = 384 * s * (1 - s) * (5 * s**2 - 5 * s + 1) / sim_duration**2
    return times, YOUBOT.candle_positions + bump * rise, rate * rise, curvature * rise


def simulator_real_time_factor(sim_duration=5.0, time_step=DEFAULT_TIME_STEP):
    """Simulated seconds per wall second of :class:`YoubotSim` executing :func:`benchmark_motion`.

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
    with YoubotSim(time_step=time_step) as sim:
        start = time.perf_counter()
        sim.follow(*motion)
        sim.run(sim_duration)
        elapsed = time.perf_counter() - start
        return sim.time / elapsed


def node_real_time_factor(sim_duration=5.0, domain_id=None):
    """Simulated seconds per wall second of the bridge node in fast mode (``real_time_factor`` 0).

    Starts rclpy on a private Context, a :class:`SimBridgeNode` and a client node that sends
    :func:`benchmark_motion` over DDS and subscribes to ``joint_states``;
    the clock runs from the trajectory's acceptance until its execution report arrives, so the
    figure includes receiving, stepping, publishing at 100 Hz of simulated time and delivering the
    states. Run it on loopback (``scripts/with-loopback``) like every rclpy process of the project.

    Parameters
    ----------
    sim_duration : float
        Length of the executed motion (s of simulated time), > 0.
    domain_id : int, optional
        ROS domain for the private context (default: ``ROS_DOMAIN_ID``).

    Returns
    -------
    float

    Raises
    ------
    RuntimeError
        When the bridge rejects the motion.
    fivebfive_planner.spinning.WaitTimeout
        When the client does not connect, or the bridge does not start or finish the motion, within
        ``30 + 10 * sim_duration`` s of wall time.
    """
    motion = Samples(*benchmark_motion(sim_duration))
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes = []
    try:
        bridge = SimBridgeNode(
            context=context, parameter_overrides=[Parameter('real_time_factor', value=0.0)]
        )
        client = rclpy.create_node('bridge_benchmark_client', context=context)
        nodes = [bridge, client]
        reports, rejections, states = [], [], []

        def on_diagnostics(msg):
            reports.extend(s for s in msg.status if s.name.endswith(': execution'))
            rejections.extend(
                s.message
                for s in msg.status
                if s.name.endswith(': trajectory') and s.level == DiagnosticStatus.ERROR
            )

        client.create_subscription(
            DiagnosticArray, '/diagnostics', on_diagnostics, DIAGNOSTICS_QOS
        )
        client.create_subscription(JointState, 'joint_states', states.append, STATE_QOS)
        publisher = client.create_publisher(JointTrajectory, 'planned_trajectory', COMMAND_QOS)
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        timeout = 30.0 + 10 * sim_duration
        spin_until(
            executor,
            lambda: publisher.get_subscription_count() and states,
            timeout,
            what="the benchmark client to connect to the bridge",
        )
        publisher.publish(to_joint_trajectory_msg((0, 0), '', bridge.sim.joint_names, motion))

        def not_rejected():
            if rejections:
                raise RuntimeError(f"the bridge rejected the benchmark motion: {rejections[0]}")

        spin_until(
            executor,
            lambda: bridge.sim.is_executing,
            timeout,
            what="the bridge to start the benchmark motion",
            check=not_rejected,
        )
        start_wall, start_sim = time.perf_counter(), bridge.sim.time
        spin_until(
            executor, lambda: reports, timeout, what="the bridge to finish the benchmark motion"
        )
        return (bridge.sim.time - start_sim) / (time.perf_counter() - start_wall)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
