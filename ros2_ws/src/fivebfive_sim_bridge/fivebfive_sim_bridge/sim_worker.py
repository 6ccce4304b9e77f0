"""The simulator in a worker process that steps, paces and streams its states: no GIL of ours.

Stepping PyBullet is CPU-bound Python that holds the GIL for every step. In the node's process it
would compete for the GIL with every executor thread there, and rclpy's executors need the GIL for
each message: with a joint_states subscriber in the same ``MultiThreadedExecutor``, the pool
threads wait a switch interval per message while the executor re-queues the waiting task
(docs/upstream.md), and both the simulation and the subscriber collapse. :class:`SimWorker` runs
:class:`~fivebfive_sim_bridge.sim.ArmSim` in a child process which steps on its own, keeps the
real-time pace (:class:`~fivebfive_sim_bridge.pacing.Pacer`) and streams the states; a reader
thread in the node's process hands each batch to a callback (which publishes it) and takes the
GIL about once per batch, however many states it holds.

Protocol (``multiprocessing.connection`` over a socket pair, pickled tuples, in order):

* to the worker: ``('configure', factor, steps_per_state)``, ``('consumed', states)`` (flow
  control: the worker runs at most ``MAX_AHEAD`` states ahead of what the node has taken),
  ``('call', name, args)`` and ``('close',)``;
* from the worker: ``('states', StateBatch, Snapshot)`` and ``('reply', status, result,
  Snapshot)``, the latter after every state computed before the call, so what the node publishes
  keeps the order of events.

The child is ``python -m fivebfive_sim_bridge.sim_worker`` with the parent's interpreter and import
path. Not ``multiprocessing.Process``: its spawn and forkserver methods re-run the user's main
script in the child (a script without an ``if __name__ == '__main__'`` guard would break), and fork
copies a process full of DDS threads. Starting it takes about 0.6 s (numpy, scipy, PyBullet). The
worker ignores SIGINT and SIGTERM: the node decides when it ends, after it has published the abort
report (Ctrl-C reaches the whole process group). It exits when the socket closes, so it never
outlives the node's process.
"""

import collections
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from multiprocessing.connection import Connection
from typing import NamedTuple

import numpy as np

from .bridge_robot import RobotSetupError, load_robot
from .pacing import Pacer, start_time_of_stamp

# States the worker may compute beyond those the node has taken: bounds how far the simulation
# runs ahead of what was published (in fast mode; real time is paced anyway).
MAX_AHEAD = 600
# In fast mode the worker sends what it has after this many states or this much wall time. The
# node's reader thread takes the GIL once per batch, and in a busy MultiThreadedExecutor each take
# waits a switch interval: batches of 50 (200 ahead) ran fast mode at 24-32 simulated s per wall s,
# these at 37-45.
FAST_BATCH_STATES = 200
FAST_BATCH_SECONDS = 0.005


class SimulatorError(RuntimeError):
    """The worker failed unexpectedly (its traceback in the message) or is gone."""


class SetupError(ValueError):
    """The simulator could not be made: ``argument`` names the parameter (``'urdf_path'``, ...)."""

    def __init__(self, argument, message):
        super().__init__(message)
        self.argument = argument


class StateBatch(NamedTuple):
    """States measured after consecutive state periods, oldest first.

    Attributes
    ----------
    times : ndarray, shape (k,)
        Simulated time of each state (s).
    clock_ns : ndarray of int64, shape (k,)
        The system clock (the node's clock, ns) when each was due.
    positions, velocities, efforts : ndarray, shape (k, n)
        rad, rad/s, applied N m, of every movable joint (``published_joint_names``: the chain's
        first, then those held still).
    tool_positions : ndarray, shape (k, 3)
        The tip link's origin, m, in the base frame.
    link_origins, link_orientations : ndarray, shapes (k, l, 3) and (k, l, 4)
        Every link's frame in the base frame (m; quaternion x, y, z, w), in ``link_tree``'s order.
    """

    times: np.ndarray
    clock_ns: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    efforts: np.ndarray
    tool_positions: np.ndarray
    link_origins: np.ndarray
    link_orientations: np.ndarray


class Snapshot(NamedTuple):
    """What every message from the worker carries: the simulator after it.

    ``clock_ns`` is the system clock (the node's clock, ns) when it was taken; ``timeline`` the
    command timeline (Samples, from ``time`` on) when ``timeline_version`` changed since the last
    message, else None; ``achieved_factor`` the simulated seconds per wall second since the pace
    was set.
    """

    time: float
    clock_ns: int
    is_executing: bool
    pending_start_time: float
    reports: list
    timeline_version: int
    timeline: object
    achieved_factor: float


class _Call:
    def __init__(self, then):
        self.then, self.done, self.result, self.error = then, threading.Event(), None, None


class SimWorker:
    """A :class:`~fivebfive_sim_bridge.sim.ArmSim` stepping in a worker process.

    Parameters
    ----------
    on_states : callable
        ``on_states(batch, snapshot)``, called in the reader thread for every batch, in order;
        when it returns the states count as taken (flow control).
    on_failure : callable, optional
        ``on_failure(error)``, called in the reader thread if the worker dies (not on
        :meth:`close`); every request then raises :class:`SimulatorError`.
    robot : mapping, optional
        :func:`~fivebfive_sim_bridge.bridge_robot.load_robot`'s arguments (``urdf_path``,
        ``robot_description``, ``tip_link``, ``joint_limits_file``); default: the youBot.
    time_step : float, optional
    initial_positions : array_like, shape (dof,), optional
    rules : mapping, optional
        :meth:`~fivebfive_sim_bridge.sim.ArmSim.update_rules` changes applied before the reset.

    Raises
    ------
    SetupError
        What ``load_robot`` or ``ArmSim`` raises for these arguments, naming the parameter.

    Notes
    -----
    The worker holds still until :meth:`configure` sets its pace. Attributes such as :attr:`time`
    are those of the last message read. Requests may come from any thread; their replies are
    handled in stream order by the reader thread. Use as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        on_states,
        robot=None,
        time_step=None,
        initial_positions=None,
        rules=None,
        on_failure=None,
    ):
        ours, theirs = socket.socketpair()
        with theirs:
            self._process = subprocess.Popen(
                [sys.executable, '-m', __name__, str(theirs.fileno())],
                pass_fds=(theirs.fileno(),),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,  # PyBullet's banner; errors come over the socket
                env={**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)},
            )
        self._connection = Connection(ours.detach())
        self._on_states, self._on_failure = on_states, on_failure
        self._send_lock = threading.Lock()
        self._calls = collections.deque()
        self._reports, self._timeline, self._closed = [], None, False
        self.achieved_factor = float('nan')
        try:
            self._connection.send(
                (dict(robot or {}), time_step, initial_positions, dict(rules or {}))
            )
            message = self._receive()
            if message[0] == 'setup-error':
                raise SetupError(*message[1])
            _, description, snapshot = message
        except BaseException:
            self._stop_process()
            raise
        for name, value in description.items():
            setattr(self, name, value)
        self._apply(snapshot)
        self._reader = threading.Thread(
            target=self._read, name='fivebfive_sim_bridge simulator reader', daemon=True
        )
        self._reader.start()

    # -- requests --------------------------------------------------------------------------------
    def configure(self, factor, steps_per_state):
        """Run ``steps_per_state`` control steps per state, at ``factor`` (0: flat out)."""
        self._send(('configure', float(factor), int(steps_per_state)))

    def call(self, name, *args, then=None):
        """Run a simulator operation in the worker; return its result or raise its error.

        ``then(result, error)`` runs in the reader thread, in stream order, before the next message
        is handled (so its publications come in the order of events). Operations: ``follow``
        (samples, stamp, stamp base), ``abort``, ``update_rules`` (changes), ``commanded_state``,
        ``states`` (present state now, as a one-state batch).
        """
        request = _Call(then)
        with self._send_lock:
            if self._closed:
                raise SimulatorError("the simulator worker is closed")
            self._calls.append(request)
            self._connection.send(('call', name, args))
        request.done.wait()
        if request.error is not None:
            raise request.error
        return request.result

    def update_rules(self, **changes):
        """Change the worker's acceptance rules (``AcceptanceRules`` field names)."""
        self.rules = self.call('update_rules', changes)

    @property
    def start_tolerance(self):
        """float: rad, of :attr:`rules`."""
        return self.rules.start_tolerance

    @property
    def start_velocity_tolerance(self):
        """float: rad/s, of :attr:`rules`."""
        return self.rules.start_velocity_tolerance

    def commanded_state(self):
        """State, fields shape (dof,): what the controller tracks now."""
        return self.call('commanded_state')

    def take_reports(self):
        """Execution reports since the last call, oldest first."""
        reports, self._reports = self._reports, []
        return reports

    def command_timeline(self):
        """Samples: the command from :attr:`time` on, as of the last message."""
        return self._timeline

    # -- the reader thread -----------------------------------------------------------------------
    def _read(self):
        while True:
            try:
                message = self._receive()
            except SimulatorError as error:
                self._fail_calls(error)
                if self._on_failure is not None:
                    self._on_failure(error)
                return
            kind = message[0]
            if kind == 'states':
                _, batch, snapshot = message
                self._apply(snapshot)
                self._on_states(batch, snapshot)
                self._send(('consumed', len(batch.times)), quiet=True)
            elif kind == 'reply':
                _, status, result, snapshot = message
                self._apply(snapshot)
                request = self._calls.popleft()
                if status == 'ok':
                    request.result = result
                else:
                    request.error = (
                        ValueError(result)
                        if status == 'value-error'
                        else SimulatorError(f"the simulator worker failed:\n{result}")
                    )
                try:
                    if request.then is not None:
                        request.then(request.result, request.error)
                except Exception as error:  # noqa: BLE001 - the caller gets it
                    request.error = request.error or error
                finally:
                    request.done.set()
            elif kind == 'closed':
                self._fail_calls(SimulatorError("the simulator worker is closed"))
                return

    def _receive(self):
        try:
            return self._connection.recv()
        except (EOFError, OSError) as error:
            try:
                code = self._process.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                code = None
            raise SimulatorError(
                f"the simulator worker is gone (exit code {code}): {error!r}"
            ) from error

    def _fail_calls(self, error):
        with self._send_lock:
            self._closed = True
            calls, self._calls = list(self._calls), collections.deque()
        for request in calls:
            request.error = error
            request.done.set()

    def _apply(self, snapshot):
        self.last_snapshot = snapshot
        self.time, self.is_executing = snapshot.time, snapshot.is_executing
        self.pending_start_time = snapshot.pending_start_time
        self._reports.extend(snapshot.reports)
        self.timeline_version = snapshot.timeline_version
        if snapshot.timeline is not None:
            self._timeline = snapshot.timeline
        self.achieved_factor = snapshot.achieved_factor

    def _send(self, message, quiet=False):
        with self._send_lock:
            if self._closed:
                if quiet:
                    return
                raise SimulatorError("the simulator worker is closed")
            try:
                self._connection.send(message)
            except OSError as error:
                if not quiet:
                    raise SimulatorError(f"the simulator worker is gone: {error!r}") from error

    # -- ending ----------------------------------------------------------------------------------
    def close(self):
        """End the worker and the reader thread (idempotent; not from ``on_states``)."""
        with self._send_lock:
            if not self._closed:
                try:
                    self._connection.send(('close',))
                except OSError:
                    pass
        if self._reader.is_alive() and self._reader is not threading.current_thread():
            self._reader.join(timeout=10.0)
        self._stop_process()

    def _stop_process(self):
        self._closed = True
        try:
            self._process.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        self._connection.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# -- the worker's side ---------------------------------------------------------------------------
class _Worker:
    """The child process's loop: requests first, then the next state when it is due."""

    def __init__(self, sim, connection):
        self.sim, self.connection = sim, connection
        self.pacer = Pacer()
        self.factor, self.steps_per_state = None, 1  # no pace yet: hold still
        self.ahead = 0  # states sent and not yet taken by the node
        self.rows, self.batch_started = [], 0.0
        self.sent_version = None

    def run(self):
        while True:
            timeout = self._seconds_until_next_state()
            if self.connection.poll(timeout):
                try:
                    message = self.connection.recv()
                except (EOFError, OSError):
                    return
                if not self._handle(message):
                    return
            elif timeout is not None:
                self._advance()

    def _seconds_until_next_state(self):
        """None: wait for a message; 0: step now; else the wall seconds until the next is due."""
        if self.factor is None or self.ahead + len(self.rows) >= MAX_AHEAD:
            if self.rows:
                self._flush()
            return None
        if self.factor == 0:
            return 0.0
        return self.pacer.delay(self.sim.time + self.steps_per_state * self.sim.time_step)

    def _advance(self):
        sim = self.sim
        sim.step(self.steps_per_state)
        self.rows.append([sim.time, time.time_ns(), *sim.measure()])
        if len(self.rows) == 1:
            self.batch_started = time.monotonic()
        if (
            self.factor != 0
            or len(self.rows) >= FAST_BATCH_STATES
            or time.monotonic() - self.batch_started >= FAST_BATCH_SECONDS
            or sim.timeline_version != self.sent_version
        ):
            self._flush()

    def _flush(self):
        table = np.array(self.rows)
        n = len(self.sim.published_joint_names)
        links = table[:, 5 + 3 * n :].reshape(len(table), -1, 7)
        batch = StateBatch(
            table[:, 0],
            table[:, 1].astype(np.int64),
            *(table[:, 2 + k * n : 2 + (k + 1) * n] for k in range(3)),
            table[:, 2 + 3 * n : 5 + 3 * n],
            links[:, :, :3],
            links[:, :, 3:],
        )
        self.ahead += len(self.rows)
        self.rows = []
        self.connection.send(('states', batch, self._snapshot()))

    def _snapshot(self):
        sim, version = self.sim, self.sim.timeline_version
        changed = version != self.sent_version
        self.sent_version = version
        return Snapshot(
            sim.time,
            time.time_ns(),
            sim.is_executing,
            sim.pending_start_time,
            sim.take_reports(),
            version,
            sim.command_timeline() if changed else None,
            self.pacer.achieved_factor(sim.time),
        )

    def _handle(self, message):
        kind = message[0]
        if kind == 'close':
            self.connection.send(('closed',))
            return False
        if kind == 'consumed':
            self.ahead -= message[1]
        elif kind == 'configure':
            self.factor, self.steps_per_state = message[1], message[2]
            self.pacer.restart(self.sim.time, self.factor)
        elif kind == 'call':
            if self.rows:
                self._flush()  # what happened before the call is published before its reply
            _, name, args = message
            try:
                status, result = 'ok', getattr(self, f'_call_{name}')(*args)
            except ValueError as error:
                status, result = 'value-error', str(error)
            except Exception as error:  # noqa: BLE001 - sent to the node
                status, result = 'error', ''.join(traceback.format_exception(error))
            self.connection.send(('reply', status, result, self._snapshot()))
        return True

    # Operations the node may call.
    def _call_follow(self, samples, stamp, publish_clock, max_duration):
        sim = self.sim
        start = start_time_of_stamp(
            stamp,
            float(samples.times[-1]),
            sim.time,
            round(sim.time * 1e9) if publish_clock else (time.time_ns() if self.factor else None),
            1.0 if publish_clock else self.factor,
            self.steps_per_state * sim.time_step,
            max_duration,
        )
        sim.follow(*samples, start_time=start)
        return start

    def _call_abort(self):
        self.sim.abort()

    def _call_update_rules(self, changes):
        self.sim.update_rules(**changes)
        return self.sim.rules

    def _call_commanded_state(self):
        return self.sim.commanded_state()

    def _call_states(self):
        self.rows.append([self.sim.time, time.time_ns(), *self.sim.measure()])
        self._flush()


def _describe(sim):
    return {
        'joint_names': sim.joint_names,
        'published_joint_names': sim.published_joint_names,
        'link_tree': sim.link_tree,
        'time_step': sim.time_step,
        'urdf_path': sim.urdf_path,
        'position_lower': sim.position_lower,
        'position_upper': sim.position_upper,
        'max_velocity': sim.max_velocity,
        'max_effort': sim.max_effort,
        'rules': sim.rules,
    }


def serve(connection):
    """The worker process: build the simulator, then run :class:`_Worker` until close or EOF."""
    try:
        robot, time_step, initial_positions, rules = connection.recv()
    except (EOFError, OSError):
        return
    try:
        robot = load_robot(**robot)
    except RobotSetupError as error:
        connection.send(('setup-error', (error.parameter, str(error))))
        return
    # PyBullet is imported here only: the node's process loads none of it (nor prints its banner).
    from .sim import ArmSim

    try:
        sim = ArmSim(robot, *(() if time_step is None else (time_step,)))
    except (ValueError, OSError) as error:  # PyBullet cannot load it
        parameter = 'robot_description' if robot.urdf_path is None else 'urdf_path'
        connection.send(('setup-error', (parameter, str(error))))
        return
    with sim:
        try:
            sim.update_rules(**rules)
            sim.reset(initial_positions)
        except ValueError as error:
            connection.send(('setup-error', ('initial_positions', str(error))))
            return
        worker = _Worker(sim, connection)
        connection.send(('ready', _describe(sim), worker._snapshot()))
        worker.run()


if __name__ == '__main__':
    # The node decides when the worker ends (after publishing the abort report).
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, signal.SIG_IGN)
    # Served by the imported module, so that messages pickle its classes under their real name.
    from fivebfive_sim_bridge.sim_worker import serve as serve_imported

    serve_imported(Connection(int(sys.argv[1])))
