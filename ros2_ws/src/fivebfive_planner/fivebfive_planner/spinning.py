"""Drive an rclpy executor until something happens: the one wait loop of clients and tests."""

import time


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
