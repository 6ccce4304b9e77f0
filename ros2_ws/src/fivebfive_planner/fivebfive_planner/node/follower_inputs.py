"""The follower's messages as the planner node receives them, read for the arm in use.

``commanded_trajectory`` and ``follower_contract`` name the joints, so each is read with the
arm's joint names into the :class:`~.follower_view.FollowerView`; the newest of each is kept as
received and read again when a new arm (a ``robot_description``) replaces the joints. What
cannot be read is logged and ignored: the view keeps what it had.
"""

from fivebfive_planner.node.conversions import (
    acceptance_rules_from_status,
    command_timeline_from_msg,
    time_base_from_status,
)


class FollowerInputs:
    """Reads the follower's messages into ``view`` for the joints ``joint_names()`` names.

    Parameters
    ----------
    view : fivebfive_planner.node.follower_view.FollowerView
    joint_names : callable
        ``joint_names()`` -> the arm's joint names, or None while there is no arm.
    logger : rclpy.impl.rcutils_logger.RcutilsLogger
    uses_sim_time : callable
        ``uses_sim_time()`` -> the planner's ``use_sim_time``, to warn of a time-base conflict.
    on_rules : callable
        Called after new rules were read (the node publishes its readiness at once).
    """

    def __init__(self, view, joint_names, logger, uses_sim_time, on_rules):
        self._view = view
        self._joint_names = joint_names
        self._logger = logger
        self._uses_sim_time = uses_sim_time
        self._on_rules = on_rules
        self._timeline = None  # the newest commanded_trajectory message
        self.contract = None  # the newest follower_contract status, as received

    def on_timeline(self, msg):
        """A ``commanded_trajectory`` message (executor callback)."""
        self._timeline = msg
        names = self._joint_names()
        if names is None:
            return
        try:
            self._view.on_timeline(command_timeline_from_msg(msg, names))
        except ValueError as error:
            self._logger.warning(
                f"ignoring commanded_trajectory: {error}", throttle_duration_sec=5.0
            )

    def on_contract(self, status):
        """A ``follower_contract`` status (executor callback)."""
        self.contract = status
        names = self._joint_names()
        if names is None:
            return
        try:
            rules = acceptance_rules_from_status(status, names)
            time_base = time_base_from_status(status)
        except ValueError as error:
            self._logger.warning(f"ignoring follower_contract from {status.name!r}: {error}")
            return
        self._view.on_contract(rules, status.name, time_base)
        self._logger.info(f"acceptance rules from {status.name}")
        conflict = self._view.time_base_conflict(self._uses_sim_time())
        if conflict is not None:
            self._logger.warning(conflict)
        self._on_rules()

    def reread(self):
        """A new arm: forget what was read for the old joints, read the kept messages again."""
        self._view.forget()
        if self._timeline is not None:
            self.on_timeline(self._timeline)
        if self.contract is not None:
            self.on_contract(self.contract)
