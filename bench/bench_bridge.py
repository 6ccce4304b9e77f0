"""Bridge benchmarks: simulated seconds per wall second of the simulator and of the node.

``make bench`` (``run_bench.py``) prints them for the youBot and the Panda: the simulator alone;
the node in fast mode in every executor arrangement of
``fivebfive_sim_bridge.arrangements.ARRANGEMENTS`` (receiving the trajectory over DDS, stepping,
publishing and delivering ``joint_states`` at 100 Hz of simulated time, with the states the client
received); and the factor the node achieves over a real-time run. :class:`FastModeRig` keeps one
bridge, planner and client per arm for all of its runs, so an arm's simulator starts once.
"""

import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.core import Samples
from fivebfive_planner.node.conversions import seconds, to_joint_trajectory_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import COMMAND_QOS, DIAGNOSTICS_QOS, STATE_CLIENT_QOS
from fivebfive_sim_bridge.arrangements import Spinning
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.bridge_robot import acceptance_limits, load_robot, rest_positions
from fivebfive_sim_bridge.demo.robots import demo_robot
from fivebfive_sim_bridge.plant import DEFAULT_TIME_STEP
from fivebfive_sim_bridge.sim import ArmSim
from rclpy.context import Context
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

# The arms of the bridge benchmarks (fivebfive_sim_bridge.demo.robots keys).
ROBOTS = ('youbot', 'panda')


def bridge_robot(robot):
    """The arm the bridge simulates for ``robot`` (a :data:`ROBOTS` key): a SimulatedRobot."""
    return load_robot(**demo_robot(robot).bridge_parameters())


def benchmark_motion(sim_duration, period=0.01, arm=None):
    """A smooth out-and-back motion from the arm's rest pose, sampled like the planner's output.

    ``q(t) = rest + rise * 64 s^3 (1 - s)^3`` with ``s = t / sim_duration``: at rest at both ends
    (zero velocity and acceleration), the farthest out at mid-time, where ``rise`` heads 30 % of
    the way to the middle of every joint range (scaled down, for short motions, to 90 % of the
    arm's velocity and acceleration limits, which the bridge enforces).

    Parameters
    ----------
    sim_duration : float
        Duration (s), > 0.
    period : float
        Sample spacing (s); the last sample is at ``sim_duration``.
    arm : fivebfive_sim_bridge.bridge_robot.SimulatedRobot, optional
        The arm (default: the youBot, from its candle pose); its rest pose is the bridge's
        default start (``bridge_robot.rest_positions``).

    Returns
    -------
    times, positions, velocities, accelerations : ndarray
        Shapes (m,) and (m, dof): s, rad, rad/s, rad/s^2.
    """
    sim_duration = float(sim_duration)
    if not (np.isfinite(sim_duration) and sim_duration > 0):
        raise ValueError(f"sim_duration must be > 0 s, got {sim_duration!r}")
    arm = arm or load_robot()
    limits = acceptance_limits(arm.model)
    rest = rest_positions(arm)
    times = np.append(np.arange(0.0, sim_duration, period), sim_duration)
    s = (times / sim_duration)[:, None]
    lower, upper = limits['position_lower'], limits['position_upper']
    ranged = np.isfinite(lower) & np.isfinite(upper)
    middle = rest.copy()
    middle[ranged] = (lower[ranged] + upper[ranged]) / 2
    rise = 0.3 * (middle - rest)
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
        1.0, 0.9 * np.min(limits['max_velocity'][moving] / (peak_rate * abs(rise[moving])))
    )
    if limits['max_acceleration'] is not None:
        accelerations = limits['max_acceleration'][moving]
        scale = min(scale, 0.9 * np.min(accelerations / (peak_curvature * abs(rise[moving]))))
    rise = float(scale) * rise
    return times, rest + bump * rise, rate * rise, curvature * rise


def simulator_real_time_factor(sim_duration=5.0, time_step=DEFAULT_TIME_STEP, arm=None):
    """Simulated seconds per wall second of :class:`ArmSim` executing :func:`benchmark_motion`.

    The simulator alone, stepped flat out; :meth:`FastModeRig.fast_mode_run` measures the node.

    Parameters
    ----------
    sim_duration : float
        Simulated time to run (s), > 0.
    time_step : float
        Physics step (s).
    arm : fivebfive_sim_bridge.bridge_robot.SimulatedRobot, optional
        The arm (default: the youBot).

    Returns
    -------
    float
        Real-time factor (> 1: faster than real time).
    """
    arm = arm or load_robot()
    motion = benchmark_motion(sim_duration, arm=arm)
    with ArmSim(arm, time_step=time_step) as sim:
        start = time.perf_counter()
        sim.follow(*motion)
        sim.run(sim_duration)
        elapsed = time.perf_counter() - start
        return sim.time / elapsed


class _Client:
    """A client node: publishes to ``planned_trajectory``, keeps every state and bridge status.

    Subscribes to ``joint_states`` with ``STATE_CLIENT_QOS`` (keep all) and to ``/diagnostics``
    (the statuses of the bridge named ``bridge``); callbacks only store.
    """

    def __init__(self, context, bridge):
        self.node = rclpy.create_node('bridge_benchmark_client', context=context)
        self._bridge = bridge  # the full name of the bridge whose statuses count
        self.reports, self.rejections, self.acceptances = [], [], []
        # Each state's stamp (s), its DDS source timestamp (wall clock ns, taken by the writer at
        # publish(): the bridge's own pace, whatever the GIL makes the readers wait) and when the
        # client took it (time.monotonic()).
        self.stamps, self.published_at, self.taken_at = [], [], []
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self.node.create_subscription(JointState, 'joint_states', self._on_state, STATE_CLIENT_QOS)
        self.publisher = self.node.create_publisher(
            JointTrajectory, 'planned_trajectory', COMMAND_QOS
        )

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name == f'{self._bridge}: execution':
                self.reports.append((status, msg.header.stamp))
            elif status.name == f'{self._bridge}: trajectory':
                target = (
                    self.rejections if status.level == DiagnosticStatus.ERROR else self.acceptances
                )
                target.append((status.message, msg.header.stamp))

    def _on_state(self, msg, info):
        self.stamps.append(seconds(msg.header.stamp))
        self.published_at.append(info['source_timestamp'])
        self.taken_at.append(time.monotonic())


class FastModeRig:
    """One arm's bridge (``publish_clock``) on a private rclpy Context, for run after run.

    Each run adds a planner node (it subscribes to ``joint_states``, as in a real launch) and a
    :class:`_Client` of its own, spins them with the bridge in an arrangement of its own and
    destroys them after. Not the bridge: its simulator process starts once per rig, and only a
    run's one trajectory reaches it, taken long before the run ends. (A node moved to another
    executor loses any event the old one was about to hand out: rclpy keeps the entity marked as
    taken.) Between runs nothing spins the bridge and it runs in real time. Run it on loopback
    (``scripts/with-loopback``) like every rclpy process of the project; use it as a context
    manager or call :meth:`close`.

    Parameters
    ----------
    robot : str
        A key of :data:`ROBOTS`: the arm as the demo gives it to the nodes
        (``fivebfive_sim_bridge.demo.robots``).
    domain_id : int, optional
        ROS domain for the private context (default: ``ROS_DOMAIN_ID``).
    """

    def __init__(self, robot='youbot', domain_id=None):
        self._robot = demo_robot(robot)
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.bridge = None
        try:
            parameters = {'publish_clock': True, **self._robot.bridge_parameters()}
            self.bridge = SimBridgeNode(
                context=self.context,
                parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()],
            )
        except Exception:
            self.close()
            raise
        self.arm = self.bridge.settings.robot  # a SimulatedRobot

    def _spun(self, arrangement, measure, planner=True):
        """``measure(spinning, client)`` with a fresh client (and planner) spun with the bridge."""
        client = _Client(self.context, self.bridge.get_fully_qualified_name())
        nodes = [self.bridge, client.node]
        if planner:
            parameters = self._robot.planner_parameters()
            nodes.insert(
                1,
                PlannerNode(
                    context=self.context,
                    parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()],
                ),
            )
        spinning = Spinning(self.context, arrangement, nodes)
        try:
            return measure(spinning, client)
        finally:
            spinning.close()
            for node in nodes[1:]:
                node.destroy_node()

    def fast_mode_run(self, sim_duration=5.0, arrangement='single', switch_interval=None):
        """Simulated seconds per wall second of the bridge in fast mode (``real_time_factor`` 0).

        The client sends :func:`benchmark_motion` with the nodes spun in ``arrangement``. The
        factor is the motion's simulated time over the wall time between the publication of its
        first and its last state (their DDS source timestamps, taken by the writer in
        ``publish()``), so it includes stepping and publishing at 100 Hz of simulated time; how
        long the client then took to read them all is ``client_lag_s``. The bridge is back in
        real time afterwards.

        Parameters
        ----------
        sim_duration : float
            Length of the executed motion (s of simulated time), > 0.
        arrangement : str
            A key of ``fivebfive_sim_bridge.arrangements.ARRANGEMENTS``.
        switch_interval : float, optional
            ``sys.setswitchinterval`` for the run (s; restored after it): how long a thread that
            wants the GIL waits before the holder must let go (Python's default 0.005).

        Returns
        -------
        dict
            ``real_time_factor`` (float); ``observed_real_time_factor``, the same span read from
            the bridge's simulated time by the waiting thread (a lower bound: under a
            MultiThreadedExecutor that thread waits for the GIL for up to hundreds of ms between
            readings); ``states_published`` (during the motion, from the simulated times),
            ``states_received`` (of those, by the client) and ``client_lag_s`` (wall seconds from
            the motion's end in the simulation to the client's receipt of its last state).

        Raises
        ------
        RuntimeError
            When the bridge rejects the motion.
        fivebfive_planner.ros.spinning.WaitTimeout
            When the client does not connect, or the bridge does not start or finish the motion,
            within ``30 + 10 * sim_duration`` s of wall time.
        """
        motion = Samples(*benchmark_motion(sim_duration, arm=self.arm))
        timeout = 30.0 + 10 * sim_duration
        default_interval = sys.getswitchinterval()
        if switch_interval is not None:
            sys.setswitchinterval(switch_interval)
        try:
            return self._spun(
                arrangement,
                lambda spinning, client: self._fast_mode_run(spinning, client, motion, timeout),
            )
        finally:
            sys.setswitchinterval(default_interval)

    def _fast_mode_run(self, spinning, client, motion, timeout):
        bridge, stamps = self.bridge, client.stamps
        # Paced until the motion is sent, so the client does not start with a backlog of idle
        # states.
        spinning.wait_until(
            lambda: client.publisher.get_subscription_count() and stamps,
            timeout,
            what="the benchmark client to connect to the bridge",
        )
        bridge.set_parameters([Parameter('real_time_factor', value=0.0)])
        client.publisher.publish(
            to_joint_trajectory_msg((0, 0), '', bridge.sim.joint_names, motion)
        )
        # The bridge's simulated time against the wall clock, read as often as the client spins.
        progress = []

        def sample_progress():
            progress.append((time.monotonic(), bridge.sim.time))
            if client.rejections:
                raise RuntimeError(
                    f"the bridge rejected the benchmark motion: {client.rejections[0][0]}"
                )

        spinning.wait_until(
            lambda: client.reports,
            timeout,
            what="the bridge to execute the benchmark motion",
            check=sample_progress,
        )
        sample_progress()  # past the end: the report came after it
        # Idle again: real time, so the client's backlog is the motion's states.
        bridge.set_parameters([Parameter('real_time_factor', value=1.0)])
        start_sim, end_sim = seconds(client.acceptances[0][1]), seconds(client.reports[0][1])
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
        motion_published = np.array(client.published_at[: len(received_stamps)])[in_motion]
        return {
            'real_time_factor': (motion_stamps[-1] - motion_stamps[0])
            / ((motion_published[-1] - motion_published[0]) * 1e-9),
            'observed_real_time_factor': (end_sim - start_sim) / (end_wall - start_wall),
            'client_lag_s': delivered - end_wall,
            'states_published': published,
            'states_received': int(received),
        }

    def real_time_accuracy(self, wall_duration=60.0):
        """The bridge's achieved factor at ``real_time_factor`` 1.0 over ``wall_duration`` s.

        The bridge and a fresh client in one ``SingleThreadedExecutor``; simulated time elapsed
        between the first and the last state the client received, over the steady-clock time
        between their receipts.

        Returns
        -------
        dict
            ``real_time_factor`` (float, 1.0 is exact), ``wall_s`` and ``simulated_s``.
        """

        def measure(spinning, client):
            spinning.wait_until(lambda: client.stamps, 30.0, what="the first state")
            end = time.monotonic() + wall_duration
            spinning.wait_until(lambda: time.monotonic() >= end, wall_duration + 30.0)
            (wall_0, sim_0), (wall_1, sim_1) = (
                (client.taken_at[k], client.stamps[k]) for k in (0, -1)
            )
            return {
                'real_time_factor': (sim_1 - sim_0) / (wall_1 - wall_0),
                'wall_s': wall_1 - wall_0,
                'simulated_s': sim_1 - sim_0,
            }

        return self._spun('single', measure, planner=False)

    def close(self):
        """Destroy the bridge and shut the context down (idempotent)."""
        if self.bridge is not None:
            self.bridge.destroy_node()
            self.bridge = None
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
