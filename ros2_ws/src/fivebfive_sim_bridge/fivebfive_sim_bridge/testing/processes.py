"""Processes a test starts (console scripts, Python snippets) and the probe node talking to them.

A launch-free process test starts the installed console scripts (``planner_node``,
``bridge_node``) on its context's domain, talks to them from a node spun in the test's thread, and
ends them. :class:`ProcessProbe` does each of those once; its waits check at every turn that the
processes it started are still running, and what they printed is in the test's report when the
test fails.
"""

import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import rclpy
import yaml
from fivebfive_planner.ros.spinning import spin_for, spin_until
from rclpy.executors import SingleThreadedExecutor

# s a process gets to end by itself (after a stop signal) before it is killed.
END_TIMEOUT = 15.0


class ChildProcess:
    """One process a test started; its standard output and error, merged, read as they come.

    A thread reads the output line by line from the start, so a chatty process never blocks on a
    full pipe and a test can wait for a line it prints (:meth:`printed`).

    Parameters
    ----------
    command : list of str
        The program and its arguments.
    domain_id : int
        Its ``ROS_DOMAIN_ID``; the rest of the environment is this process's.
    name : str
        What the process is called in messages.
    """

    def __init__(self, command, domain_id, name):
        self.name = name
        self.process = subprocess.Popen(
            command,
            env={**os.environ, 'ROS_DOMAIN_ID': str(domain_id)},
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self._lines = []
        self._finished = False
        self._reader = threading.Thread(target=self._read, name=f'{name} output', daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.process.stdout:
            self._lines.append(line)

    @property
    def returncode(self):
        """The exit status, ``None`` while running (negative: killed by that signal)."""
        return self.process.poll()

    def printed(self):
        """str: what the process has printed so far."""
        return ''.join(self._lines)

    def check_running(self):
        """Raise ``AssertionError`` with the process's output if it ended before it was told to.

        A process that :meth:`finish` (or :meth:`stop`) has ended is not checked any more.
        """
        if not self._finished and self.process.poll() is not None:
            raise AssertionError(
                f"{self.name} exited with status {self.process.returncode}:\n{self.finish()}"
            )

    def stop(self, stop_signal=signal.SIGINT, timeout=END_TIMEOUT):
        """Send ``stop_signal`` and :meth:`finish`: str, everything the process printed."""
        if self.process.poll() is None:
            self.process.send_signal(stop_signal)
        return self.finish(timeout)

    def finish(self, timeout=END_TIMEOUT):
        """Wait up to ``timeout`` s for the process to end, then kill it.

        Returns
        -------
        str
            Everything the process printed (up to ``timeout`` s more for the last of it, which
            a child process of its own may still hold).
        """
        self._finished = True
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self._reader.join(END_TIMEOUT)
        return self.printed()


class ProcessProbe:
    """A probe node spun in the caller's thread, and the processes it started on its domain.

    Parameters
    ----------
    context : rclpy.context.Context
        Initialised; the probe's node lives in it and the processes join its domain.
    name : str
        The probe node's name.
    """

    def __init__(self, context, name='probe'):
        self.domain_id = context.get_domain_id()
        self.node = rclpy.create_node(name, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.processes = []

    def start(self, executable, *ros_arguments):
        """Start a console script of this environment, ``executable --ros-args *ros_arguments``.

        Parameters
        ----------
        executable : str
            Its name beside this interpreter (``planner_node``, ``bridge_node``, ...).
        *ros_arguments : str
            ROS arguments: ``'-p', 'name:=value'``, ``'-r', '__ns:=/arm'``, ``'--params-file', f``.

        Returns
        -------
        ChildProcess
        """
        command = [str(Path(sys.executable).parent / executable)]
        if ros_arguments:
            command += ['--ros-args', *ros_arguments]
        return self._start(command, executable)

    def start_python(self, *arguments):
        """Start this interpreter with ``arguments`` (``'-c', source`` or ``'-m', module``).

        Returns
        -------
        ChildProcess
        """
        words = ' '.join(arguments).split()  # a source's lines on one line, for messages
        return self._start([sys.executable, *arguments], f"python {' '.join(words)[:60]}")

    def _start(self, command, name):
        child = ChildProcess(command, self.domain_id, name)
        self.processes.append(child)
        return child

    def check_running(self):
        """Raise ``AssertionError`` if a started process ended before the test ended it."""
        for child in self.processes:
            child.check_running()

    def spin_until(self, predicate, timeout, what='the condition'):
        """Spin the probe until ``predicate()`` holds; the processes must keep running meanwhile.

        Raises
        ------
        fivebfive_planner.ros.spinning.WaitTimeout
            When ``predicate()`` is still false after ``timeout`` s.
        AssertionError
            When a started process ended meanwhile (with what it printed).
        """
        spin_until(self.executor, predicate, timeout, what=what, check=self.check_running)

    def spin_for(self, duration):
        """Spin the probe for ``duration`` wall-clock seconds, whatever happens."""
        spin_for(self.executor, duration)

    def close(self):
        """Destroy the probe, stop every process still running, and print what each printed.

        A process still running gets SIGTERM (then SIGKILL after :data:`END_TIMEOUT`). The print
        lands in the test's report: pytest shows the captured output of a failing test.
        """
        self.executor.shutdown()
        self.node.destroy_node()
        for child in self.processes:
            output = child.stop(signal.SIGTERM)
            print(f"--- {child.name} (exit status {child.returncode}) printed:\n{output}")


def assert_start_up_refused(executable, parameters, directory, domain_id, problem, timeout=60.0):
    """Start console script ``executable`` with ``parameters`` from a file in ``directory``.

    It must exit with status 1 and print exactly one line, a FATAL one matching ``problem``
    (a regular expression): how a node refuses a bad configuration.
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
