"""The planner node's planning thread: every request taken from the queue gets exactly one answer.

:class:`PlanningLoop` takes everything that arrived while it was busy, rejects the invalid
requests, answers the valid ones but the newest as superseded and plans that one. Requests that
follow one another within ``BURST_GAP`` are one burst: the loop waits for the gap (at most
``BURST_WAIT``) before it takes the queue, so a burst is answered together (its newest planned)
rather than in as many pieces as the executor could take while a plan was made. A request after a
quiet spell is planned at once; when the next one follows it within ``BURST_GAP``, it was a
burst's first: it is superseded and the burst is taken whole as above.

What an answer does (publish a plan, a status) is the node's: the loop calls the functions it is
given, so tests drive it without ROS. :func:`plan_in_time` makes a plan again with a longer lead
while it would reach the follower too late; :func:`plan_for_follower` plans from the follower's
state with its rules.
"""

import time

from fivebfive_planner.core import PlanningError
from fivebfive_planner.node.policy import NANOSECONDS, newest_valid, plan_request

BURST_GAP = 0.002  # s
BURST_WAIT = 0.05  # s
# A plan with a stamp must be published at least this long before it starts, for delivery and
# the follower's checks (in a loaded process the follower's callback may wait that long for its
# executor); otherwise it is made again with a longer lead (at most this often).
DELIVERY_MARGIN = 0.1  # s
PLANNING_ATTEMPTS = 3


class PlanningLoop:
    """Answers the requests of a queue until it is closed (:meth:`run`, in the planning thread).

    Parameters
    ----------
    queue : fivebfive_planner.node.request_queue.RequestQueue
    settings : callable
        ``settings()`` -> the ``PlannerSettings`` a batch is answered with (one snapshot each).
    validate : callable
        ``validate(msg, settings)`` -> the request as arrays; raises to reject it.
    plan : callable
        ``plan(request, settings)`` -> the plan (any object); raises to reject the request.
    publish : callable
        ``publish(item, request, settings, plan, planning_seconds)``: the plan and its OK.
    reject : callable
        ``reject(item, error)``: the request's ERROR.
    supersede : callable
        ``supersede(item, newer)``: the request's WARN, superseded by the ``newer`` one.
    before_planning : callable
        ``before_planning()``: waits until the follower is ready for the next plan.
    """

    def __init__(
        self, queue, *, settings, validate, plan, publish, reject, supersede, before_planning
    ):
        self._queue = queue
        self._settings = settings
        self._validate = validate
        self._plan = plan
        self._publish = publish
        self._reject = reject
        self._supersede = supersede
        self._before_planning = before_planning

    def run(self):
        """Answer batches of requests until the queue is closed."""
        while self._queue.wait_for_requests():
            batch = self._queue.take_all()
            alone = batch[0].gap > BURST_GAP and len(batch) == 1
            if not alone:
                self._queue.settle(BURST_GAP, BURST_WAIT)
                batch += self._queue.take_all()
            self._before_planning()
            self._answer(batch, alone)

    def _answer(self, batch, alone):
        """One answer for every request of ``batch``: plan the newest valid one.

        ``alone``: the batch is one request after a quiet spell, planned without waiting for a
        burst. A request following it within ``BURST_GAP`` shows it was a burst's first: it is then
        superseded by the burst's newest valid request, planned once the burst has settled.
        """
        settings = self._settings()
        outcomes, chosen = self._triaged(batch, settings)
        self._answer_others(batch, outcomes, chosen)
        while chosen is not None:
            item, request = batch[chosen], outcomes[chosen]
            entry = time.perf_counter()
            try:
                planned = self._plan(request, settings)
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
            self._publish(item, request, settings, planned, time.perf_counter() - entry)
            return

    def _triaged(self, batch, settings):
        """The requests of ``batch`` validated (or their errors), and the newest valid index."""
        outcomes = []
        for item in batch:
            try:
                outcomes.append(self._validate(item.msg, settings))
            except Exception as error:  # noqa: BLE001 - every request gets its status
                outcomes.append(error)
        return outcomes, newest_valid(outcomes)

    def _answer_others(self, batch, outcomes, chosen):
        """Reject the invalid requests of ``batch``, supersede the valid ones but ``chosen``."""
        for k, (item, outcome) in enumerate(zip(batch, outcomes)):
            if isinstance(outcome, Exception):
                self._reject(item, outcome)
            elif k != chosen:
                self._supersede(item, batch[chosen])


def plan_in_time(plan_at, clock, takeover_lead):
    """A plan ready at least ``DELIVERY_MARGIN`` before its start, made again while it is not.

    Parameters
    ----------
    plan_at : callable
        ``plan_at(now, lead)`` -> ``Plan`` (``fivebfive_planner.node.policy.plan_request`` for a
        request, at the node's clock ``now`` in ns, with ``lead`` s).
    clock : callable
        ``clock()`` -> the node's clock (int ns).
    takeover_lead : float
        The first attempt's lead (s); each further one adds twice the time the last one took.

    Returns
    -------
    fivebfive_planner.node.policy.Plan

    Raises
    ------
    fivebfive_planner.core.PlanningError
        When ``PLANNING_ATTEMPTS`` attempts all took too long.
    """
    lead = takeover_lead
    for _ in range(PLANNING_ATTEMPTS):
        now = clock()
        planned = plan_at(now, lead)
        ready = clock()
        if planned.start_time is None or ready <= planned.start_time - DELIVERY_MARGIN * 1e9:
            return planned
        lead = takeover_lead + 2 * (ready - now) / NANOSECONDS
    raise PlanningError(
        f"planning took {(ready - now) / NANOSECONDS:.3f} s, too long to publish the plan "
        f"{DELIVERY_MARGIN} s before its start even with a lead of {lead:.3f} s"
    )


def plan_for_follower(request, settings, follower, clock, uses_sim_time):
    """A request's plan from the follower's state, checked with its rules, in time.

    Parameters
    ----------
    request : fivebfive_planner.node.conversions.WaypointRequest
    settings : PlannerSettings
    follower : fivebfive_planner.node.follower_view.FollowerView
    clock : callable
        ``clock()`` -> the node's clock (int ns).
    uses_sim_time : bool
        The planner's ``use_sim_time``.

    Returns
    -------
    (Plan, str)
        The plan and where the rules that passed it come from (for its status).

    Raises
    ------
    ValueError
        The request cannot be planned; on another clock than the follower's, why not (with the
        fix), unless the plan starts on receipt from a follower holding still: only then is the
        arm where the planner thinks it is.
    """
    conflict = follower.time_base_conflict(uses_sim_time)
    rules, source = follower.rules(settings)

    def plan_at(now, lead):
        return plan_request(request, settings, follower.arm_state(settings), now, lead, rules)

    try:
        planned = plan_in_time(plan_at, clock, settings.takeover_lead)
    except ValueError:
        if conflict is not None:
            raise ValueError(conflict) from None
        raise
    if conflict is not None and not (follower.holds_still() and planned.stamp == (0, 0)):
        raise ValueError(conflict)
    return planned, source
