"""The planner node: taught waypoints in, a sampled 5-B-5 trajectory out on ``planned_trajectory``.

A thin adapter: message -> numpy (:mod:`~fivebfive_planner.conversions`) -> the request policy
(:mod:`~fivebfive_planner.planning`, which calls the core) -> CDR bytes or message. Every request
gets one status on ``/diagnostics``; a rejected request publishes no trajectory and the node keeps
serving.
"""

import time
import traceback

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node

from .conversions import (
    diagnostic_array,
    joint_positions_from_msg,
    to_joint_trajectory_cdr,
    to_joint_trajectory_msg,
    waypoints_from_msg,
)
from .core import PlanningError
from .node_main import spin_node
from .parameters import NodeParameters
from .planner_settings import PLANNER_PARAMETERS, settings_from_parameters
from .planner_topics import DIAGNOSTICS, JOINT_STATES, PLANNED_TRAJECTORY, WAYPOINTS
from .planning import plan_request, planned_summary


class PlannerNode(Node):
    """Plans a 5-B-5 (or baseline) joint trajectory for every ``JointTrajectory`` on ``waypoints``.

    Topics: :data:`fivebfive_planner.planner_topics.PLANNER_TOPICS` (relative names, so
    namespaces and remapping apply, except ``/diagnostics``). Parameters:
    :data:`fivebfive_planner.planner_settings.PLANNER_PARAMETERS`. Both tables are in
    docs/planner.md.

    Parameters
    ----------
    node_name : str
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ``parameter_overrides``,
        ...).

    Raises
    ------
    rclpy.exceptions.ParameterException
        When a parameter override is invalid.
    """

    def __init__(self, node_name='fivebfive_planner', **kwargs):
        super().__init__(node_name, **kwargs)
        self._declared_parameters = NodeParameters(
            self, PLANNER_PARAMETERS, settings_from_parameters
        )
        self._joint_state = None  # (positions shape (dof,), receipt Time)
        self._reported_ignored = set()
        self._trajectory_publisher = PLANNED_TRAJECTORY.create(self)
        self._diagnostics_publisher = DIAGNOSTICS.create(self)
        waypoints = WAYPOINTS.create(self, self._on_waypoints)
        JOINT_STATES.create(self, self._on_joint_state)
        self.last_publish_latency = None  # s, from waypoint callback entry to publish() return
        settings = self.settings
        self.get_logger().info(
            f"ready: method {settings.method}, joints {list(settings.joint_names)}, "
            f"{waypoints.topic_name} -> {self._trajectory_publisher.topic_name}"
        )

    @property
    def settings(self):
        """PlannerSettings: the parameters the next request is planned with."""
        return self._declared_parameters.settings

    # -- callbacks -------------------------------------------------------------------------------
    def _on_joint_state(self, msg):
        try:
            positions = joint_positions_from_msg(msg, self.settings.joint_names)
        except ValueError as error:
            self.get_logger().warning(f"ignoring joint_states: {error}", throttle_duration_sec=5.0)
            return
        self._joint_state = (positions, self.get_clock().now())

    def _on_waypoints(self, msg):
        entry = time.perf_counter()
        settings = self.settings
        try:
            request = waypoints_from_msg(
                msg,
                settings.joint_names,
                settings.position_lower,
                settings.position_upper,
                settings.max_waypoints,
            )
            self._report_ignored_fields(request, settings)
            plan = plan_request(
                request,
                settings,
                self._recent_joint_positions(settings),
                self.get_clock().now().nanoseconds * 1e-9,
            )
            planning_seconds = time.perf_counter() - entry
        except (ValueError, PlanningError) as error:
            self._reject(str(error))
            return
        except Exception as error:  # noqa: BLE001 - a bug must not take the node down with it
            self.get_logger().error(f"internal error while planning:\n{traceback.format_exc()}")
            self._reject(f"internal error while planning: {type(error).__name__}: {error}")
            return
        convert = (
            to_joint_trajectory_cdr if settings.publish_mode == 'cdr' else to_joint_trajectory_msg
        )
        self._trajectory_publisher.publish(
            convert(request.stamp, request.frame_id, settings.joint_names, plan.samples)
        )
        self.last_publish_latency = time.perf_counter() - entry
        message, values = planned_summary(
            plan,
            request,
            settings,
            {'planning_time': planning_seconds, 'callback_to_publish': self.last_publish_latency},
        )
        self.get_logger().info(f"planned {message}")
        self._publish_status(DiagnosticStatus.OK, message, values)

    def _recent_joint_positions(self, settings):
        if self._joint_state is None or settings.joint_state_timeout == 0:
            return None
        positions, received = self._joint_state
        age = (self.get_clock().now() - received).nanoseconds * 1e-9
        return positions if age <= settings.joint_state_timeout else None

    # -- reporting -------------------------------------------------------------------------------
    def _report_ignored_fields(self, request, settings):
        new = [field for field in request.ignored_fields if field not in self._reported_ignored]
        if new:
            self._reported_ignored.update(new)
            self.get_logger().info(
                f"waypoint {', '.join(new)} given: method {settings.method} plans "
                "through positions and times only and does not use them (logged once)"
            )

    def _reject(self, reason):
        self.get_logger().error(f"rejected waypoints: {reason}")
        self._publish_status(DiagnosticStatus.ERROR, reason, {})

    def _publish_status(self, level, message, values):
        name = f"{self.get_fully_qualified_name()}: trajectory planning"
        self._diagnostics_publisher.publish(
            diagnostic_array(self.get_clock().now().to_msg(), name, level, message, values)
        )


def main(args=None):
    """Entry point of the ``planner_node`` console script.

    Run it with ``ros2 run fivebfive_planner planner_node``.
    """
    return spin_node(PlannerNode, 'fivebfive_planner', args)


if __name__ == '__main__':
    raise SystemExit(main())
