"""A test kit for launch-free integration tests: the simulated arm and its pytest fixture.

:class:`SimulatedArm` runs the planner and the simulated youBot in one process, in fast mode on
simulated time, spun as a test arranges them; the package's pytest plugin provides it as the
``simulated_arm`` fixture (docs/testing.md).
"""

from .simulated_arm import ARRANGEMENTS, Execution, Plan, RequestRejected, SimulatedArm

__all__ = ['ARRANGEMENTS', 'Execution', 'Plan', 'RequestRejected', 'SimulatedArm']
