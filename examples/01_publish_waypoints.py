"""Example 1: send taught waypoints to a running planner node and print its reply.

Start the planner (``ros2 run fivebfive_planner planner_node``, or ``.venv/bin/planner_node``),
then, with the same ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``::

    python examples/01_publish_waypoints.py [--ros-args -r __ns:=/arm]

It waits for the planner's readiness heartbeat (a planner that was killed still looks subscribed to
``waypoints`` for ~20 s; its heartbeat stops at once), publishes four youBot waypoints on
``waypoints`` (keep-all, as the planner asks) and waits for the status answering them and, when
the plan was accepted, for the ``planned_trajectory``. Exit status 0 when a trajectory arrived, 1
when the request was rejected or superseded, no planner was alive, or it stopped answering.
"""

import sys

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.core import YOUBOT
from fivebfive_planner.node.conversions import seconds, to_waypoints_msg
from fivebfive_planner.ros.spinning import WaitTimeout, spin_until
from rclpy.executors import SingleThreadedExecutor

READY_TIMEOUT = 10.0  # s to wait for a live planner
REPLY_TIMEOUT = 10.0  # s to wait for the answer


def taught_waypoints():
    """Four waypoints (rad) around the middle of the youBot's ranges, 2 s apart, from rest."""
    middle = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
    offsets = np.array([0.0, 0.3, -0.2, 0.1])[:, None]
    # header.stamp left zero: "start on receipt", as in ros2_control.
    return to_waypoints_msg(YOUBOT.joint_names, [0.0, 2.0, 4.0, 6.0], middle + offsets)


def main(args=None):
    """Publish the taught waypoints and print the planner's reply; return the exit status."""
    rclpy.init(args=args)
    node = rclpy.create_node('waypoint_teacher')
    planner = node.get_namespace().rstrip('/') + '/fivebfive_planner'
    client = PlannerClient(node, planner)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        try:
            spin_until(executor, client.alive, READY_TIMEOUT, what=f"{planner}'s readiness")
        except WaitTimeout as error:
            print(f"no live planner: {error}")
            return 1
        number = client.send(taught_waypoints())

        def answered():
            if not client.alive():
                raise WaitTimeout(f"{planner} stopped: no readiness for {client.silence():.1f} s")
            status = client.status(number)
            return status is not None and (status.level != DiagnosticStatus.OK or client.plans)

        try:
            spin_until(executor, answered, REPLY_TIMEOUT, what=f"{planner}'s answer")
        except WaitTimeout as error:
            print(f"no answer: {error}")
            return 1
        status = client.status(number)
        if status.level != DiagnosticStatus.OK:
            print(f"not planned: {status.message}")
            return 1
        trajectory = client.plans[-1]
        last = trajectory.points[-1]
        print(f"planned: {status.message}")
        print(
            f"received {len(trajectory.points)} points, the last at "
            f"{seconds(last.time_from_start):.3f} s: "
            f"{[round(q, 4) for q in last.positions]} rad"
        )
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
