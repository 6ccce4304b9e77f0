"""Example 2: a new request while the arm moves: the planner takes over from the commanded state.

Runs the planner and the simulated youBot in this process (the test kit's
:class:`~fivebfive_sim_bridge.testing.simulated_arm.SimulatedArm`, in real time), starts a 4 s
motion, and half-way out sends new waypoints whose first time is > 0: the planner starts the new
plan from the state the bridge commands when it takes over, and the bridge switches without a jump.
The first motion is reported preempted, the second completed::

    python examples/02_replan_while_moving.py
"""

import os
import sys

# DDS on loopback only, in a domain of this example's own.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '42')

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from fivebfive_planner.core import YOUBOT  # noqa: E402
from fivebfive_planner.ros.dds_profile import select_dds_profile  # noqa: E402
from fivebfive_sim_bridge.testing.simulated_arm import SimulatedArm  # noqa: E402


def main():
    """Move, replan half-way, print both reports; return the exit status."""
    select_dds_profile()
    rclpy.init()
    # In real time: the takeover 1 s ahead is then 1 s of wall time for planning and delivery (in
    # fast mode the motion could end before the new plan arrives).
    arm = SimulatedArm(rclpy.get_default_context(), bridge={'real_time_factor': 1.0})
    try:
        candle = YOUBOT.candle_positions
        away = candle + np.array([0.8, 0.3, -0.3, 0.2, 0.5])
        arm.plan([0.0, 2.0, 4.0], np.array([candle, away, candle]))
        # Half-way out: joint 1 has moved more than half its way to `away`.
        arm.wait_until(
            lambda: arm.states()[-1].position[0] > candle[0] + 0.4, 30.0, 'the arm half-way out'
        )
        # The first waypoint 1 s from now: the planner prepends the commanded state at takeover.
        second = arm.execute([1.0, 3.0], np.array([away, candle]))
        first_report = arm.reports()[0]
        print(f"first motion: {first_report.outcome} after {first_report.duration:.3f} s")
        print(
            f"second motion: {second.outcome} in {second.duration:.3f} s, worst RMS tracking "
            f"error {second.rms_error.max():.2e} rad"
        )
        return 0 if second.outcome == 'completed' else 1
    finally:
        arm.close()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
