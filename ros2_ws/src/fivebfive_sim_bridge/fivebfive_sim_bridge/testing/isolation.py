"""Which DDS domains a test process may use, and the environment that keeps its DDS on loopback.

Pure policy, no ROS import: :func:`domain_block` gives each pytest process (each pytest-xdist
worker) its own block of domain ids, disjoint from every other worker of the same run, and
:func:`isolate_environment` writes the variables that rclpy and Fast DDS read when a context
starts.
"""

from fivebfive_planner.ros.dds_profile import select_dds_profile

# Valid ROS domain ids whose ports stay below the ephemeral range; 0, the default every
# unconfigured ROS process joins, is left out.
DOMAIN_IDS = range(1, 102)
# Domain ids one process cycles through: enough that a test never shares its domain with the
# leftovers of the tests just before it.
MAX_BLOCK = 20


def domain_block(run_key, worker_index=0, worker_count=1):
    """The domain ids of one test process: the first for the session, the rest for single tests.

    Parameters
    ----------
    run_key : int
        The same for every worker of one test run (pytest-xdist's run id), different between
        runs, so that two runs side by side are unlikely to start on the same block.
    worker_index : int
        This process's index among the run's workers, ``0 <= worker_index < worker_count``.
    worker_count : int
        How many processes of the run share the domain ids.

    Returns
    -------
    list of int
        Between 2 and :data:`MAX_BLOCK` domain ids from :data:`DOMAIN_IDS`, none of them in the
        block of another worker index of the same ``run_key`` and ``worker_count``.

    Raises
    ------
    ValueError
        When ``worker_count`` leaves fewer than 2 ids per worker, or ``worker_index`` is outside
        ``[0, worker_count)``.
    """
    size = min(MAX_BLOCK, len(DOMAIN_IDS) // max(worker_count, 1))
    if size < 2:
        raise ValueError(
            f"worker_count {worker_count} leaves fewer than 2 of the {len(DOMAIN_IDS)} domain "
            "ids per worker"
        )
    if not 0 <= worker_index < worker_count:
        raise ValueError(f"worker_index {worker_index} is outside [0, {worker_count})")
    start = run_key % len(DOMAIN_IDS) + worker_index * size
    return [DOMAIN_IDS[(start + offset) % len(DOMAIN_IDS)] for offset in range(size)]


def isolate_environment(environ, domain_id):
    """Confine the ROS processes that read ``environ`` to loopback, in domain ``domain_id``.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and no static peers keep discovery on this
    machine; the RMW is Fast DDS unless one is named; the project's Fast DDS profile is selected
    (``fivebfive_planner.ros.dds_profile``) unless a profile file is named already.

    Parameters
    ----------
    environ : mutable mapping
        The environment to change, e.g. ``os.environ`` before any rclpy context starts.
    domain_id : int
        The ``ROS_DOMAIN_ID`` to set.
    """
    environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    environ['ROS_STATIC_PEERS'] = ''
    environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    select_dds_profile(environ)
    environ['ROS_DOMAIN_ID'] = str(domain_id)
