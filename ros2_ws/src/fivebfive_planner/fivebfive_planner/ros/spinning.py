"""Drive an rclpy executor until something happens: the wait loops of clients and tests.

:func:`spin_until` (and :func:`wait_until`, :func:`spin_for`) spin in the caller's thread;
:class:`SpinThread` spins an executor in a thread of its own and stops it cleanly.
"""

import threading
import time

# Longest a SpinThread's turn waits, so that stop() is seen this soon.
STOP_POLL = 0.05  # s


class WaitTimeout(TimeoutError):
    """A condition did not hold in time; the message says what was awaited and for how long."""


def spin_until(executor, predicate, timeout, *, what='the condition', step=0.01, check=None):
    """Spin ``executor`` one callback at a time until ``predicate()`` holds.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        With the nodes whose callbacks make ``predicate`` true.
    predicate : callable
        ``predicate() -> bool``, checked before every turn.
    timeout : float
        Wall-clock seconds before giving up.
    what : str
        What is awaited, for the error message.
    step : float
        Longest wait of one turn (s).
    check : callable, optional
        Called every turn, e.g. to raise when a child process died.

    Raises
    ------
    WaitTimeout
        When ``predicate()`` is still false after ``timeout`` seconds.
    """
    wait_until(
        predicate, timeout, lambda: executor.spin_once(timeout_sec=step), what=what, check=check
    )


def wait_until(predicate, timeout, turn, *, what='the condition', check=None):
    """Call ``turn()`` until ``predicate()`` holds: :func:`spin_until` with any turn.

    For nodes spun elsewhere (executors in threads of their own) ``turn`` just sleeps.

    Raises
    ------
    WaitTimeout
        When ``predicate()`` is still false after ``timeout`` wall-clock seconds.
    """
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise WaitTimeout(f"timed out after {timeout:g} s waiting for {what}")
        if check is not None:
            check()
        turn()


def spin_for(executor, duration, *, step=0.01):
    """Spin ``executor`` for ``duration`` wall-clock seconds, whatever happens."""
    end = time.monotonic() + duration
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=min(step, max(end - time.monotonic(), 0.0)))


class SpinThread:
    """An executor spun in a daemon thread (``executor.spin()``, turn by turn) until :meth:`stop`.

    Stops the spinning first and then shuts the executor down: the pinned rclpy's
    ``Executor.shutdown`` destroys the executor's guard condition without waiting for a thread
    inside ``spin()``, which then fails with ``'NoneType' object has no attribute 'handle'``
    (docs/upstream.md says when this can go).

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Any kind, its nodes added (more may be added while it spins).
    name : str, optional
        The thread's name.
    """

    def __init__(self, executor, name=None):
        self.executor = executor
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=name, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stopping.is_set() and self.executor.context.ok():
            self.executor.spin_once(timeout_sec=STOP_POLL)

    def stop(self, timeout=10.0):
        """End the spinning (after the callback in hand), then shut the executor down.

        Returns
        -------
        bool
            Whether the thread ended within ``timeout`` s.
        """
        self._stopping.set()
        self._thread.join(timeout)
        self.executor.shutdown()
        return not self._thread.is_alive()
