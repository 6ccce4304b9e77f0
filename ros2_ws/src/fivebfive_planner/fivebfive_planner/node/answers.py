"""The planner node's words on ``/diagnostics``: one counted answer per request, and readiness.

The statuses themselves are :mod:`~.statuses` (pure); this module publishes them, logs what a
rejection says, and counts the answers by kind for the readiness status.
"""

from diagnostic_msgs.msg import DiagnosticStatus

from fivebfive_planner.node import statuses
from fivebfive_planner.node.conversions import diagnostic_array


class Answers:
    """Publishes the node's statuses on ``publisher`` (``/diagnostics``), stamped by ``clock``.

    Parameters
    ----------
    node_name : str
        The node's full name: statuses are ``'<node_name>: trajectory planning'`` and
        ``'<node_name>: readiness'``.
    publisher : rclpy.publisher.Publisher
    clock : rclpy.clock.Clock
    logger : rclpy.impl.rcutils_logger.RcutilsLogger
    """

    def __init__(self, node_name, publisher, clock, logger):
        self._status_name = f"{node_name}: trajectory planning"
        self._readiness_name = f"{node_name}: readiness"
        self._publisher = publisher
        self._clock = clock
        self._logger = logger
        self.counts = {'planned': 0, 'superseded': 0, 'rejected': 0}

    def planned(self, item, message, values):
        """OK for request ``item``: its plan went out."""
        self._logger.info(f"planned request {item.sequence}: {message}")
        self._answer('planned', DiagnosticStatus.OK, message, values)

    def rejected(self, item, error):
        """ERROR for request ``item``, with the reason (an internal error's traceback logged)."""
        if statuses.is_internal(error):
            self._logger.error(f"internal error while planning:\n{statuses.traceback_of(error)}")
        message, values = statuses.rejected_status(item, error)
        self._logger.error(f"rejected request {item.sequence}: {message}")
        self._answer('rejected', DiagnosticStatus.ERROR, message, values)

    def superseded(self, item, newer):
        """WARN for request ``item``: ``newer`` is planned instead."""
        message, values = statuses.superseded_status(item, newer)
        self._answer('superseded', DiagnosticStatus.WARN, message, values)

    def readiness(self, level, message, values):
        """The readiness heartbeat (``statuses.readiness_status``)."""
        self._publish(self._readiness_name, level, message, values)

    def _answer(self, kind, level, message, values):
        self.counts[kind] += 1
        self._publish(self._status_name, level, message, values)

    def _publish(self, name, level, message, values):
        stamp = self._clock.now().to_msg()
        self._publisher.publish(diagnostic_array(stamp, name, level, message, values))
