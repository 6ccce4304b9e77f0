"""Test motions shared by the simulator and bridge tests."""

from fivebfive_planner.core import quintic_segment


def rest_to_rest(start, goal, duration, period=0.01):
    """Samples of the rest-to-rest quintic from ``start`` to ``goal``.

    Times, q, v, a (last at ``duration``).
    """
    samples = quintic_segment(start, 0.0, 0.0, goal, 0.0, 0.0, duration).sample(period)
    return samples.times, samples.positions, samples.velocities, samples.accelerations
