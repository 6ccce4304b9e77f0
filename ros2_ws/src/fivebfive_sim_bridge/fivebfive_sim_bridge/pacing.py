"""Real-time pacing of the simulation on a steady clock: how long to wait before the next step.

No ROS and no simulator here. The pace is an absolute schedule -- simulated time ``s`` is due at
wall time ``anchor_wall + (s - anchor_sim) / factor`` -- so waiting errors (a late wake-up, a slow
step) do not accumulate: the next wait is shorter. A run that falls more than ``max_lag`` behind
(the machine was suspended, or is too loaded to keep up) re-anchors instead of sprinting to catch
up, so the arm never runs faster than the factor asks.
"""

import time

DEFAULT_MAX_LAG = 0.5


class Pacer:
    """The wall-clock schedule of a simulation running ``factor`` simulated seconds per second.

    Parameters
    ----------
    clock : callable
        ``clock() -> float``, steady seconds (default ``time.monotonic``).
    max_lag : float
        Wall seconds behind schedule after which the schedule restarts from now, > 0.
    """

    def __init__(self, clock=time.monotonic, max_lag=DEFAULT_MAX_LAG):
        if not max_lag > 0:
            raise ValueError(f"max_lag must be > 0 s, got {max_lag!r}")
        self._clock, self._max_lag = clock, float(max_lag)
        self._factor = 0.0
        self._origin = self._anchor = None  # (wall, simulated) seconds
        self.restarts = 0

    def restart(self, sim_time, factor):
        """Start a schedule at ``sim_time`` (s) from now; ``factor`` 0: as fast as possible."""
        if not factor >= 0:
            raise ValueError(f"factor must be >= 0, got {factor!r}")
        self._factor = float(factor)
        self._origin = self._anchor = (self._clock(), float(sim_time))

    def delay(self, sim_time):
        """Wall seconds to wait until ``sim_time`` (s) is due: 0 when it is, or in fast mode."""
        if self._factor == 0 or self._anchor is None:
            return 0.0
        wall, simulated = self._anchor
        now = self._clock()
        delay = wall + (sim_time - simulated) / self._factor - now
        if delay < -self._max_lag:
            self._anchor = (now, float(sim_time))
            self.restarts += 1
            return 0.0
        return max(delay, 0.0)

    def achieved_factor(self, sim_time):
        """Simulated seconds per wall second since :meth:`restart` (nan before any time passed)."""
        if self._origin is None:
            return float('nan')
        wall, simulated = self._origin
        elapsed = self._clock() - wall
        return (sim_time - simulated) / elapsed if elapsed > 0 else float('nan')
