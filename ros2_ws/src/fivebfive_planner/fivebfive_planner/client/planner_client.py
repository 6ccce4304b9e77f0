"""A client's side of the planner node: the right QoS, statuses matched to requests, liveness.

:class:`PlannerClient` puts on a client's node what docs/planner.md asks of a client: requests
published keep-all, statuses and plans received keep-all (no burst loses one), each status matched
to the request it answers (by the sender's ``publication_sequence_number``), and the planner's
readiness heartbeat, from which :meth:`PlannerClient.alive` tells a live planner from a dead one
within :data:`LIVENESS_PERIODS` heartbeat periods. (``get_subscription_count()`` cannot: a killed
planner's reader stays matched until its DDS participant lease runs out, ~20 s with Fast DDS.)
The client never spins: drive its node with an executor (:func:`~fivebfive_planner.ros.spinning.
spin_until`).
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from trajectory_msgs.msg import JointTrajectory

from fivebfive_planner.ros.qos import LOSSLESS_QOS, REQUEST_QOS, STATUS_QOS

PLANNING_TASK = 'trajectory planning'
READINESS_TASK = 'readiness'
# A planner is taken for gone when no readiness status came for this many of its periods.
LIVENESS_PERIODS = 2.5


class PlannerClient:
    """Requests to one planner node, its answers, and whether it is alive.

    Assumes it is the planner's only client on its ``waypoints`` writer: statuses are matched by
    the writer's publication sequence number.

    Parameters
    ----------
    node : rclpy.node.Node
        The client's node; the publisher and subscriptions are made on it.
    planner : str
        The planner node's fully qualified name (its statuses are named after it).
    waypoints, planned_trajectory : str
        Topic names (relative ones resolve in ``node``'s namespace).
    clock : callable
        Seconds for the liveness rule; default ``time.monotonic``.
    raw_plans : bool
        Keep the plans as serialized bytes (no deserialization: fast for long plans).
    """

    def __init__(
        self,
        node,
        planner='/fivebfive_planner',
        waypoints='waypoints',
        planned_trajectory='planned_trajectory',
        clock=time.monotonic,
        raw_plans=False,
    ):
        self.planner = planner
        self.statuses = {}  # publication number -> the DiagnosticStatus answering it
        self.plans = []  # JointTrajectory messages (or their bytes) as received
        self.readiness = None  # the newest readiness DiagnosticStatus
        self.extra_statuses = []  # a second status for a request: must stay empty
        self.sent = 0
        self._clock = clock
        self._heard = None
        self.publisher = node.create_publisher(JointTrajectory, waypoints, REQUEST_QOS)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, STATUS_QOS)
        node.create_subscription(
            JointTrajectory, planned_trajectory, self.plans.append, LOSSLESS_QOS, raw=raw_plans
        )

    def send(self, msg):
        """Publish one request; returns its publication number (the key of :attr:`statuses`)."""
        self.publisher.publish(msg)
        self.sent += 1
        return self.sent

    def status(self, number):
        """The status answering request ``number``, or None while there is none."""
        return self.statuses.get(number)

    def answered(self, number=None):
        """Whether request ``number`` (default: every request sent) has its status."""
        if number is None:
            return len(self.statuses) >= self.sent
        return number in self.statuses

    def alive(self):
        """bool: a readiness status came within :data:`LIVENESS_PERIODS` of its period."""
        if self._heard is None:
            return False
        heard, period = self._heard
        return self._clock() - heard <= LIVENESS_PERIODS * period

    def silence(self):
        """Seconds since the last readiness status (inf before the first)."""
        return float('inf') if self._heard is None else self._clock() - self._heard[0]

    def _on_diagnostics(self, msg):
        for status in msg.status:
            name, _, task = status.name.rpartition(': ')
            if name != self.planner:
                continue
            values = {pair.key: pair.value for pair in status.values}
            if task == READINESS_TASK:
                self.readiness = status
                self._heard = (self._clock(), float(values['heartbeat_period_s']))
            elif task == PLANNING_TASK:
                number = int(values['publication_sequence_number'])
                if number in self.statuses:
                    self.extra_statuses.append(status)
                else:
                    self.statuses[number] = status
