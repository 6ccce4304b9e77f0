"""5-B-5 joint trajectory planner.

Sub-packages by role: ``core`` (the math, numpy and scipy only), ``node`` (the planner node),
``ros`` (what the project's nodes share) and ``client`` (a client's side of the planner).
"""
