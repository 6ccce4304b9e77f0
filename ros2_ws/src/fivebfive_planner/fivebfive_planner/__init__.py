"""5-B-5 joint trajectory planner.

Sub-packages by role: ``core`` (the math, numpy and scipy only), ``robot`` (robot models from a
URDF and MoveIt's joint_limits.yaml), ``node`` (the planner node), ``ros`` (what the project's
nodes share) and ``client`` (a client's side of the planner); ``yaml_document`` reads the project's
YAML file formats with line numbers.
"""
