"""Flow control towards the bridge's readers: acknowledgements, and waiting for slow readers.

In fast mode (``real_time_factor`` 0) the simulation outruns any reader, so the bridge does not
publish more than a reader can take: :class:`StateFlowControl` waits, after every
:data:`STATES_PER_ACKNOWLEDGEMENT` states, until every reliable reader of each state stream has
acknowledged them (``Publisher.wait_for_all_acked``), and gives up on a stuck reader so that no
reader can stop the simulation. :func:`wait_for_delivery` is the last wait of a stopping bridge,
for its final reports. Pacing in real time is :mod:`fivebfive_sim_bridge.pacing`.
"""

from rclpy.duration import Duration

# How long a stopping bridge waits for its readers to acknowledge the abort report (s).
SHUTDOWN_DELIVERY_TIMEOUT = 2.0
# In fast mode, states published between waits for every reliable reader to acknowledge them: at
# most this many plus one batch (sim_worker.FAST_BATCH_STATES) are ever unacknowledged, well
# inside the writer's history (STATE_QOS depth), so a reader that keeps the states (KEEP_ALL,
# whose history holds 5000) loses none, however slow it is.
STATES_PER_ACKNOWLEDGEMENT = 200
# Longest wait for those acknowledgements (s); nothing more is published meanwhile, so a reader
# that takes the states slower than they come holds the simulation to its own pace (any reader
# that takes 200 states within it). A reader in another process acknowledges when the writer's
# next heartbeat asks: every 50 ms with the project's Fast DDS profile
# (fivebfive_planner.ros.dds_profile).
ACKNOWLEDGEMENT_TIMEOUT = 2.0
# A wait that times out means a stuck reader (its history full and unread, possibly in an
# executor that waits for this bridge; or in a process whose writer heartbeats are Fast DDS's
# default 3 s): the bridge warns, then waits only STUCK_READER_TIMEOUT each time until a wait
# succeeds again, so no reader can stop the simulation.
STUCK_READER_TIMEOUT = 0.05


class StateFlowControl:
    """Fast mode: let every reliable reader of the state streams acknowledge what it was sent.

    Parameters
    ----------
    publishers : sequence of rclpy.publisher.Publisher
        The state streams (``joint_states``, ``tool_position``).
    logger : rclpy.impl.rcutils_logger.RcutilsLogger
        Warned when a reader gets stuck.
    """

    def __init__(self, publishers, logger):
        self._logger = logger
        self._unacknowledged_states = 0
        # Per state stream: whether its last acknowledgement wait timed out.
        self._stuck_readers = dict.fromkeys(publishers, False)

    def published(self, count):
        """``count`` more states went out; wait for the acknowledgements when they are due.

        The worker waits meanwhile (it runs at most ``MAX_AHEAD`` states ahead of what was taken),
        so a slow reliable reader slows the simulation instead of losing states.
        """
        self._unacknowledged_states += count
        if self._unacknowledged_states < STATES_PER_ACKNOWLEDGEMENT:
            return
        self._unacknowledged_states = 0
        for publisher, stuck in self._stuck_readers.items():
            timeout = STUCK_READER_TIMEOUT if stuck else ACKNOWLEDGEMENT_TIMEOUT
            acknowledged = publisher.wait_for_all_acked(Duration(seconds=timeout))
            self._stuck_readers[publisher] = not acknowledged
            if not (acknowledged or stuck):
                self._logger.warning(
                    f"a reliable {publisher.topic_name} reader has not acknowledged the states "
                    f"within {ACKNOWLEDGEMENT_TIMEOUT:g} s: stepping on without it (it may lose "
                    "states once its history is full)",
                    throttle_duration_sec=10.0,
                )


def wait_for_delivery(publishers, timeout=SHUTDOWN_DELIVERY_TIMEOUT):
    """Wait up to ``timeout`` s per publisher for every reliable reader to acknowledge all."""
    for publisher in publishers:
        publisher.wait_for_all_acked(Duration(seconds=timeout))
