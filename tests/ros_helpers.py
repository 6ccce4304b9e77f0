"""Helpers for launch-free node tests: the package's spin loop, and clean-up after a test."""

from fivebfive_planner.ros.spinning import WaitTimeout, spin_until  # noqa: F401 - the one wait loop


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
