"""Example 3: two arms in one process, each a planner and a bridge under its own namespace.

``/left`` and ``/right`` each run the planner and the simulated youBot (the test kit's
:class:`~fivebfive_sim_bridge.testing.simulated_arm.SimulatedArm` with a ``namespace``): topics
resolve in the namespace, statuses are named after each node's full name, and nothing crosses
over. Both arms move at once, from different poses::

    python examples/03_two_arms.py
"""

import os
import sys
import threading

# DDS on loopback only, in a domain of this example's own.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '43')

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from fivebfive_planner.core import YOUBOT  # noqa: E402
from fivebfive_planner.ros.dds_profile import select_dds_profile  # noqa: E402
from fivebfive_sim_bridge.testing.simulated_arm import SimulatedArm  # noqa: E402

OFFSETS = {
    'left': np.array([0.5, 0.25, -0.35, 0.3, 0.4]),
    'right': -np.array([0.5, 0.25, -0.35, 0.3, 0.4]),
}


def main():
    """Move both arms at once; print each report; return the exit status."""
    select_dds_profile()
    rclpy.init()
    context = rclpy.get_default_context()
    candle = YOUBOT.candle_positions
    arms = {
        name: SimulatedArm(
            context,
            'separate',
            bridge={'initial_positions': (candle + offset).tolist()},
            namespace=f'/{name}',
        )
        for name, offset in OFFSETS.items()
    }
    reports = {}
    try:

        def move(name):
            home = candle + OFFSETS[name]
            waypoints = np.array([home, home + 0.2 * np.sign(OFFSETS[name]), home])
            reports[name] = arms[name].execute([0.0, 1.5, 3.0], waypoints)

        threads = [threading.Thread(target=move, args=(name,)) for name in arms]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        for name, report in sorted(reports.items()):
            final = arms[name].states()[-1].position[:5]
            print(
                f"{name}: {report.outcome} in {report.duration:.3f} s, worst RMS tracking error "
                f"{report.rms_error.max():.2e} rad, at {np.round(final, 3).tolist()} rad"
            )
        return (
            0
            if all(r.outcome == 'completed' for r in reports.values()) and len(reports) == 2
            else 1
        )
    finally:
        for arm in arms.values():
            arm.close()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
