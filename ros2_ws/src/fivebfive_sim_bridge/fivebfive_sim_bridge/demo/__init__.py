"""``make demo``: the paper's experiment (section 3, Fig. 5-10) on the simulated youBot, or an arm.

Plans the taught waypoints with every method, executes each plan on the simulated arm, and writes
``report.md``, ``metrics.json`` and the figures to ``--out`` (default ``demo_output/``).

The planner node and the simulation bridge run as separate processes (their console scripts)
talking over DDS; this process is a client node: per method it sets the planner's parameters
through its parameter service, publishes the waypoints, records ``planned_trajectory``,
``joint_states``, ``tool_position`` and ``/diagnostics`` until the bridge reports the execution,
and then brings the arm back to the first waypoint, so every method starts from the same state.
Smoothness figures come from the core (the planner node's trajectory re-planned here with the same
settings; the recorded plan is checked against it); tracking and torque figures from the recorded
``joint_states`` against the plan (the bridge's own execution report is kept in metrics.json too).

All methods use the same waypoint times: the file's, or times assigned from the joint limits,
stretched uniformly when any method would break a limit at them (the report says by how much each
needed).

``--robot panda`` or ``--robot iiwa`` runs the same on the Panda or the iiwa of ``pybullet_data``
with its shipped joint_limits.yaml and taught waypoints (:mod:`.robots`).

Usage::

    scripts/with-loopback .venv/bin/python -m fivebfive_sim_bridge.demo [--robot youbot|panda|iiwa]
        [--waypoints FILE] [--methods 5b5,353,...] [--out DIR] [--quick] [--plan-only]

(``fivebfive_demo`` is the same entry point as a console script.)

Its modules, one job each: :mod:`.methods` (the compared methods, common times, smoothness
figures), :mod:`.processes` (the child processes), :mod:`.client` (the ROS client node),
:mod:`.experiment` (execution on the simulated arm, tracking and torque figures), :mod:`.report`
(table, reading, metrics.json, report.md, figures drawn by :mod:`.plots`), :mod:`.robots` (the
arms) with :mod:`.link_poses` (PyBullet forward kinematics), :mod:`.bag` and :mod:`.bag_process`
(the rosbag2), :mod:`.cli` (the command line) and :mod:`.errors`.
"""

from .cli import main

__all__ = ['main']
