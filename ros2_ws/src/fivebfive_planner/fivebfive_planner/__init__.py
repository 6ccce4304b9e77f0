"""5-B-5 joint trajectory planner: math core (``core``), ROS node and tools."""
