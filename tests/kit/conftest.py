"""Until the package's pytest plugin registers it, the kit's fixture comes from here."""

from fivebfive_sim_bridge.testing.fixtures import simulated_arm  # noqa: F401
