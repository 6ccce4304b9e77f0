"""Checks of the built image, run inside it as its default user by ``docker/test.sh``.

    python check_image.py REQUIREMENTS_TXT

Passes when the process runs as a non-root user, DDS discovery defaults to LOCALHOST, no compiler
is on PATH, and every distribution pip installed has exactly the version the lock file pins (the
two project packages aside). Prints one line per check; exit status 1 on the first failure.
"""

import os
import re
import shutil
import sys
from importlib.metadata import distributions

COMPILERS = ('cc', 'gcc', 'g++', 'c++', 'clang', 'ld', 'make')
PROJECT = {'fivebfive_planner', 'fivebfive_sim_bridge'}
# Installed by venv/ensurepip or pip itself, not resolved from the lock file.
BOOTSTRAP = {'pip', 'setuptools', 'wheel'}


def canonical(name):
    """The normalised form of a distribution name: lower case, runs of ``-_.`` as one ``-``."""
    return re.sub(r'[-_.]+', '-', name).lower()


def read_pins(path):
    """The ``name==version`` pins of a requirements file: canonical name -> version."""
    pins = {}
    with open(path, encoding='utf-8') as lock:
        for line in lock:
            line = line.split('#', 1)[0].strip()
            if line:
                name, version = line.split('==')
                pins[canonical(name)] = version
    return pins


def main():
    """Run every check of the image; return the exit status (1 if any check failed)."""
    failures = []

    def check(ok, message):
        print(f"{'ok  ' if ok else 'FAIL'} {message}")
        if not ok:
            failures.append(message)

    uid = os.getuid()
    check(uid != 0, f'runs as uid {uid} (non-root)')
    discovery = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
    check(discovery == 'LOCALHOST', f'ROS_AUTOMATIC_DISCOVERY_RANGE defaults to {discovery}')
    found = {name: shutil.which(name) for name in COMPILERS if shutil.which(name)}
    check(
        not found,
        f'no compiler or build tool on PATH (looked for {", ".join(COMPILERS)}; found {found})',
    )

    pins = read_pins(sys.argv[1])
    installed = {
        canonical(d.metadata['Name']): d.version
        for d in distributions()
        if (d.read_text('INSTALLER') or '').strip() == 'pip'
    }
    unpinned = {
        name: version
        for name, version in installed.items()
        if name not in BOOTSTRAP | {canonical(p) for p in PROJECT} and pins.get(name) != version
    }
    check(
        not unpinned,
        f'{len(installed)} distributions installed, each at its requirements.txt pin '
        f'(mismatched or unpinned: {unpinned})',
    )
    check(
        all(canonical(p) in installed for p in PROJECT),
        f'project packages installed: {sorted(PROJECT)}',
    )
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
