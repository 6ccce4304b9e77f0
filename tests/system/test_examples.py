"""The numbered examples run as users run them, each in a process of its own.

``01_publish_waypoints.py`` talks to a running planner: tests/planner/test_planner_node.py runs it
against one. Examples 2 and 3 run side by side, each in a test domain of its own: example 2 moves
in real time, waiting most of its run, while example 3 works.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from fivebfive_sim_bridge.testing.plugin import DOMAIN_IDS_KEY

pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[2] / 'examples'
TIMEOUT = 240.0  # s for one example on a loaded machine


class Run:
    """A command started in a private domain, its output (merged) to a file."""

    def __init__(self, arguments, domain_id, log):
        self._log = log
        with open(log, 'w') as output:
            self.process = subprocess.Popen(
                arguments,
                env={**os.environ, 'ROS_DOMAIN_ID': str(domain_id)},
                stdout=output,
                stderr=subprocess.STDOUT,
                cwd=EXAMPLES.parent,
            )

    def result(self):
        """Its exit status and output, once it has ended (killed after TIMEOUT s)."""
        try:
            self.process.wait(TIMEOUT)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        return self.process.returncode, self._log.read_text()


def run(arguments, domain_id, log):
    """Run a command in a private domain; its exit status and output."""
    return Run(arguments, domain_id, log).result()


@pytest.fixture(scope='module')
def side_by_side(request, tmp_path_factory):
    """Examples 2 and 3 started together: ``side_by_side[script]`` is its :class:`Run`."""
    domain_ids = request.config.stash[DOMAIN_IDS_KEY]
    logs = tmp_path_factory.mktemp('examples')
    runs = {
        script: Run([sys.executable, str(EXAMPLES / script)], domain_ids.next(), logs / script)
        for script in ('02_replan_while_moving.py', '03_two_arms.py')
    }
    try:
        yield runs
    finally:
        for each in runs.values():
            each.result()


def test_replan_while_moving_preempts_the_first_motion_and_completes_the_second(side_by_side):
    status, output = side_by_side['02_replan_while_moving.py'].result()
    assert status == 0, output
    assert re.search(r"first motion: preempted after \d+\.\d+ s", output), output
    assert re.search(r"second motion: completed in 3\.000 s", output), output
    assert 'Traceback' not in output


def test_two_arms_both_complete_from_their_own_poses(side_by_side):
    status, output = side_by_side['03_two_arms.py'].result()
    assert status == 0, output
    assert re.search(
        r"left: completed in 3\.000 s.*at \[0\.5, 1\.821, -0\.35, 1\.871, 0\.4\]", output
    )
    assert re.search(
        r"right: completed in 3\.000 s.*at \[-0\.5, 1\.321, 0\.35, 1\.271, -0\.4\]", output
    )


def test_the_example_test_file_passes_in_every_arrangement(ros_context, tmp_path):
    status, output = run(
        [
            sys.executable,
            '-m',
            'pytest',
            '-q',
            '-p',
            'no:cacheprovider',
            '--rootdir',
            str(EXAMPLES),
            '-c',
            os.devnull,
            str(EXAMPLES / '04_test_my_node.py'),
        ],
        ros_context.get_domain_id(),
        tmp_path / 'pytest.log',
    )
    assert status == 0, output
    assert re.search(r"\b4 passed\b", output), output
