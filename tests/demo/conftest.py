"""The demo tier's fixture: one quick youBot demo run for every module that reads it."""

import pytest
from demo_runs import quick_demo_run


@pytest.fixture(scope='session')
def quick_demo(tmp_path_factory):
    """The quick demo run (:func:`demo_runs.quick_demo_run`), made once per worker.

    test_demo.py reads its document, figures and processes, test_demo_bag.py its bag: one run
    (processes, executions, figures and bag) serves both. Their tests share one xdist group
    (tests/conftest.py), so that one worker makes it.
    """
    return quick_demo_run(tmp_path_factory.mktemp('demo'))
