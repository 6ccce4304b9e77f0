"""The simulation's time base: pacing on a steady clock, and when a stamped trajectory starts.

No ROS and no simulator here. :func:`start_time_of_stamp` maps a ``header.stamp`` to simulated
time; :class:`Pacer` says how long to wait before the next step. The pace is an absolute schedule
-- simulated time ``s`` is due at wall time ``anchor_wall + (s - anchor_sim) / factor`` -- so
waiting errors (a late wake-up, a slow step) do not accumulate: the next wait is shorter. A run
that falls more than ``max_lag`` behind (the machine was suspended, or is too loaded to keep up)
re-anchors instead of sprinting to catch up, so the arm never runs faster than the factor asks.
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


def start_time_of_stamp(
    stamp, duration, sim_now, clock_now_ns, sim_per_clock_second, period, max_duration
):
    """Simulated time (s) at which a trajectory stamped ``stamp``, ``duration`` s long, starts.

    Parameters
    ----------
    stamp : tuple of int
        ``header.stamp`` ``(sec, nanosec)`` in the bridge's stamp base; ``(0, 0)`` means now.
    duration : float
        The trajectory's last ``time_from_start`` (s).
    sim_now : float
        Simulated time now (s).
    clock_now_ns : int or None
        Now in the stamp base (ns): the simulated time with ``publish_clock``, else the node's
        clock; None in fast mode without ``publish_clock``, where simulated time follows no clock.
    sim_per_clock_second : float
        Simulated seconds per second of the stamp base (1 with ``publish_clock``, else the
        real-time factor).
    period : float
        One state period (s): a stamp at most this far in the past starts now, since a trajectory
        cannot start between two states.
    max_duration : float
        Farthest (s of simulated time) a stamp may lie ahead.

    Raises
    ------
    ValueError
        The trajectory is already over; it started more than one state period ago (starting in
        its middle would be a jump); it starts more than ``max_duration`` ahead; or a non-zero
        stamp without a clock to place it on.
    """
    sec, nanosec = stamp
    if sec == 0 and nanosec == 0:
        return sim_now
    start = sec + nanosec * 1e-9
    if clock_now_ns is None:
        raise ValueError(
            f"header.stamp = {start:.9f} s cannot be honoured in fast mode "
            "(real_time_factor 0) without publish_clock: simulated time does not follow the "
            "node's clock (send a zero stamp to start on receipt)"
        )
    now = clock_now_ns * 1e-9
    # Simulated seconds from now to the trajectory's t = 0 (integer ns: stamps are ~1e9 s).
    lead = (sec * 1_000_000_000 + nanosec - clock_now_ns) * 1e-9 * sim_per_clock_second
    if lead + duration < 0:
        raise ValueError(
            f"header.stamp = {start:.9f} s plus the trajectory's {duration:.6g} s is before "
            f"now ({now:.9f} s): the whole trajectory is over"
        )
    if lead < -period:
        raise ValueError(
            f"header.stamp = {start:.9f} s is {-lead:.6g} s before now ({now:.9f} s), more "
            f"than one state period ({period:g} s): starting in the middle of the "
            "trajectory would be a jump"
        )
    if lead > max_duration:
        raise ValueError(
            f"header.stamp = {start:.9f} s is {lead:.6g} s after now ({now:.9f} s), beyond "
            f"max_duration = {max_duration:g} s"
        )
    return sim_now + max(lead, 0.0)
