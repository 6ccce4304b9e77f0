"""The ``simulated_arm`` pytest fixture, registered by the package's pytest plugin.

It imports rclpy only when a test asks for it: the plugin loads this module before it isolates
the process's environment.
"""

import pytest


@pytest.fixture
def simulated_arm(request, ros_context):
    """A ready :class:`~.simulated_arm.SimulatedArm` in the test's own context and domain.

    Indirect parametrisation chooses the arrangement, or a dict the arrangement and node
    parameters::

        @pytest.mark.parametrize('simulated_arm', ['single', 'multi', 'separate'], indirect=True)
        MULTI_353 = {'arrangement': 'multi', 'planner': {'method': '353'}}
        @pytest.mark.parametrize('simulated_arm', [MULTI_353], indirect=True)

    Without it: 'single'. Closed after the test: no node, thread or process of it is left.
    """
    from .simulated_arm import SimulatedArm

    options = getattr(request, 'param', 'single')
    if isinstance(options, str):
        options = {'arrangement': options}
    arm = SimulatedArm(ros_context, **options)
    try:
        yield arm
    finally:
        arm.close()
