"""The planner node: taught waypoints in, a sampled 5-B-5 trajectory out on ``planned_trajectory``.

Wiring only: message -> numpy (:mod:`~.conversions`) -> policy (:mod:`~.policy`) -> message.
Executor callbacks only store what arrives: requests in a :class:`~.request_queue.RequestQueue`,
the follower's timeline and rules and joint states in a :class:`~.follower_view.FollowerView`.
The planning thread (:class:`~.planning_loop.PlanningLoop`) answers every request with one status
(:mod:`~.statuses`), whatever the executor; readiness goes out every ``heartbeat_period``, and at
once when the follower's rules change.
The arm is a robot model (:mod:`~.robot_arm`): from the ``robot_description`` parameter, or from
the ``robot_description`` topic while that parameter is empty.
"""

import threading
import time
import traceback
from dataclasses import replace
from functools import partial

from rclpy.exceptions import ParameterException
from rclpy.node import Node

from fivebfive_planner.node import statuses
from fivebfive_planner.node.answers import Answers
from fivebfive_planner.node.conversions import trajectory_payload, waypoints_for_settings
from fivebfive_planner.node.follower_inputs import FollowerInputs
from fivebfive_planner.node.follower_view import FollowerView
from fivebfive_planner.node.planning_loop import PlanningLoop, plan_for_follower
from fivebfive_planner.node.request_queue import RequestQueue
from fivebfive_planner.node.robot_arm import arm_from_description, reads_topic
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters
from fivebfive_planner.node.topics import (
    COMMANDED_TRAJECTORY,
    DIAGNOSTICS,
    FOLLOWER_CONTRACT,
    JOINT_STATES,
    PLANNED_TRAJECTORY,
    ROBOT_DESCRIPTION,
    WAYPOINTS,
)
from fivebfive_planner.ros.newest_message import NewestMessage
from fivebfive_planner.ros.node_main import spin_node
from fivebfive_planner.ros.parameters import NodeParameters

WORKER_JOIN_TIMEOUT = 10.0  # s


class PlannerNode(Node):
    """Plans a 5-B-5 (or baseline) joint trajectory for every ``JointTrajectory`` on ``waypoints``.

    Topics: :data:`fivebfive_planner.node.topics.PLANNER_TOPICS` (relative names, so
    namespaces and remapping apply, except ``/diagnostics``). Parameters:
    :data:`fivebfive_planner.node.settings.PLANNER_PARAMETERS`. Both tables are in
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
        settings = self.settings
        # Later parameter changes are checked for the arm in force, without reading a URDF again.
        self._declared_parameters.reload(partial(settings_from_parameters, arm=settings.arm))
        self._robot = statuses.RobotState(settings.arm)
        self._reported_ignored = set()
        self._queue = RequestQueue()
        # Taken when a plan needs it: a 1 kHz driver costs an idle planner nothing.
        self._joint_states = NewestMessage(self, JOINT_STATES)
        self._follower = FollowerView(
            self._queue,
            self._now,
            self.get_logger().warning,
            commanding=lambda: self._timeline_subscription.get_publisher_count() > 0,
            contracting=lambda: self._contract_subscription.get_publisher_count() > 0,
            measured=self._joint_states.take,
        )
        self._follower_inputs = FollowerInputs(
            self._follower,
            lambda: None if self.settings.arm is None else self.settings.joint_names,
            self.get_logger(),
            self._uses_sim_time,
            on_rules=self._publish_readiness,
        )
        self.last_publish_latency = None  # s, from a request's receipt to publish() return
        self._trajectory_publisher = PLANNED_TRAJECTORY.create(self)
        self._answers = Answers(
            self.get_fully_qualified_name(),
            DIAGNOSTICS.create(self),
            self.get_clock(),
            self.get_logger(),
        )
        waypoints = WAYPOINTS.create(self, self._on_waypoints)
        self._timeline_subscription = COMMANDED_TRAJECTORY.create(
            self, self._follower_inputs.on_timeline
        )
        self._contract_subscription = FOLLOWER_CONTRACT.create(
            self, self._follower_inputs.on_contract
        )
        if reads_topic(self._declared_parameters.values()):
            robot = ROBOT_DESCRIPTION.create(self, self._on_robot_description)
            self._robot = replace(self._robot, topic=robot.topic_name)
        self.create_timer(settings.heartbeat_period, self._publish_readiness)
        self._planning = PlanningLoop(
            self._queue,
            settings=lambda: self.settings,
            validate=self._validated,
            plan=self._planned,
            publish=self._publish_plan,
            reject=self._answers.rejected,
            supersede=self._answers.superseded,
            before_planning=self._follower.await_last_plan,
        )
        self._worker = threading.Thread(
            target=self._run_planning, name=f"{self.get_name()} planning", daemon=True
        )
        self._worker.start()
        arm = self._robot.no_arm_reason() if settings.arm is None else settings.arm.describe()
        self.get_logger().info(
            f"ready: method {settings.method}, {waypoints.topic_name} -> "
            f"{self._trajectory_publisher.topic_name}; robot {arm}"
        )

    @property
    def settings(self):
        """PlannerSettings: the parameters the next request is planned with."""
        return self._declared_parameters.settings

    def destroy_node(self):
        """Stop the planning thread (after the request in hand), then the node."""
        self._queue.close()
        if self._worker is not threading.current_thread():
            self._worker.join(WORKER_JOIN_TIMEOUT)
        self._joint_states.destroy()
        return super().destroy_node()

    # -- executor callbacks: store and return ----------------------------------------------------
    def _on_waypoints(self, msg, info):
        self._queue.put(
            msg, self._now(), time.perf_counter(), info.get('publication_sequence_number')
        )

    def _on_robot_description(self, msg):
        source = self._robot.topic
        try:
            arm = arm_from_description(msg.data, self._declared_parameters.values(), source)
            self._declared_parameters.reload(partial(settings_from_parameters, arm=arm))
        except (ValueError, ParameterException) as error:
            refused = ' '.join(str(error).split())
            self._robot = replace(self._robot, refused=refused)
            kept = 'no arm' if self._robot.arm is None else self._robot.arm.describe()
            self.get_logger().error(f"refused robot_description: {refused}; keeping {kept}")
        else:
            self._robot = statuses.RobotState(arm, source)
            self.get_logger().info(f"planning for {arm.describe()}")
            self._follower_inputs.reread()
        self._publish_readiness()

    def _publish_readiness(self):
        settings = self.settings
        status = statuses.readiness_status(
            self._worker.is_alive(),
            self._queue,
            self._answers.counts,
            *self._follower.readiness_inputs(settings),
            settings.heartbeat_period,
            self._robot,
            self._follower.time_base_conflict(self._uses_sim_time()),
        )
        self._answers.readiness(*status)

    # -- the planning thread ---------------------------------------------------------------------
    def _run_planning(self):
        try:
            self._planning.run()
        except Exception:  # noqa: BLE001 - reported, and the readiness status says so
            if self._queue.closed or not self.context.ok():
                return  # the node is going away: publishing had to fail
            self.get_logger().error(f"the planning thread stopped:\n{traceback.format_exc()}")

    def _validated(self, msg, settings):
        if settings.arm is None:
            raise ValueError(self._robot.no_arm_reason())
        request = waypoints_for_settings(msg, settings)
        note = statuses.ignored_fields_note(request, settings.method, self._reported_ignored)
        if note is not None:
            self.get_logger().info(note)
        return request

    def _planned(self, request, settings):
        """The plan, and the source of the acceptance rules that passed it (for its status)."""
        return plan_for_follower(
            request, settings, self._follower, self._now, self._uses_sim_time()
        )

    def _publish_plan(self, item, request, settings, planned_and_source, planning_seconds):
        planned, rules_source = planned_and_source
        payload = self._trajectory_payload(planned, request, settings)
        # Before publishing: the follower's answer may come back before publish() returns.
        self._follower.expect(planned, request.stamp)
        self._trajectory_publisher.publish(payload)
        self.last_publish_latency = time.perf_counter() - item.perf
        timings = {
            'planning_time': planning_seconds,
            'receipt_to_publish': self.last_publish_latency,
        }
        self._answers.planned(
            item, *statuses.planned_status(item, planned, request, settings, timings, rules_source)
        )

    @staticmethod
    def _trajectory_payload(planned, request, settings):
        # The benchmark's naive baseline overrides this step.
        return trajectory_payload(planned, request.frame_id, settings)

    def _now(self):
        return self.get_clock().now().nanoseconds

    def _uses_sim_time(self):
        return bool(self.get_parameter('use_sim_time').value)


def main(args=None):
    """Entry point of the ``planner_node`` console script.

    Run it with ``ros2 run fivebfive_planner planner_node``.
    """
    return spin_node(PlannerNode, 'fivebfive_planner', args)


if __name__ == '__main__':
    raise SystemExit(main())
