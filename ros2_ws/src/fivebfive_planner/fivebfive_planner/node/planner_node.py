"""The planner node: taught waypoints in, a sampled 5-B-5 trajectory out on ``planned_trajectory``.

A thin adapter: message -> numpy (:mod:`~fivebfive_planner.node.conversions`) -> the request policy
(:mod:`~fivebfive_planner.node.policy`, which calls the core) -> CDR bytes or message.

Executor callbacks only store what arrives: a request (numbered, in a
:class:`~.request_queue.RequestQueue`), the follower's command timeline, a joint
state. One planning thread owned by the node answers the requests: it takes everything that
arrived while it was busy, rejects the invalid ones, answers all valid ones but the newest as
superseded and plans that one. So no request waits in DDS (where a queue overflows silently), and
the node behaves the same under any executor arrangement. Every request gets exactly one status on
``/diagnostics``; a rejected request publishes no trajectory and the node keeps serving. A timer
publishes the node's readiness every ``heartbeat_period``, so clients can tell a live planner from
a dead one.
"""

import threading
import time
import traceback

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from fivebfive_planner.core import PlanningError
from fivebfive_planner.node.conversions import (
    command_timeline_from_msg,
    diagnostic_array,
    joint_state_from_msg,
    to_joint_trajectory_cdr,
    to_joint_trajectory_msg,
    waypoints_for_settings,
)
from fivebfive_planner.node.policy import (
    NANOSECONDS,
    ArmState,
    newest_valid,
    plan_request,
    planned_summary,
)
from fivebfive_planner.node.request_queue import RequestQueue
from fivebfive_planner.node.settings import PLANNER_PARAMETERS, settings_from_parameters
from fivebfive_planner.node.topics import (
    COMMANDED_TRAJECTORY,
    DIAGNOSTICS,
    JOINT_STATES,
    PLANNED_TRAJECTORY,
    WAYPOINTS,
)
from fivebfive_planner.ros.node_main import spin_node
from fivebfive_planner.ros.parameters import NodeParameters

# A plan with a stamp must be published at least this long before it starts, for delivery and
# the follower's checks (in a loaded process the follower's callback may wait that long for its
# executor); otherwise it is made again with a longer lead (at most this often).
DELIVERY_MARGIN = 0.1  # s
PLANNING_ATTEMPTS = 3
# How long the next plan waits for the follower's commanded_trajectory to show the last plan
# (planning from an older timeline would start from a state the arm will not be in).
CONFIRMATION_TIMEOUT = 1.0  # s
# How often the planning thread looks at the node's clock while the last plan waits to start (s).
START_POLL_PERIOD = 0.005
# A plan shows in the timeline when the timeline ends where it ends, to this tolerance (rad).
CONFIRMATION_TOLERANCE = 1e-9
WORKER_JOIN_TIMEOUT = 10.0  # s
# Requests that follow one another within BURST_GAP are one burst: the planning thread waits for
# the gap (at most BURST_WAIT) before it takes the queue, so a burst is answered together (its
# newest planned) rather than in as many pieces as the executor could take while a plan was made.
# A request after a quiet spell is planned at once; when the next one follows it within BURST_GAP,
# it was a burst's first: it is superseded and the burst is taken whole as above.
BURST_GAP = 0.002  # s
BURST_WAIT = 0.05  # s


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
        self._status_name = f"{self.get_fully_qualified_name()}: trajectory planning"
        self._readiness_name = f"{self.get_fully_qualified_name()}: readiness"
        self._reported_ignored = set()
        self._queue = RequestQueue()
        self._timeline = None  # CommandTimeline, the follower's newest
        self._measured = None  # (serialized JointState, receipt ns) of the newest joint_states
        # (publication ns, final positions) of the last plan until the follower's timeline shows it
        self._unconfirmed = None
        self._waiting_start = None  # ns at which the last stamped plan starts at the follower
        self._answers = {'planned': 0, 'superseded': 0, 'rejected': 0}
        self.last_publish_latency = None  # s, from a request's receipt to publish() return
        self._trajectory_publisher = PLANNED_TRAJECTORY.create(self)
        self._diagnostics_publisher = DIAGNOSTICS.create(self)
        waypoints = WAYPOINTS.create(self, self._on_waypoints)
        self._timeline_subscription = COMMANDED_TRAJECTORY.create(
            self, self._on_commanded_trajectory
        )
        # Kept serialized: read only when a plan needs it (the fallback), not 100 times a second.
        JOINT_STATES.create(self, self._on_joint_state, raw=True)
        self.create_timer(settings.heartbeat_period, self._publish_readiness)
        self._worker = threading.Thread(
            target=self._answer_requests, name=f"{self.get_name()} planning", daemon=True
        )
        self._worker.start()
        self.get_logger().info(
            f"ready: method {settings.method}, joints {list(settings.joint_names)}, "
            f"{waypoints.topic_name} -> {self._trajectory_publisher.topic_name}"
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
        return super().destroy_node()

    # -- executor callbacks: store and return ----------------------------------------------------
    def _on_waypoints(self, msg, info):
        self._queue.put(
            msg, self._now(), time.perf_counter(), info.get('publication_sequence_number')
        )

    def _on_commanded_trajectory(self, msg):
        try:
            timeline = command_timeline_from_msg(msg, self.settings.joint_names)
        except ValueError as error:
            self.get_logger().warning(
                f"ignoring commanded_trajectory: {error}", throttle_duration_sec=5.0
            )
            return
        self._timeline = timeline
        unconfirmed = self._unconfirmed
        if unconfirmed is not None and _shows(timeline, *unconfirmed):
            self._unconfirmed = None
        self._queue.notify()

    def _on_joint_state(self, serialized):
        self._measured = (serialized, self._now())

    def _publish_readiness(self):
        alive = self._worker.is_alive()
        waiting = len(self._queue)
        source = self._arm_state(self.settings, self._now()).source
        values = {
            'heartbeat_period_s': self.settings.heartbeat_period,
            'waiting': waiting,
            'received': self._queue.received,
            **self._answers,
            'start_state_source': source,
        }
        if alive:
            level = DiagnosticStatus.OK
            message = f"ready: {waiting} requests waiting, start state from {source}"
        else:
            level, message = DiagnosticStatus.ERROR, "the planning thread has stopped"
        self._diagnostics_publisher.publish(
            diagnostic_array(self._stamp(), self._readiness_name, level, message, values)
        )

    # -- the planning thread ---------------------------------------------------------------------
    def _answer_requests(self):
        try:
            while self._queue.wait_for_requests():
                batch = self._queue.take_all()
                alone = batch[0].gap > BURST_GAP and len(batch) == 1
                if not alone:
                    self._queue.settle(BURST_GAP, BURST_WAIT)
                    batch += self._queue.take_all()
                self._await_follower()
                self._answer(batch, alone)
        except Exception:  # noqa: BLE001 - reported, and the readiness status says so
            if self._queue.closed or not self.context.ok():
                return  # the node is going away: publishing had to fail
            self.get_logger().error(f"the planning thread stopped:\n{traceback.format_exc()}")

    def _await_follower(self):
        """Before planning from the follower's timeline: it shows the last plan, which has begun.

        Both waits are bounded. Until the timeline shows the last plan, a plan from it would start
        from a state the arm will not be in. Until the last plan has begun, it waits at the
        follower, and a follower replaces a waiting trajectory with a newer one whatever their
        start times (the bridge does): a takeover of it must wait for it to run.
        """
        if self._unconfirmed is not None:
            self._queue.wait(lambda: self._unconfirmed is None, CONFIRMATION_TIMEOUT)
            if self._unconfirmed is not None:
                self._unconfirmed = None
                self.get_logger().warning(
                    f"commanded_trajectory did not show the last plan within "
                    f"{CONFIRMATION_TIMEOUT} s (did the follower refuse it?): planning from its "
                    "newest timeline"
                )
        start, self._waiting_start = self._waiting_start, None
        if start is None:
            return
        # The node's clock may be simulated time: look at it, and bound the wait in wall time.
        deadline = time.monotonic() + (start - self._now()) / NANOSECONDS + CONFIRMATION_TIMEOUT
        while self._now() < start and time.monotonic() < deadline:
            if not self._queue.wait(lambda: False, START_POLL_PERIOD):
                return

    def _answer(self, batch, alone):
        """One status for every request of ``batch``: plan the newest valid one.

        ``alone``: the batch is one request after a quiet spell, planned without waiting for a
        burst. A request following it within ``BURST_GAP`` shows it was a burst's first: it is then
        superseded by the burst's newest valid request, planned once the burst has settled.
        """
        settings = self.settings
        outcomes, chosen = self._triaged(batch, settings)
        self._answer_others(batch, outcomes, chosen)
        while chosen is not None:
            item, request = batch[chosen], outcomes[chosen]
            entry = time.perf_counter()
            try:
                planned = self._planned(request, settings)
            except Exception as error:  # noqa: BLE001 - every request gets its status
                self._reject(item, error)
                return
            if alone and self._queue.followed_within(item.perf, BURST_GAP):
                alone = False
                self._queue.settle(BURST_GAP, BURST_WAIT)
                burst = self._queue.take_all()
                burst_outcomes, newest = self._triaged(burst, settings)
                if newest is not None:
                    self._supersede(item, burst[newest])
                self._answer_others(burst, burst_outcomes, newest)
                if newest is not None:
                    batch, outcomes, chosen = burst, burst_outcomes, newest
                    continue
            self._publish_plan(item, request, settings, planned, time.perf_counter() - entry)
            return

    def _triaged(self, batch, settings):
        """The requests of ``batch`` validated (or their errors), and the newest valid index."""
        outcomes = [self._validated(item.msg, settings) for item in batch]
        return outcomes, newest_valid(outcomes)

    def _answer_others(self, batch, outcomes, chosen):
        """Reject the invalid requests of ``batch``, supersede the valid ones but ``chosen``."""
        for k, (item, outcome) in enumerate(zip(batch, outcomes)):
            if isinstance(outcome, Exception):
                self._reject(item, outcome)
            elif k != chosen:
                self._supersede(item, batch[chosen])

    def _validated(self, msg, settings):
        """The request as arrays, or the exception that rejects it."""
        try:
            request = waypoints_for_settings(msg, settings)
        except Exception as error:  # noqa: BLE001 - every request gets its status
            return error
        self._report_ignored_fields(request, settings)
        return request

    def _publish_plan(self, item, request, settings, planned, planning_seconds):
        payload = self._trajectory_payload(planned, request, settings)
        if self._timeline_subscription.get_publisher_count():
            # Before publishing: the follower's answer may come back before publish() returns.
            self._unconfirmed = (self._now(), planned.samples.positions[-1])
            # Only this node's own takeovers are waited for (a client's stamp may be far ahead).
            if planned.start_time is not None and planned.start_time != _nanoseconds(
                request.stamp
            ):
                self._waiting_start = planned.start_time
        self._trajectory_publisher.publish(payload)
        self.last_publish_latency = time.perf_counter() - item.perf
        timings = {
            'planning_time': planning_seconds,
            'receipt_to_publish': self.last_publish_latency,
        }
        message, values = planned_summary(planned, request, settings, timings)
        if planned.start_time is not None:
            values['start_delay_s'] = f"{(planned.start_time - item.received) / NANOSECONDS:.6g}"
        self._answers['planned'] += 1
        self.get_logger().info(f"planned request {item.sequence}: {message}")
        self._publish_status(DiagnosticStatus.OK, message, {**_identity(item), **values})

    def _planned(self, request, settings):
        """The plan, made again with a longer lead while it would reach the follower too late."""
        lead = settings.takeover_lead
        for _ in range(PLANNING_ATTEMPTS):
            now = self._now()
            planned = plan_request(request, settings, self._arm_state(settings, now), now, lead)
            ready = self._now()
            if planned.start_time is None or ready <= planned.start_time - DELIVERY_MARGIN * 1e9:
                return planned
            lead = settings.takeover_lead + 2 * (ready - now) / NANOSECONDS
        raise PlanningError(
            f"planning took {(ready - now) / NANOSECONDS:.3f} s, too long to publish the plan "
            f"{DELIVERY_MARGIN} s before its start even with a lead of {lead:.3f} s"
        )

    def _arm_state(self, settings, now):
        """The follower's command while a follower publishes it, else a recent joint state."""
        timeline = self._timeline if self._timeline_subscription.get_publisher_count() else None
        measured = None
        if timeline is None and self._measured is not None and settings.joint_state_timeout > 0:
            serialized, received = self._measured
            if (now - received) / NANOSECONDS <= settings.joint_state_timeout:
                try:
                    measured = joint_state_from_msg(
                        deserialize_message(serialized, JointState), settings.joint_names
                    )
                except ValueError as error:
                    self.get_logger().warning(
                        f"ignoring joint_states: {error}", throttle_duration_sec=5.0
                    )
        return ArmState(timeline, measured)

    @staticmethod
    def _trajectory_payload(planned, request, settings):
        """The planned trajectory as ``publish()`` takes it: CDR bytes or a message object."""
        convert = (
            to_joint_trajectory_cdr if settings.publish_mode == 'cdr' else to_joint_trajectory_msg
        )
        return convert(planned.stamp, request.frame_id, settings.joint_names, planned.samples)

    # -- reporting -------------------------------------------------------------------------------
    def _report_ignored_fields(self, request, settings):
        new = [field for field in request.ignored_fields if field not in self._reported_ignored]
        if new:
            self._reported_ignored.update(new)
            self.get_logger().info(
                f"waypoint {', '.join(new)} given: method {settings.method} plans "
                "through positions and times only and does not use them (logged once)"
            )

    def _reject(self, item, error):
        if isinstance(error, (ValueError, PlanningError)):
            reason = str(error)
        else:
            self.get_logger().error(
                "internal error while planning:\n"
                + ''.join(traceback.format_exception(type(error), error, error.__traceback__))
            )
            reason = f"internal error while planning: {type(error).__name__}: {error}"
        self._answers['rejected'] += 1
        self.get_logger().error(f"rejected request {item.sequence}: {reason}")
        self._publish_status(DiagnosticStatus.ERROR, reason, _identity(item))

    def _supersede(self, item, newer):
        later = (newer.received - item.received) / NANOSECONDS
        self._answers['superseded'] += 1
        self._publish_status(
            DiagnosticStatus.WARN,
            f"superseded by request {newer.sequence} (received {later * 1e3:.1f} ms later) before "
            "it was planned: of the requests that arrive while a plan is made, only the newest "
            "is planned",
            {**_identity(item), 'superseded_by': newer.sequence},
        )

    def _publish_status(self, level, message, values):
        self._diagnostics_publisher.publish(
            diagnostic_array(self._stamp(), self._status_name, level, message, values)
        )

    def _now(self):
        return self.get_clock().now().nanoseconds

    def _stamp(self):
        return self.get_clock().now().to_msg()


def _identity(item):
    """The status values that say which request it answers.

    ``request``: the node's receipt number; ``publication_sequence_number``: the sender's own
    count of its publications on its writer (1, 2, ...; empty when the RMW does not tell), by
    which a client matches statuses to what it sent.
    """
    number = '' if item.publication is None else item.publication
    return {'request': item.sequence, 'publication_sequence_number': number}


def _nanoseconds(stamp):
    return stamp[0] * NANOSECONDS + stamp[1]


def _shows(timeline, published, final_positions):
    """Whether ``timeline`` came after a plan published at ``published`` (ns) and ends with it."""
    after = timeline.seconds_after_stamp(divmod(published, NANOSECONDS)) <= 0
    ends = timeline.trajectory(timeline.trajectory.end_time)
    return after and bool(abs(ends - final_positions).max() <= CONFIRMATION_TOLERANCE)


def main(args=None):
    """Entry point of the ``planner_node`` console script.

    Run it with ``ros2 run fivebfive_planner planner_node``.
    """
    return spin_node(PlannerNode, 'fivebfive_planner', args)


if __name__ == '__main__':
    raise SystemExit(main())
