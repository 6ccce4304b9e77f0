"""The demo's child processes: the planner and bridge nodes' commands and their supervisor.

:class:`ChildProcesses` starts each node as a child process logging to a file, tells when one has
died (with the end of its log) and stops them all; :func:`node_command` and :func:`ros_arguments`
make their command lines.
"""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .errors import DemoError

STOP_TIMEOUT = 5.0  # s a child gets to exit after SIGINT, then after SIGTERM
LOG_TAIL_LINES = 15


class ChildProcesses:
    """The demo's child processes; :meth:`close` stops each (SIGINT, then SIGTERM, then SIGKILL).

    Parameters
    ----------
    log_dir : Path
        Each child's stdout and stderr go to ``<log_dir>/<name>.log``.
    """

    def __init__(self, log_dir):
        self.log_dir = Path(log_dir)
        self._children = {}

    def start(self, name, command):
        """Start ``command`` (a list) as child ``name``, inheriting the environment."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_dir / f"{name}.log", 'wb')
        try:
            process = subprocess.Popen(
                command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
            )
        finally:
            log.close()  # the child holds its own copy
        self._children[name] = process
        return process

    def check_alive(self):
        """Raise DemoError, with the end of its log, if a child has exited."""
        for name, process in self._children.items():
            if process.poll() is not None:
                raise DemoError(
                    f"the {name} process exited with status {process.returncode}:\n"
                    f"{self.log_tail(name)}"
                )

    def log_tail(self, name):
        """The last LOG_TAIL_LINES lines of child ``name``'s log, indented for an error message."""
        path = self.log_dir / f"{name}.log"
        lines = path.read_text(errors='replace').splitlines() if path.exists() else []
        return '\n'.join(f"  | {line}" for line in lines[-LOG_TAIL_LINES:]) or '  | (no output)'

    def close(self):
        """Stop every running child: SIGINT, then SIGTERM, then SIGKILL, STOP_TIMEOUT s apart."""
        running = [process for process in self._children.values() if process.poll() is None]
        for stop in (
            lambda p: p.send_signal(signal.SIGINT),
            lambda p: p.terminate(),
            lambda p: p.kill(),
        ):
            for process in running:
                stop(process)
            deadline = time.monotonic() + STOP_TIMEOUT
            for process in running:
                try:
                    process.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
            running = [process for process in running if process.poll() is None]
            if not running:
                break
        self._children.clear()


def node_command(script, module):
    """The command that runs a node: the venv's console script ``script`` (next to this Python).

    Without that script, ``python -m module``.
    """
    path = Path(sys.executable).parent / script
    return [str(path)] if path.exists() else [sys.executable, '-m', module]


def ros_arguments(namespace, parameters, node_name=None):
    """``--ros-args`` that put a node in ``namespace`` with ``parameters`` (name -> value).

    ``node_name``, when given, renames the node.
    """
    arguments = ['--ros-args', '-r', f'__ns:={namespace}']
    if node_name is not None:
        arguments += ['-r', f'__node:={node_name}']
    for name, value in parameters.items():
        arguments += ['-p', f'{name}:={_yaml_value(value)}']
    return arguments


def _yaml_value(value):
    """A parameter value as ``-p name:=value`` expects it (YAML)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple, np.ndarray)):
        return '[' + ', '.join(repr(float(v)) for v in value) + ']'
    return str(value)
