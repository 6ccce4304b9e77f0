"""A client's side of the planner: PlannerClient, waypoints from YAML, a runnable example."""
