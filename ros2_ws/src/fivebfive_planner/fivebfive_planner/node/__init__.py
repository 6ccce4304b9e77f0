"""The planner node: its settings, request policy, request queue and message conversions."""
