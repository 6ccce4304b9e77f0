"""Helpers for launch-free node tests: the package's spin loop, clean-up, a refused start-up."""

import os
import re
import subprocess
import sys
from pathlib import Path

import yaml
from fivebfive_planner.ros.spinning import WaitTimeout, spin_until  # noqa: F401 - the one wait loop


def assert_start_up_refused(executable, parameters, directory, domain_id, problem, timeout=60.0):
    """Start console script ``executable`` with ``parameters`` from a file in ``directory``.

    It must exit with status 1 and print exactly one line, a FATAL one matching ``problem``
    (a regular expression).
    """
    config = Path(directory) / f'{executable}.yaml'
    config.write_text(yaml.safe_dump({'/**': {'ros__parameters': parameters}}))
    process = subprocess.run(
        [str(Path(sys.executable).parent / executable), '--ros-args', '--params-file', config],
        env={**os.environ, 'ROS_DOMAIN_ID': str(domain_id)},
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    output = [line for line in (process.stdout + process.stderr).splitlines() if line.strip()]
    assert process.returncode == 1, output
    assert len(output) == 1, output
    assert '[FATAL]' in output[0] and re.search(problem, output[0]), output[0]


class Closing:
    """Objects with ``close()`` made during a test, closed at its end (newest first)."""

    def __init__(self):
        self._objects = []

    def __call__(self, obj):
        self._objects.append(obj)
        return obj

    def close_all(self):
        while self._objects:
            self._objects.pop().close()
