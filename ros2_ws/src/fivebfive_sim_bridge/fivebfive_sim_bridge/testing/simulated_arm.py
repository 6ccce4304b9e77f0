"""The planner and the simulated arm in one process, for a user's launch-free integration tests.

:class:`SimulatedArm` starts the planner node and the bridge in fast mode (``real_time_factor`` 0,
the bridge publishing ``/clock`` and the planner on ``use_sim_time``, so both read the same time),
spins them in one of :data:`ARRANGEMENTS`, and gives a test the calls it needs:
:meth:`~SimulatedArm.execute` (plan, execute, return the execution report),
:meth:`~SimulatedArm.plan`, :meth:`~SimulatedArm.states`, :meth:`~SimulatedArm.wait_until`, and
:attr:`~SimulatedArm.node`, a node of the user's own spun with the planner and the bridge.

The kit's own client (requests, statuses, every ``joint_states`` message) is a node on an
executor and thread of its own, whatever the arrangement: a keep-all subscription to a fast-mode
``joint_states`` must be taken as fast as the bridge publishes, which a ``MultiThreadedExecutor``
shared with the bridge does not do (docs/testing.md, "Arrangements").
"""

import sys
import threading
from dataclasses import dataclass
from typing import Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.node.conversions import to_waypoints_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import STATE_CLIENT_QOS, STATUS_QOS
from fivebfive_planner.ros.spinning import SpinThread, WaitTimeout
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..arrangements import Spinning
from ..bridge_node import SimBridgeNode
from ..conversions import report_from_diagnostics

# The arrangements a test chooses by name, and the ones of fivebfive_sim_bridge.arrangements
# they are.
ARRANGEMENTS = {'single': 'single', 'multi': 'multi-4', 'separate': 'separate'}
# rclpy 7.1.6's MultiThreadedExecutor resubmits tasks its pool has not started in a loop that
# holds the GIL (docs/upstream.md): with a 0.5 ms switch interval the other threads still run.
MULTI_SWITCH_INTERVAL = 0.0005
READY_TIMEOUT = 30.0  # s for the nodes to find each other and the planner to hear the follower
PLANNER_NAME = 'fivebfive_planner'
BRIDGE_NAME = 'fivebfive_sim_bridge'


class RequestRejected(RuntimeError):
    """The planner or the bridge refused a request; the message is its status text.

    Attributes
    ----------
    status : diagnostic_msgs.msg.DiagnosticStatus
        The refusing status.
    """

    def __init__(self, who, status):
        super().__init__(f"the {who} rejected the request: {status.message}")
        self.status = status


@dataclass(frozen=True)
class Plan:
    """A planned request: the trajectory the planner published and its status.

    ``index`` counts the trajectories published on ``planned_trajectory`` (from 0): the bridge
    answers each in that order, so it is also the index of the bridge's answer.
    """

    trajectory: JointTrajectory
    status: DiagnosticStatus
    index: int


@dataclass(frozen=True)
class Execution:
    """How the simulated arm executed one plan: the bridge's execution report.

    Per-joint arrays are in :attr:`joint_names` order; errors in rad, ``duration`` in simulated
    seconds; ``end_time`` when the bridge reported (s, simulated time: the motion's end, or its
    preemption); ``plan`` is the plan executed when :meth:`SimulatedArm.execute` made it, else
    None.
    """

    outcome: str
    rms_error: np.ndarray
    max_error: np.ndarray
    final_error: np.ndarray
    duration: float
    joint_names: tuple
    end_time: float
    status: DiagnosticStatus
    plan: Optional[Plan] = None

    @classmethod
    def from_status(cls, status, stamp, plan=None):
        """The report a bridge's ``<bridge>: execution`` status carries, made at ``stamp`` (ns)."""
        figures = report_from_diagnostics(status)
        prefix = 'rms_error.'
        return cls(
            outcome=figures['outcome'],
            rms_error=figures['rms_error'],
            max_error=figures['max_error'],
            final_error=figures['final_error'],
            duration=figures['duration'],
            joint_names=tuple(
                p.key[len(prefix) :] for p in status.values if p.key.startswith(prefix)
            ),
            end_time=stamp * 1e-9,
            status=status,
            plan=plan,
        )


class _KitClient:
    """The kit's own node: requests and statuses, and every ``joint_states`` message as bytes.

    Spun by an executor of its own in a thread (see the module docstring); callbacks only store.
    """

    def __init__(self, context, namespace, planner_name, bridge_name):
        self.node = rclpy.create_node('fivebfive_kit_client', context=context, namespace=namespace)
        self.planner = PlannerClient(self.node, planner_name)
        self._bridge_name = bridge_name
        self._lock = threading.Lock()
        self.raw_states = []
        self.trajectory_statuses = []  # the bridge's answer to each plan it received
        self.execution_statuses = []  # the bridge's report of each accepted plan
        self.execution_stamps = []  # and when it was made (ns, the bridge's time base)
        self._states = self.node.create_subscription(
            JointState, 'joint_states', self._on_states, STATE_CLIENT_QOS, raw=True
        )
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, STATUS_QOS
        )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(self.node)
        self._spinner = SpinThread(executor, name='fivebfive kit client')

    def _on_states(self, serialized):
        # An executor takes one message per wait, slower than a fast-mode bridge publishes: its
        # keep-all history would fill, and a full in-process reader stops for good. Take the
        # rest of what is there at once (docs/upstream.md).
        self.raw_states.append(serialized)
        handle = self._states.handle
        with handle:
            while (taken := handle.take_message(JointState, True)) is not None:
                self.raw_states.append(taken[0])

    def _on_diagnostics(self, msg):
        for status in msg.status:
            name, _, task = status.name.rpartition(': ')
            if name != self._bridge_name:
                continue
            if task == 'trajectory':
                self.trajectory_statuses.append(status)
            elif task == 'execution':
                self.execution_stamps.append(_nanoseconds(msg.header.stamp))
                self.execution_statuses.append(status)

    def close(self):
        self._spinner.stop()
        self.node.destroy_node()


class SimulatedArm:
    """The planner and the simulated youBot in fast mode, spun as a test arranges them.

    Parameters
    ----------
    context : rclpy.context.Context
        Initialised; the nodes are created in it (the pytest fixture passes its own).
    arrangement : {'single', 'multi', 'separate'}
        One ``SingleThreadedExecutor`` for the planner, the bridge and :attr:`node` (spun by the
        waiting call), one ``MultiThreadedExecutor`` spinning in a thread, or each node in its own
        executor and thread.
    planner, bridge : dict, optional
        Parameter overrides of the planner and bridge nodes (``{'method': '353'}``).
    namespace : str
        Of every node, so several arms share a process (``'/left'``); relative topic names
        resolve in it.

    Raises
    ------
    ValueError
        For an unknown arrangement.
    fivebfive_planner.ros.spinning.WaitTimeout
        When the nodes are not ready within :data:`READY_TIMEOUT`.
    """

    def __init__(self, context, arrangement='single', planner=None, bridge=None, namespace=''):
        if arrangement not in ARRANGEMENTS:
            raise ValueError(
                f"arrangement must be one of {list(ARRANGEMENTS)}, got {arrangement!r}"
            )
        self.arrangement = arrangement
        self._switch_interval = sys.getswitchinterval()
        if arrangement == 'multi':
            sys.setswitchinterval(MULTI_SWITCH_INTERVAL)
        bridge_overrides = {'real_time_factor': 0.0, 'publish_clock': True, **(bridge or {})}
        planner_overrides = {'use_sim_time': True, **(planner or {})}
        self.bridge = SimBridgeNode(
            context=context, namespace=namespace, parameter_overrides=_parameters(bridge_overrides)
        )
        self.planner = PlannerNode(
            context=context,
            namespace=namespace,
            parameter_overrides=_parameters(planner_overrides),
        )
        self.node = rclpy.create_node('fivebfive_kit_user', context=context, namespace=namespace)
        self._client = _KitClient(
            context,
            namespace,
            self.planner.get_fully_qualified_name(),
            self.bridge.get_fully_qualified_name(),
        )
        self._states = []
        self._spinning = Spinning(
            context, ARRANGEMENTS[arrangement], [self.planner, self.bridge, self.node]
        )
        planner_client = self._client.planner
        # A planner without robot parameters takes the arm from the bridge's robot_description.
        self.wait_until(
            lambda: (
                planner_client.alive()
                and planner_client.publisher.get_subscription_count() > 0
                and tuple(self.planner.settings.joint_names) == self.bridge.sim.joint_names
                and _values(planner_client.readiness).get('start_state_source')
                == 'commanded_trajectory'
            ),
            READY_TIMEOUT,
            "the planner's readiness for the bridge's arm, with its commanded_trajectory",
            arrived=lambda: (
                f"readiness {planner_client.readiness.message!r}"
                if planner_client.readiness is not None
                else 'no readiness status'
            ),
        )
        self.joint_names = tuple(self.planner.settings.joint_names)

    def wait_until(self, predicate, timeout, what, arrived=None):
        """Spin as the arrangement needs until ``predicate()`` holds.

        Parameters
        ----------
        predicate : callable
            ``predicate() -> bool``.
        timeout : float
            Wall-clock seconds.
        what : str
            What is awaited, for the error.
        arrived : callable, optional
            ``arrived() -> str``: what did arrive, for the error.

        Raises
        ------
        fivebfive_planner.ros.spinning.WaitTimeout
            Naming ``what`` and what arrived.
        """
        try:
            self._spinning.wait_until(predicate, timeout, what=what)
        except WaitTimeout as error:
            if arrived is None:
                raise
            raise WaitTimeout(f"{error}; arrived: {arrived()}") from None

    def plan(self, times, positions=None, timeout=30.0):
        """Send one request and wait for the planner's answer.

        Parameters
        ----------
        times : array_like, shape (n,), or trajectory_msgs.msg.JointTrajectory
            Waypoint times (s from the request's start), or a whole request.
        positions : array_like, shape (n, dof)
            Waypoint positions (rad or m) in :attr:`joint_names` order; not with a message.
        timeout : float
            Wall-clock seconds for the answer.

        Returns
        -------
        Plan

        Raises
        ------
        RequestRejected
            The planner's ERROR status, its text in the message.
        """
        client = self._client.planner
        request = self._request(times, positions)
        plans_before = len(client.plans)
        number = client.send(request)
        self.wait_until(
            lambda: client.answered(number),
            timeout,
            f"the planner's status of request {number}",
            arrived=lambda: f"{len(client.statuses)} planner statuses of {client.sent} requests",
        )
        status = client.status(number)
        if status.level != DiagnosticStatus.OK:
            raise RequestRejected('planner', status)
        self.wait_until(
            lambda: len(client.plans) > plans_before,
            timeout,
            f"the planned trajectory of request {number}",
            arrived=lambda: f"{len(client.plans) - plans_before} new trajectories",
        )
        return Plan(client.plans[plans_before], status, plans_before)

    def execute(self, times, positions=None, timeout=30.0):
        """Plan one request, execute it on the simulated arm, and return the execution report.

        Takes what :meth:`plan` takes. ``timeout`` (wall-clock s) bounds each wait: the plan,
        the bridge's acceptance, the end of the motion.

        Returns
        -------
        Execution

        Raises
        ------
        RequestRejected
            The planner's or the bridge's refusal, its status text in the message.
        """
        client = self._client
        plan = self.plan(times, positions, timeout)
        self.wait_until(
            lambda: len(client.trajectory_statuses) > plan.index,
            timeout,
            "the bridge's answer to the planned trajectory",
            arrived=lambda: f"bridge answers to {len(client.trajectory_statuses)} trajectories",
        )
        accepted = client.trajectory_statuses[plan.index]
        if accepted.level != DiagnosticStatus.OK:
            raise RequestRejected('bridge', accepted)
        # Every accepted trajectory gets one report, in order: this one's is the n-th, whatever
        # reports of earlier (preempted) plans are still to come.
        reported = sum(
            s.level == DiagnosticStatus.OK for s in client.trajectory_statuses[: plan.index]
        )
        self.wait_until(
            lambda: len(client.execution_statuses) > reported,
            timeout,
            "the bridge's execution report",
            arrived=lambda: f"{len(client.raw_states)} joint states, no report",
        )
        # The report is made when the motion ends: wait for the states up to then too.
        end = client.execution_stamps[reported]
        self.wait_until(
            lambda: self._newest_state_stamp() >= end,
            timeout,
            f"the joint states up to the end of the motion ({end * 1e-9:.3f} s)",
            arrived=lambda: f"joint states up to {self._newest_state_stamp() * 1e-9:.3f} s",
        )
        return Execution.from_status(client.execution_statuses[reported], end, plan)

    def state_time(self):
        """float: the newest received ``joint_states`` stamp (s, simulated time); -inf before."""
        stamp = self._newest_state_stamp()
        return -np.inf if stamp < 0 else stamp * 1e-9

    def _newest_state_stamp(self):
        raw = self._client.raw_states
        if not raw:
            return -1
        return _nanoseconds(deserialize_message(raw[-1], JointState).header.stamp)

    def reports(self):
        """Every execution report the bridge published so far, oldest first (list of Execution)."""
        client = self._client
        count = len(client.execution_stamps)
        return [
            Execution.from_status(status, stamp)
            for status, stamp in zip(client.execution_statuses[:count], client.execution_stamps)
        ]

    def states(self):
        """Every ``joint_states`` message received so far, oldest first (list of JointState)."""
        raw = self._client.raw_states
        for serialized in raw[len(self._states) : len(raw)]:
            self._states.append(deserialize_message(serialized, JointState))
        return list(self._states)

    def _request(self, times, positions):
        if isinstance(times, JointTrajectory):
            if positions is not None:
                raise ValueError("positions must be None when a JointTrajectory is given")
            return times
        times = np.asarray(times, dtype=float)
        positions = np.asarray(positions, dtype=float)
        expected = (times.size, len(self.joint_names))
        if positions.shape != expected:
            raise ValueError(
                f"positions must have shape {expected} (times, joints), got {positions.shape}"
            )
        return to_waypoints_msg(list(self.joint_names), times, positions)

    def close(self):
        """Stop the spinning, destroy every node; the context is the caller's to shut down."""
        self._spinning.close()
        self._client.close()
        for node in (self.node, self.planner, self.bridge):
            node.destroy_node()
        sys.setswitchinterval(self._switch_interval)


def _parameters(overrides):
    return [Parameter(name, value=value) for name, value in overrides.items()]


def _nanoseconds(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _values(status):
    return {} if status is None else {pair.key: pair.value for pair in status.values}
