"""Helpers for launch-free node tests.

Drive an executor until something happens, clean up after.
"""

import time


def spin_until(executor, predicate, timeout, step=0.01):
    """Spin ``executor`` once at a time until ``predicate()`` holds.

    Fail after ``timeout`` seconds.
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        executor.spin_once(timeout_sec=step)
    raise AssertionError(f"condition not met within {timeout} s")


class Closing:
    """Objects with ``close()`` made during a test, closed at its end (newest first)."""

    def __init__(self):
        self._objects = []

    def __call__(self, obj):
        self._objects.append(obj)
        return obj

    def close_all(self):
        while self._objects:
            self._objects.pop().close()
