"""The project's error for numerical failure (bad input raises ``ValueError`` instead)."""


class PlanningError(RuntimeError):
    """A plan could not be computed from valid input (singular system, non-finite result, ...)."""
