"""The numbered examples run as users run them, each in a process of its own.

``01_publish_waypoints.py`` talks to a running planner: tests/planner/test_planner_node.py runs it
against one.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[2] / 'examples'
TIMEOUT = 240.0  # s for one example on a loaded machine


def run(arguments, domain_id):
    """Run a command in a private domain; its exit status and output."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain_id)}
    done = subprocess.run(
        arguments, env=env, capture_output=True, text=True, timeout=TIMEOUT, cwd=EXAMPLES.parent
    )
    return done.returncode, done.stdout + done.stderr


def test_replan_while_moving_preempts_the_first_motion_and_completes_the_second(ros_context):
    status, output = run(
        [sys.executable, str(EXAMPLES / '02_replan_while_moving.py')], ros_context.get_domain_id()
    )
    assert status == 0, output
    assert re.search(r"first motion: preempted after \d+\.\d+ s", output), output
    assert re.search(r"second motion: completed in 3\.000 s", output), output
    assert 'Traceback' not in output


def test_two_arms_both_complete_from_their_own_poses(ros_context):
    status, output = run(
        [sys.executable, str(EXAMPLES / '03_two_arms.py')], ros_context.get_domain_id()
    )
    assert status == 0, output
    assert re.search(
        r"left: completed in 3\.000 s.*at \[0\.5, 1\.821, -0\.35, 1\.871, 0\.4\]", output
    )
    assert re.search(
        r"right: completed in 3\.000 s.*at \[-0\.5, 1\.321, 0\.35, 1\.271, -0\.4\]", output
    )


def test_the_example_test_file_passes_in_every_arrangement(ros_context):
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
    )
    assert status == 0, output
    assert re.search(r"\b4 passed\b", output), output
