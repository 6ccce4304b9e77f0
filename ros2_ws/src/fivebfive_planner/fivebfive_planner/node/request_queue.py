"""Requests received and not yet answered, handed from executor callbacks to the planning thread.

The node's ``waypoints`` callback only numbers and stores a request (microseconds, whatever the
executor), so DDS never holds a backlog; the planning thread takes everything that arrived while it
was busy, answers the older requests as superseded and plans the newest
(:func:`~fivebfive_planner.node.policy.newest_valid`). Nothing here knows about ROS.
"""

import threading
import time
from dataclasses import dataclass
from typing import Optional


@dataclass(frozen=True)
class Received:
    """One request as it arrived.

    Attributes
    ----------
    sequence : int
        1 for the node's first request, then counting up in order of receipt (the order of one
        writer's messages, which DDS keeps).
    msg : object
        The message (a ``trajectory_msgs/JointTrajectory``).
    received : int
        The node's clock at receipt (ns).
    perf : float
        ``time.perf_counter()`` at receipt (s), for latencies.
    publication : int or None
        The sender's publication sequence number on its writer (1, 2, ...), when the RMW says.
    gap : float
        Seconds (``perf``) since the previous request's receipt; infinity for the first.
    """

    sequence: int
    msg: object
    received: int
    perf: float
    publication: Optional[int] = None
    gap: float = float('inf')


class RequestQueue:
    """A thread-safe queue of :class:`Received` requests with a way to wait for them or for news.

    Producers (executor callbacks) call :meth:`put`; other callbacks whose data the consumer may
    be waiting for call :meth:`notify`; the one consumer calls :meth:`wait` and :meth:`take_all`.
    """

    def __init__(self):
        self._condition = threading.Condition()
        self._items = []
        self._count = 0
        self._closed = False
        self._last_perf = float('-inf')  # perf of the newest put

    @property
    def received(self):
        """int: requests put so far."""
        return self._count

    @property
    def closed(self):
        """bool: :meth:`close` was called."""
        return self._closed

    def __len__(self):
        with self._condition:
            return len(self._items)

    def put(self, msg, received, perf, publication=None):
        """Store a request (fields of :class:`Received`), wake the consumer; return its number."""
        with self._condition:
            self._count += 1
            gap, self._last_perf = perf - self._last_perf, perf
            self._items.append(Received(self._count, msg, received, perf, publication, gap))
            self._condition.notify_all()
            return self._count

    def notify(self):
        """Wake the consumer to re-check what it waits for (e.g. a new state of the arm)."""
        with self._condition:
            self._condition.notify_all()

    def wait(self, predicate, timeout=None):
        """Block until ``predicate()`` holds or the queue is closed, at most ``timeout`` s.

        ``predicate`` is called with the queue's lock held, after every :meth:`put` and
        :meth:`notify`. Returns False when the queue was closed.
        """
        with self._condition:
            self._condition.wait_for(lambda: self._closed or predicate(), timeout)
            return not self._closed

    def wait_for_requests(self):
        """Block until a request is queued; False when the queue was closed."""
        return self.wait(lambda: bool(self._items))

    def settle(self, quiet, longest):
        """Block until no request was put for ``quiet`` s, or ``longest`` s have passed.

        A burst still arriving is then taken whole. The consumer sleeps meanwhile, so the producers
        (executor threads, which need the GIL for every message) run at full speed.
        """
        deadline = time.perf_counter() + longest
        with self._condition:
            while not self._closed:
                now = time.perf_counter()
                remaining = min(self._last_perf + quiet, deadline) - now
                if remaining <= 0:
                    return
                self._condition.wait(remaining)

    def followed_within(self, perf, quiet):
        """Whether the next request came within ``quiet`` s of the one received at ``perf``.

        Waits until ``perf + quiet`` (``time.perf_counter()``) if no request has come yet. Call it
        with the queue holding only requests received after that one.
        """
        with self._condition:
            remaining = perf + quiet - time.perf_counter()
            if remaining > 0:
                self._condition.wait_for(lambda: self._closed or self._items, remaining)
            return bool(self._items) and self._items[0].perf - perf <= quiet

    def take_all(self):
        """Every queued request, oldest first, leaving the queue empty."""
        with self._condition:
            items, self._items = self._items, []
            return items

    def close(self):
        """Wake the consumer for good: :meth:`wait` returns False from now on."""
        with self._condition:
            self._closed = True
            self._condition.notify_all()
