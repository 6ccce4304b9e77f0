"""Example: send taught waypoints to the planner node and print its reply.

Start the planner (``ros2 run fivebfive_planner planner_node``, or ``.venv/bin/planner_node``),
then::

    python -m fivebfive_planner.publish_waypoints_example [--ros-args -r __ns:=/arm]

It publishes four youBot waypoints on ``waypoints``, waits for the planner's status on
``/diagnostics`` and, when the plan was accepted, for the ``planned_trajectory``; exit status 0
when a trajectory arrived, 1 when the request was rejected or nothing came back within 10 s.
"""

import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.qos import QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

from fivebfive_planner.conversions import seconds, to_waypoints_msg
from fivebfive_planner.core.kinematics import YOUBOT

REPLY_TIMEOUT = 10.0  # s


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
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # as the planner's topics
    replies = {'status': None, 'trajectory': None}

    def on_status(msg):
        for status in msg.status:
            if status.name.endswith(': trajectory planning'):
                replies['status'] = status

    def on_trajectory(msg):
        replies['trajectory'] = msg

    publisher = node.create_publisher(JointTrajectory, 'waypoints', qos)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_status, qos)
    node.create_subscription(JointTrajectory, 'planned_trajectory', on_trajectory, qos)
    try:
        deadline = time.monotonic() + REPLY_TIMEOUT
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        publisher.publish(taught_waypoints())

        def answered():
            status = replies['status']
            return status is not None and (
                status.level != DiagnosticStatus.OK or replies['trajectory']
            )

        while not answered() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        status, trajectory = replies['status'], replies['trajectory']
        if status is None:
            print(f"no reply from a planner on {publisher.topic_name} within {REPLY_TIMEOUT} s")
            return 1
        if trajectory is None:
            print(f"rejected: {status.message}")
            return 1
        last = trajectory.points[-1]
        print(f"planned: {status.message}")
        print(
            f"received {len(trajectory.points)} points, the last at "
            f"{seconds(last.time_from_start):.3f} s: "
            f"{[round(q, 4) for q in last.positions]} rad"
        )
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
