"""A test kit for launch-free integration tests: the simulated arm, DDS isolation and processes.

:class:`SimulatedArm` runs the planner and the simulated youBot in one process, in fast mode on
simulated time, spun as a test arranges them. Installing the package registers :mod:`.plugin`
with pytest (entry point ``pytest11``, name ``fivebfive``): every test session in the environment
runs on loopback, in domains of its own, with the ``simulated_arm``, ``ros_context`` and
``process_probe`` fixtures (docs/testing.md). :mod:`.isolation` holds the policy (which domain
ids, which environment) and imports no ROS, so the plugin applies it before rclpy is imported;
:mod:`.processes` holds the processes and the probe.
"""

import importlib

__all__ = ['ARRANGEMENTS', 'Execution', 'Plan', 'RequestRejected', 'SimulatedArm']


def __getattr__(name):
    # Imported on first use: pytest loads the plugin, a submodule, before it isolates DDS.
    if name in __all__:
        return getattr(importlib.import_module('.simulated_arm', __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
