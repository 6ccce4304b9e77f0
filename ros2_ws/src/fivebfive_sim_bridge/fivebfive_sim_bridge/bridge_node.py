"""The simulation bridge node: ``planned_trajectory`` in, the simulated arm's state out.

A thin adapter around :class:`fivebfive_sim_bridge.sim.ArmSim`: message -> numpy
(:mod:`fivebfive_sim_bridge.conversions`) -> simulator -> messages
(:class:`~fivebfive_sim_bridge.bridge_output.BridgeOutput`, with fast mode's flow control from
:mod:`fivebfive_sim_bridge.flow_control`). The simulator runs in a worker process
(:class:`~fivebfive_sim_bridge.sim_worker.SimWorker`), so the physics takes no GIL from the
executors of this process. The node owns a simulation thread that asks the worker for the next
states and publishes them (rclpy publishers may be used from any thread); subscriptions and
parameter changes, in whatever executor the node is spun, hand their work over under one lock. The
pace comes from a steady clock (:class:`~fivebfive_sim_bridge.pacing.Pacer`), never from an
executor, so the bridge runs the same in a ``SingleThreadedExecutor``, a ``MultiThreadedExecutor``
of any size or its own executor thread; a zero-period timer would not (rclpy's
``MultiThreadedExecutor`` re-queues a due but unstarted timer task while holding the GIL:
docs/upstream.md).
"""

import threading
import traceback
from functools import partial

from fivebfive_planner.ros.node_main import spin_node
from fivebfive_planner.ros.parameters import NodeParameters
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node

from .bridge_output import BridgeOutput
from .bridge_settings import BRIDGE_PARAMETERS, settings_from_parameters
from .bridge_topics import PLANNED_TRAJECTORY
from .conversions import trajectory_from_msg
from .flow_control import StateFlowControl, wait_for_delivery
from .sim_worker import SetupError, SimulatorError, SimWorker


def _make_sim(settings, on_states, on_failure):
    """The simulator for ``settings``, in its worker process.

    A URDF PyBullet cannot load or a start pose outside the ranges raises
    InvalidParameterValueException.
    """
    try:
        return SimWorker(
            on_states,
            settings.robot_parameters,
            settings.time_step,
            settings.initial_positions,
            settings.rule_parameters,
            on_failure,
        )
    except SetupError as error:
        value = getattr(settings, error.argument)
        value = list(value) if isinstance(value, tuple) else value
        raise InvalidParameterValueException(error.argument, value, str(error)) from error


class SimBridgeNode(Node):
    """Executes ``planned_trajectory`` on a simulated arm and publishes its state.

    Topics: :data:`fivebfive_sim_bridge.bridge_topics.BRIDGE_TOPICS` (relative names, so
    namespaces and remapping apply, except the global ones). Parameters:
    :data:`fivebfive_sim_bridge.bridge_settings.BRIDGE_PARAMETERS`. Both tables are in
    docs/bridge.md. ``time_from_start`` counts from ``header.stamp``, in the time base of the
    bridge's own stamps (docs/bridge.md): zero starts on receipt; a future stamp waits, at most
    ``max_duration`` ahead, while the running trajectory carries on until then; a stamp more than
    one state period past, or a trajectory already over, is rejected. ``commanded_trajectory``
    holds the command from its stamp on; ``/diagnostics`` says where the arm starts, every
    acceptance or rejection and every execution's end (completed, preempted, or aborted when the
    node stops).

    Parameters
    ----------
    node_name : str
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ``parameter_overrides``,
        ...).

    Raises
    ------
    rclpy.exceptions.ParameterException
        When a parameter override is invalid.
    """

    def __init__(self, node_name='fivebfive_sim_bridge', **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._declared_parameters = NodeParameters(
                self, BRIDGE_PARAMETERS, settings_from_parameters, self._on_settings_changed
            )
            settings = self.settings
            # The robot parameters are read-only: later changes reuse the arm read once, and the
            # time base chosen at start-up.
            self._declared_parameters.reload(
                partial(
                    settings_from_parameters,
                    robot=settings.robot,
                    publish_clock=settings.publish_clock,
                )
            )
            self._sim = _make_sim(settings, self._on_states, self._on_simulator_failure)
        except ParameterException:
            super().destroy_node()
            raise
        self._output = output = BridgeOutput(self, self._sim)
        output.contract(self._sim.rules)
        self._flow_control = StateFlowControl(output.state_publishers, self.get_logger())
        self._stopping = threading.Event()
        self._stopped = False  # the abort was published
        PLANNED_TRAJECTORY.create(self, self._on_trajectory)
        self.get_logger().info(output.start_message()[1])
        self._sim.call('states')
        self._sim.configure(settings.real_time_factor, settings.steps_per_state)
        self.get_logger().info(output.ready_message())

    def _on_settings_changed(self, previous, settings):
        self._sim.update_rules(**settings.rule_parameters)
        self._output.contract(self._sim.rules)
        if settings.real_time_factor != previous.real_time_factor:
            self._sim.configure(settings.real_time_factor, settings.steps_per_state)

    @property
    def settings(self):
        """BridgeSettings: the parameters in force."""
        return self._declared_parameters.settings

    @property
    def sim(self):
        """SimWorker: the simulated arm in its worker process (for in-process inspection)."""
        return self._sim

    @property
    def achieved_real_time_factor(self):
        """float: simulated seconds per wall second since the pace was (re)set; nan before."""
        return self._sim.achieved_factor

    # -- publishing: the worker's reader thread, in the order of events ---------------------------
    def _on_states(self, batch, snapshot):
        """Publish a batch of states, then what happened by its end (reports, a new timeline)."""
        try:
            self._output.publish_states(batch)
            self._output.announce_start()
            self._output.publish_events(snapshot)
            if self.settings.real_time_factor == 0:
                self._flow_control.published(len(batch.times))
        except Exception:  # noqa: BLE001 - the reader thread must live on
            if self._stopping.is_set() or not self.context.ok():
                return  # torn down under the thread: nothing to publish to
            self.get_logger().error(
                f"publishing the simulation failed:\n{traceback.format_exc()}",
                throttle_duration_sec=10.0,
            )

    def _on_simulator_failure(self, error):
        """The worker died: say so; every trajectory from now on is rejected with the reason."""
        if self._stopping.is_set() or not self.context.ok():
            return
        self._output.simulation_stopped(error)

    # -- commands --------------------------------------------------------------------------------
    def _on_trajectory(self, msg):
        settings = self.settings
        try:
            samples = trajectory_from_msg(
                msg, self._sim.joint_names, settings.max_points, settings.max_duration
            )
        except ValueError as error:
            self._output.rejected(str(error), self._output.stamp_now())
            return
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        answered = []

        def then(start, error):
            answered.append(True)
            self._followed(samples, start, error)

        try:
            self._sim.call(
                'follow', samples, stamp, settings.publish_clock, settings.max_duration, then=then
            )
        except (ValueError, SimulatorError) as error:
            if not answered:  # the worker is gone: no reply to report it in stream order
                self._output.rejected(f"internal error: {error}", self._output.stamp_now())
        except Exception as error:  # noqa: BLE001 - a bug must not take the node down with it
            self.get_logger().error(
                f"internal error on planned_trajectory:\n{traceback.format_exc()}"
            )
            self._output.rejected(
                f"internal error: {type(error).__name__}: {error}", self._output.stamp_now()
            )

    def _followed(self, samples, start_time, error):
        """The worker's answer to a trajectory, published in stream order (reader thread)."""
        snapshot_stamp = self._output.stamp_now()
        if isinstance(error, SimulatorError):
            self.get_logger().error(f"internal error on planned_trajectory: {error}")
            self._output.rejected(f"internal error: {error}", snapshot_stamp)
            return
        if error is not None:
            self._output.rejected(str(error), snapshot_stamp)
            return
        snapshot = self._sim.last_snapshot
        self._output.publish_events(snapshot)
        self._output.accepted(snapshot, samples, start_time)

    # -- stopping --------------------------------------------------------------------------------
    def stop_simulation(self, reason='the bridge is stopping'):
        """Abort what runs or waits, make sure the report arrives, then end the worker.

        The aborted execution reports (ERROR, outcome ``aborted``, with the figures so far) and
        the hold that follows on ``commanded_trajectory`` are published, then the node waits up to
        ``flow_control.SHUTDOWN_DELIVERY_TIMEOUT`` s for every reliable reader to acknowledge
        them. Idempotent; :meth:`destroy_node` calls it.
        """
        if self._stopped:
            return
        self._stopped = True
        self._stopping.set()
        if self.context.ok():
            try:
                self._sim.call('abort', then=lambda *_: self._aborted(reason))
            except SimulatorError as error:
                self.get_logger().error(f"cannot abort the running trajectory: {error}")
            else:
                wait_for_delivery(self._output.event_publishers)
        self._sim.close()

    def _aborted(self, reason):
        self._output.publish_events(self._sim.last_snapshot, reason)

    def destroy_node(self):
        """Stop the simulation (aborting a running trajectory), then destroy the node."""
        self.stop_simulation()
        return super().destroy_node()


def main(args=None):
    """Entry point of the ``bridge_node`` console script.

    ``ros2 run fivebfive_sim_bridge bridge_node`` runs it; SIGINT or SIGTERM aborts a running
    trajectory with a delivered report, then the node exits 0.
    """
    return spin_node(SimBridgeNode, 'fivebfive_sim_bridge', args)


if __name__ == '__main__':
    raise SystemExit(main())
