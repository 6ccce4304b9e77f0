"""The Fast DDS profile the project's processes run with, and its selection before rclpy starts.

``config/fastdds.xml`` makes reliable writers send a heartbeat every 50 ms (Fast DDS's default is
3 s): a reader in another process acknowledges only when a heartbeat asks, and the simulation
bridge paces fast mode by its readers' acknowledgements (docs/bridge.md). Fast DDS reads the file
named by ``FASTRTPS_DEFAULT_PROFILES_FILE`` once, when the process creates its first participant,
so the selection must come before ``rclpy.init``. The entry points (``planner_node``,
``bridge_node``), the demo, the benchmarks and the tests select it; a process of your own that
runs the bridge selects it with :func:`select_dds_profile` first thing, or in the shell::

    export FASTRTPS_DEFAULT_PROFILES_FILE=$(python -m fivebfive_planner.ros.dds_profile)

A profile file the environment already names is kept (it is the user's choice).
"""

import os

from fivebfive_planner.ros.share import share_file

PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def dds_profile_path():
    """pathlib.Path: the project's Fast DDS profile (``share/fivebfive_planner/config``)."""
    return share_file('fivebfive_planner', 'config/fastdds.xml')


def select_dds_profile(environ=None):
    """Name the project's profile in ``FASTRTPS_DEFAULT_PROFILES_FILE`` unless one is named.

    Parameters
    ----------
    environ : mutable mapping, optional
        The environment to change (default ``os.environ``).

    Returns
    -------
    str
        The profile file in force.
    """
    environ = os.environ if environ is None else environ
    return environ.setdefault(PROFILES_VARIABLE, str(dds_profile_path()))


if __name__ == '__main__':
    print(dds_profile_path())
