"""The bridge tier's fixture: bridge harnesses closed after the test."""

import pytest
from bridge_harness import Harness


@pytest.fixture
def harness_factory(ros_context, closing):
    """``harness_factory(overrides=None, extra_nodes=())``: a started :class:`Harness`."""
    return lambda **kwargs: closing(Harness(ros_context, **kwargs))
