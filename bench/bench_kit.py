"""How far the test kit's own client falls behind the bridge in fast mode, per arrangement.

A user's keep-all ``joint_states`` client that shares a ``MultiThreadedExecutor`` with the bridge
ends far behind a fast-mode motion (table 6, "client lag"). The kit's client runs on an executor
of its own: :func:`kit_client_lag` measures the wall time from the motion's end in the simulation
to the kit's receipt of its last state, with :class:`SimulatedArm` as a test uses it.
"""

import time

import numpy as np
import rclpy
from fivebfive_planner.core import YOUBOT
from fivebfive_sim_bridge.testing.simulated_arm import SimulatedArm
from rclpy.context import Context

# The kit's promise: its client stays within this of the bridge in every arrangement.
LAG_GOAL = 1.0  # s


def kit_client_lag(arrangement, sim_duration=10.0, domain_id=None):
    """Wall seconds the kit's ``joint_states`` trail a fast-mode motion's end.

    Parameters
    ----------
    arrangement : str
        A key of ``fivebfive_sim_bridge.testing.ARRANGEMENTS``.
    sim_duration : float
        Length of the motion (s of simulated time).
    domain_id : int, optional
        ROS domain of the private context (default: ``ROS_DOMAIN_ID``).

    Returns
    -------
    dict
        ``lag_s`` (wall s from the motion's end in the simulation to the kit's receipt of its
        last state) and ``states`` (how many the kit received during the run).
    """
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        arm = SimulatedArm(context, arrangement)
        try:
            candle = YOUBOT.candle_positions
            away = candle + np.array([0.6, 0.3, -0.3, 0.2, 0.5])
            times = np.linspace(0.0, sim_duration, 5)
            positions = np.array([candle, away, candle, away, candle])
            reports = len(arm.reports())
            arm.plan(times, positions)
            progress = []

            def reported():
                progress.append((time.monotonic(), arm.bridge.sim.time))
                return len(arm.reports()) > reports

            arm.wait_until(reported, 30.0 + 10 * sim_duration, 'the motion\'s report')
            end_sim = arm.reports()[reports].end_time
            walls, sims = np.array(progress).T
            # When the simulation got there: the first reading at or past the end.
            end_wall = walls[min(np.searchsorted(sims, end_sim - 1e-9), len(walls) - 1)]
            arm.wait_until(
                lambda: arm.state_time() >= end_sim - 1e-9,
                30.0 + 10 * sim_duration,
                "the kit's states up to the motion's end",
            )
            lag = time.monotonic() - end_wall
            return {'lag_s': lag, 'states': len(arm.states())}
        finally:
            arm.close()
    finally:
        rclpy.try_shutdown(context=context)
