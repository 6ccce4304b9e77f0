"""What the planner node knows of the arm and its follower, and the waits that keep plans in step.

A follower (the bridge) publishes two things the planner plans by: its command timeline
(``commanded_trajectory``, the state a plan starts from) and its acceptance rules
(``follower_contract``, what it will take); without a follower (a hardware driver) a recent
``joint_states`` is the arm's state. :class:`FollowerView` keeps the newest of each as the executor
callbacks hand them over, and gives the planning thread the arm's state, the rules to check a plan
with (the follower's once heard, else the planner's defaults, and which of the two) and, before
the next plan, a bounded wait until the follower shows the last plan and that plan has begun. No
node here: the node passes its clock, a way to warn, and the request queue whose condition the
planning thread waits on.
"""

import time

import numpy as np

from fivebfive_planner.node.conversions import joint_state_from_cdr
from fivebfive_planner.node.policy import NANOSECONDS, ArmState, time_base_conflict

# How long the next plan waits for the follower's commanded_trajectory to show the last plan
# (planning from an older timeline would start from a state the arm will not be in).
CONFIRMATION_TIMEOUT = 1.0  # s
# How often the planning thread looks at the node's clock while the last plan waits to start (s).
START_POLL_PERIOD = 0.005
# A plan shows in the timeline when the timeline ends where it ends, to this tolerance (rad).
CONFIRMATION_TOLERANCE = 1e-9
DEFAULT_RULES = "planner defaults (no follower contract heard)"


class FollowerView:
    """The follower's newest timeline and rules, and the last plan it has not shown yet.

    Parameters
    ----------
    queue : fivebfive_planner.node.request_queue.RequestQueue
        Its :meth:`~.RequestQueue.wait` is where the planning thread waits, and news of the
        follower wakes it (:meth:`~.RequestQueue.notify`).
    clock : callable
        ``clock()`` -> the node's clock (int ns), possibly simulated time.
    warn : callable
        ``warn(message)``: the node's log, for what is ignored or late.
    commanding, contracting : callable
        ``commanding()``: whether a follower publishes ``commanded_trajectory`` now;
        ``contracting()``: whether one publishes ``follower_contract``. What a follower said
        counts only while it is there.
    measured : callable
        ``measured()`` -> the newest ``joint_states`` as ``(CDR bytes, receipt ns)`` or None,
        taken when a plan needs it (``ros.newest_message.NewestMessage.take``).
    wall_clock : callable
        ``wall_clock()`` -> ns on the clock of the receipt times (the system clock).
    """

    def __init__(
        self, queue, clock, warn, commanding, contracting, measured, wall_clock=time.time_ns
    ):
        self._queue = queue
        self._clock = clock
        self._warn = warn
        self._commanding = commanding
        self._contracting = contracting
        self._measured = measured
        self._wall_clock = wall_clock
        self.timeline = None  # CommandTimeline, the follower's newest
        self._contract = None  # (AcceptanceRules, the status name that carried them)
        self._time_base = None  # FollowerTimeBase the contract states, if any
        # (publication ns, final positions) of the last plan until the follower's timeline shows it
        self._unconfirmed = None
        self._waiting_start = None  # ns at which the last stamped plan starts at the follower

    # -- executor callbacks ----------------------------------------------------------------------
    def on_timeline(self, timeline):
        """Keep the follower's newest ``CommandTimeline``; it may show the last plan."""
        self.timeline = timeline
        unconfirmed = self._unconfirmed
        if unconfirmed is not None and shows(timeline, *unconfirmed):
            self._unconfirmed = None
        self._queue.notify()

    def on_contract(self, rules, source, time_base=None):
        """Keep the follower's ``AcceptanceRules``; ``source`` names them (the status name).

        ``time_base``: the ``FollowerTimeBase`` the contract states, if it states one.
        """
        self._contract = (rules, source)
        self._time_base = time_base

    def forget(self):
        """Drop the follower's timeline and rules: they name the joints of the arm before."""
        self.timeline = None
        self._contract = None

    # -- the planning thread ---------------------------------------------------------------------
    def arm_state(self, settings):
        """The follower's command while a follower publishes it, else a recent joint state.

        A joint state counts when it was received at most ``settings.joint_state_timeout``
        (wall-clock s) ago. Returns a ``policy.ArmState``.
        """
        timeline = self.timeline if self._commanding() else None
        newest = None
        if timeline is None and settings.joint_state_timeout > 0:
            newest = self._measured()
        measured = None
        if newest is not None:
            serialized, received = newest
            if (self._wall_clock() - received) / NANOSECONDS <= settings.joint_state_timeout:
                try:
                    measured = joint_state_from_cdr(serialized, settings.joint_names)
                except ValueError as error:
                    self._warn(f"ignoring joint_states: {error}")
        return ArmState(timeline, measured)

    def rules(self, settings):
        """The rules a plan is checked with, and where they come from (str).

        The follower's while one publishes them; the planner's defaults before it has heard one
        and when none is there any more.

        Parameters
        ----------
        settings : fivebfive_planner.node.settings.PlannerSettings

        Returns
        -------
        rules : fivebfive_planner.core.AcceptanceRules
        source : str
            The status name of the follower contract, or :data:`DEFAULT_RULES`.
        """
        if self._contract is None or not self._contracting():
            return settings.acceptance_rules, DEFAULT_RULES
        return self._contract

    def readiness_inputs(self, settings):
        """``(start state's source, rules, their source)``, as the readiness status takes them.

        Without an arm: start ``'none'``, no rules, no source.
        """
        if settings.arm is None:
            return 'none', None, ''
        rules, source = self.rules(settings)
        return self.arm_state(settings).source, rules, source

    def time_base_conflict(self, uses_sim_time):
        """Why the follower's stamps cannot be read on the planner's clock (str), or None.

        ``uses_sim_time``: the planner's ``use_sim_time``. Only while a follower publishes its
        contract (``policy.time_base_conflict``).
        """
        if self._contract is None or not self._contracting():
            return None
        return time_base_conflict(self._time_base, uses_sim_time)

    def holds_still(self):
        """Whether a follower publishes its command and holds still (``CommandTimeline``)."""
        timeline = self.timeline if self._commanding() else None
        return timeline is not None and timeline.holds_still

    def expect(self, planned, request_stamp):
        """Before a plan is published: while a follower is there, the next plan waits for it.

        ``planned``: the ``policy.Plan``; ``request_stamp``: its request's ``(sec, nanosec)``.
        The next plan waits until the follower's timeline shows this one and, when it starts later
        than the request asked (a takeover the planner made itself), until it has begun; a
        client's own stamp may be far ahead.
        """
        if not self._commanding():
            return
        final = np.asarray(planned.samples.positions[-1], dtype=float)
        self._unconfirmed = (self._clock(), final)
        asked = request_stamp[0] * NANOSECONDS + request_stamp[1]
        self._waiting_start = planned.start_time if planned.start_time != asked else None

    def await_last_plan(self):
        """Before planning from the follower's timeline: it shows the last plan, which has begun.

        Both waits are bounded. Until the timeline shows the last plan, a plan from it would start
        from a state the arm will not be in. Until the last plan has begun, it waits at the
        follower, and a follower replaces a waiting trajectory with a newer one whatever their
        start times (the bridge does): a takeover of it must wait for it to run.

        When the timeline does not show the last plan in time, it warns and planning goes on from
        the newest timeline.
        """
        if self._unconfirmed is not None:
            self._queue.wait(lambda: self._unconfirmed is None, CONFIRMATION_TIMEOUT)
            if self._unconfirmed is not None:
                self._unconfirmed = None
                self._warn(
                    f"commanded_trajectory did not show the last plan within "
                    f"{CONFIRMATION_TIMEOUT} s (did the follower refuse it?): planning from its "
                    "newest timeline"
                )
        start, self._waiting_start = self._waiting_start, None
        if start is None:
            return
        # The clock may be simulated time: look at it, and bound the wait in wall time.
        deadline = time.monotonic() + (start - self._clock()) / NANOSECONDS + CONFIRMATION_TIMEOUT
        while self._clock() < start and time.monotonic() < deadline:
            if not self._queue.wait(lambda: False, START_POLL_PERIOD):
                return


def shows(timeline, published, final_positions):
    """Whether ``timeline`` came after a plan published at ``published`` (ns) and ends with it."""
    after = timeline.seconds_after_stamp(divmod(published, NANOSECONDS)) <= 0
    ends = timeline.trajectory(timeline.trajectory.end_time)
    return after and bool(abs(ends - final_positions).max() <= CONFIRMATION_TOLERANCE)
