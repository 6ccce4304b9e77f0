"""Launch-free test support: DDS isolation per test process, and processes with a probe node.

Installing the package registers :mod:`.plugin` with pytest (entry point ``pytest11``, name
``fivebfive``): every test session in the environment runs on loopback, in domains of its own,
with the ``ros_context`` and ``process_probe`` fixtures. :mod:`.isolation` holds the policy (which
domain ids, which environment) and imports no ROS, so the plugin applies it before rclpy is
imported; :mod:`.processes` holds the processes and the probe.
"""
