"""The demo's ROS side: a client node that records what the nodes publish and sets parameters.

:class:`Client` is a node in its own rclpy context. It records ``planned_trajectory``,
``joint_states``, ``tool_position`` and the ``/diagnostics`` statuses it is told to watch, waits
for them (:func:`fivebfive_planner.ros.spinning.spin_until`, checking child processes are alive)
and sets parameters through the nodes' parameter services. A :class:`Recording` is what it saw
during one execution. Its subscriptions take the serialized bytes (``raw=True``) and deserialize
them, so that a :class:`~.bag.BagRecorder`, when given, stores every message as it crossed DDS
(``waypoints`` and ``/clock`` too).

It spins with rclpy's ``EventsExecutor`` (experimental in Jazzy): in fast mode the bridge
publishes three streams many times faster than real time, a keep-all reader that cannot keep up
holds the bridge back (docs/bridge.md), and the ``EventsExecutor`` takes a message several times
faster than a ``SingleThreadedExecutor``. Its callbacks take the message only: the pinned rclpy's
``EventsExecutor`` fails on callbacks that also take the message info, as the planner's
``waypoints`` subscription does, so the project's nodes are not run under it (docs/upstream.md).
"""

import contextlib
import sys
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from fivebfive_planner.node.conversions import seconds
from fivebfive_planner.ros.qos import COMMAND_QOS, REQUEST_QOS, STATE_CLIENT_QOS
from fivebfive_planner.ros.spinning import WaitTimeout, spin_until
from geometry_msgs.msg import PointStamped
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .errors import DemoError, ReplyTimeout

REPLY_TIMEOUT = 30.0  # s for a plan, a parameter change or a bridge decision
SPIN_STEP = 0.02  # s: the longest the client waits for one callback


@dataclass
class Recording:
    """What the client saw during one execution; times are simulated seconds from its start."""

    plan_times: np.ndarray = None
    plan_positions: np.ndarray = None
    state_times: np.ndarray = None
    state_positions: np.ndarray = None
    state_efforts: np.ndarray = None
    tool_positions: np.ndarray = None


def _events_executor(context):
    """An ``EventsExecutor``; it enables ``faulthandler`` on ``sys.stderr``, which needs a file.

    A workaround of the pinned rclpy, listed in docs/upstream.md.

    A caller that redirected ``sys.stderr`` to a buffer (``contextlib.redirect_stderr``) would
    otherwise get ``io.UnsupportedOperation: fileno``: the process's own stderr takes the dumps.
    """
    try:
        sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        with contextlib.redirect_stderr(sys.__stderr__):
            return EventsExecutor(context=context)
    return EventsExecutor(context=context)


class Client:
    """The demo's ROS side.

    A node in its own context that drives the planner and bridge processes.
    """

    def __init__(self, namespace, children, recorder=None):
        self._children = children
        self._namespace = namespace
        self._recorder = recorder
        self._context = Context()
        # The demo's own SIGTERM handler (and Python's SIGINT) must stay in charge of stopping:
        # rclpy's handlers would shut this context down under the running client and swallow the
        # signal.
        rclpy.init(context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(
            'fivebfive_demo',
            namespace=namespace,
            context=self._context,
            start_parameter_services=False,
        )
        self._executor = _events_executor(self._context)
        self._executor.add_node(self.node)
        # State streams arrive many times faster than real time in fast mode: keep all, so a client
        # that falls behind holds the bridge back instead of losing states (a keep-last history of
        # 5000 lost 240 joint_states of a run in CI).
        stream_qos = STATE_CLIENT_QOS
        self.waypoints = self.node.create_publisher(JointTrajectory, 'waypoints', REQUEST_QOS)
        self._requests_sent = 0  # the writer's publication sequence number of the last request
        self.trajectory = self.node.create_publisher(
            JointTrajectory, 'planned_trajectory', COMMAND_QOS
        )
        self.plans, self.states, self.tools, self.statuses = [], [], [], []
        for msg_type, topic, callback, qos in (
            (JointTrajectory, 'planned_trajectory', self._on_plan, COMMAND_QOS),
            (JointState, 'joint_states', self._on_state, stream_qos),
            (PointStamped, 'tool_position', self._on_tool, stream_qos),
            (DiagnosticArray, '/diagnostics', self._on_diagnostics, COMMAND_QOS),
        ):
            self.node.create_subscription(msg_type, topic, callback, qos, raw=True)
        if recorder is not None:
            # Only for the bag: what the client itself sent, and simulated time.
            self.node.create_subscription(
                JointTrajectory, 'waypoints', self._on_waypoints, COMMAND_QOS, raw=True
            )
            self.node.create_subscription(Clock, '/clock', self._on_clock, stream_qos, raw=True)
        self._parameter_clients = {}
        self.status_names = set()
        # The bridge stamps in simulated time: the newest stamp received from it (states, tools,
        # the statuses named here). Its answer to a request sent now is stamped at or after it.
        self.simulated_status_names = set()
        self.simulated_time = 0.0

    # -- receiving -------------------------------------------------------------------------------
    def _record(self, topic, data):
        if self._recorder is not None:
            self._recorder.record(topic, data, self.simulated_time)

    def _on_plan(self, data):
        self.plans.append(deserialize_message(data, JointTrajectory))
        self._record('planned_trajectory', data)

    def _on_state(self, data):
        msg = deserialize_message(data, JointState)
        stamp = seconds(msg.header.stamp)
        self.states.append((stamp, list(msg.name), np.array(msg.position), np.array(msg.effort)))
        self.simulated_time = max(self.simulated_time, stamp)
        if self._recorder is not None:
            self._recorder.record_joint_state(data, self.simulated_time, msg)

    def _on_tool(self, data):
        msg = deserialize_message(data, PointStamped)
        stamp = seconds(msg.header.stamp)
        self.tools.append((stamp, (msg.point.x, msg.point.y, msg.point.z)))
        self.simulated_time = max(self.simulated_time, stamp)
        self._record('tool_position', data)

    def _on_diagnostics(self, data):
        msg = deserialize_message(data, DiagnosticArray)
        stamp = seconds(msg.header.stamp)
        for status in msg.status:
            if status.name in self.status_names:
                self.statuses.append((stamp, status))
                if status.name in self.simulated_status_names:
                    self.simulated_time = max(self.simulated_time, stamp)
        self._record('/diagnostics', data)

    def _on_waypoints(self, data):
        self._record('waypoints', data)

    def _on_clock(self, data):
        # Recorded only: /clock is global, another demo's bridge on the domain may publish it too,
        # so simulated time comes from this run's own states and statuses alone.
        self._record('/clock', data)

    def wait_for(self, predicate, timeout, what):
        """Spin until ``predicate()`` is true.

        Raises ReplyTimeout after ``timeout`` s, DemoError when a child dies.
        """
        try:
            spin_until(
                self._executor,
                predicate,
                timeout,
                what=what,
                step=SPIN_STEP,
                check=self._children.check_alive,
            )
        except WaitTimeout:
            raise ReplyTimeout(f"timed out after {timeout:.0f} s waiting for {what}") from None

    def take_status(self, name, since, timeout=REPLY_TIMEOUT, what=None):
        """Spin until a status named ``name`` stamped at or after ``since`` arrives.

        Removes and returns the oldest such ``(stamp, status)``. Statuses of other names stay
        (topics from different nodes may arrive in any order); older ones of this name are answers
        to earlier requests.
        """

        def found():
            return next(
                (
                    i
                    for i, (stamp, status) in enumerate(self.statuses)
                    if status.name == name and stamp >= since
                ),
                None,
            )

        self.wait_for(
            lambda: found() is not None, timeout, what or f"a /diagnostics status {name!r}"
        )
        return self.statuses.pop(found())

    def request(self, msg):
        """Publish one ``waypoints`` request; returns its publication number.

        The planner's status names the request by that number (``publication_sequence_number``):
        its stamps are on the planner's clock, simulated time in the demo, which is no order to
        match them by.
        """
        self.waypoints.publish(msg)
        self._requests_sent += 1
        return self._requests_sent

    def take_answer(self, name, number, timeout=REPLY_TIMEOUT):
        """Spin until the status named ``name`` that answers request ``number`` arrives.

        Removes and returns it as ``(stamp, status)``; answers to other requests stay.
        """

        def found():
            return next(
                (
                    i
                    for i, (_, status) in enumerate(self.statuses)
                    if status.name == name and _answers(status, number)
                ),
                None,
            )

        self.wait_for(
            lambda: found() is not None, timeout, f"the {name!r} status of request {number}"
        )
        return self.statuses.pop(found())

    def wait_past(self, stamp):
        """Spin until joint_states and tool_position stamped after ``stamp`` arrive.

        Then all earlier ones are in.
        """
        self.wait_for(
            lambda: (
                self.states
                and self.states[-1][0] > stamp
                and self.tools
                and self.tools[-1][0] > stamp
            ),
            REPLY_TIMEOUT,
            "the bridge's state after the motion",
        )

    # -- commanding ------------------------------------------------------------------------------
    def set_parameters(self, node_name, values):
        """Set parameters of ``node_name`` (in the demo's namespace) atomically.

        Raises DemoError on refusal.
        """
        client = self._parameter_clients.get(node_name)
        if client is None:
            client = self.node.create_client(
                SetParametersAtomically, f"{self._namespace}/{node_name}/set_parameters_atomically"
            )
            self._parameter_clients[node_name] = client
        self.wait_for(client.service_is_ready, REPLY_TIMEOUT, f"{node_name}'s parameter service")
        request = SetParametersAtomically.Request(
            parameters=[
                Parameter(name, value=value).to_parameter_msg() for name, value in values.items()
            ]
        )
        future = client.call_async(request)
        self.wait_for(future.done, REPLY_TIMEOUT, f"{node_name} to set {values}")
        result = future.result().result
        if not result.successful:
            raise DemoError(f"{node_name} refused the parameters {values}: {result.reason}")

    def close(self):
        """Shut the executor, the node and the client's context down."""
        self._executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self._context)


def _answers(status, number):
    return any(
        pair.key == 'publication_sequence_number' and pair.value == str(number)
        for pair in status.values
    )
