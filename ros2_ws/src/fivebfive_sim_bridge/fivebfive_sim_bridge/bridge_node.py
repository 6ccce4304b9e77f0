"""The simulation bridge node: ``planned_trajectory`` in, the simulated youBot's state out.

A thin adapter around :class:`fivebfive_sim_bridge.sim.YoubotSim`: message -> numpy
(:mod:`fivebfive_sim_bridge.conversions`) -> simulator -> messages. The simulator runs in a worker
process (:class:`~fivebfive_sim_bridge.sim_worker.SimWorker`), so the physics takes no GIL from
the executors of this process. The node owns a simulation thread that asks the worker for the next
states and publishes them (rclpy publishers may be used from any thread); subscriptions and
parameter changes, in whatever executor the node is spun, hand their work over under one lock. The
pace comes from a steady clock (:class:`~fivebfive_sim_bridge.pacing.Pacer`), never from an
executor, so the bridge runs the same in a ``SingleThreadedExecutor``, a ``MultiThreadedExecutor``
of any size or its own executor thread; a zero-period timer would not (rclpy's
``MultiThreadedExecutor`` re-queues a due but unstarted timer task thousands of times a second
while holding the GIL).
"""

import threading
import traceback

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.node.conversions import diagnostic_array, follower_contract_status
from fivebfive_planner.ros.node_main import spin_node
from fivebfive_planner.ros.parameters import NodeParameters
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node

from .bridge_settings import BRIDGE_PARAMETERS, settings_from_parameters
from .bridge_topics import (
    CLOCK,
    COMMANDED_TRAJECTORY,
    DIAGNOSTICS,
    FOLLOWER_CONTRACT,
    JOINT_STATES,
    PLANNED_TRAJECTORY,
    TOOL_POSITION,
)
from .conversions import (
    StateEncoder,
    accepted_diagnostics,
    command_timeline_cdr,
    rejected_diagnostics,
    report_diagnostics,
    stamp_msg,
    trajectory_from_msg,
)
from .sim_worker import SetupError, SimulatorError, SimWorker

# How long a stopping bridge waits for its readers to acknowledge the abort report (s).
SHUTDOWN_DELIVERY_TIMEOUT = 2.0
# In fast mode, states published between waits for every reliable reader to acknowledge them: at
# most this many plus one batch (sim_worker.FAST_BATCH_STATES) are ever unacknowledged, well
# inside the writer's history (STATE_QOS depth), so a reader that keeps the states (KEEP_ALL,
# whose history holds 5000) loses none, however slow it is.
STATES_PER_ACKNOWLEDGEMENT = 200
# Longest wait for those acknowledgements (s); nothing more is published meanwhile, so a reader
# that takes the states slower than they come holds the simulation to its own pace (any reader
# that takes 200 states within it). A reader in another process acknowledges when the writer's
# next heartbeat asks: every 50 ms with the project's Fast DDS profile
# (fivebfive_planner.ros.dds_profile).
ACKNOWLEDGEMENT_TIMEOUT = 2.0
# A wait that times out means a stuck reader (its history full and unread, possibly in an
# executor that waits for this bridge; or in a process whose writer heartbeats are Fast DDS's
# default 3 s): the bridge warns, then waits only STUCK_READER_TIMEOUT each time until a wait
# succeeds again, so no reader can stop the simulation.
STUCK_READER_TIMEOUT = 0.05


def _make_sim(settings, on_states, on_failure):
    """The simulator for ``settings``, in its worker process.

    A bad URDF or start pose raises InvalidParameterValueException.
    """
    try:
        return SimWorker(
            on_states,
            settings.urdf_path,
            settings.time_step,
            settings.initial_positions,
            _rules(settings),
            on_failure,
        )
    except SetupError as error:
        value = (
            settings.urdf_path or ''
            if error.argument == 'urdf_path'
            else list(settings.initial_positions)
        )
        raise InvalidParameterValueException(error.argument, value, str(error)) from error


def _rules(settings):
    """The acceptance rules the parameters set (the ranges and velocities are the URDF's)."""
    return {
        'start_tolerance': settings.start_tolerance,
        'start_velocity_tolerance': settings.start_velocity_tolerance,
        'max_points': settings.max_points,
        'max_duration': settings.max_duration,
    }


class SimBridgeNode(Node):
    """Executes ``planned_trajectory`` on the simulated youBot arm and publishes its state.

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
            self._sim = _make_sim(settings, self._on_states, self._on_simulator_failure)
        except ParameterException:
            super().destroy_node()
            raise
        # The full name: several bridges (one per arm, in namespaces) share /diagnostics.
        self._status_prefix = self.get_fully_qualified_name()
        self._encoder = StateEncoder(self._sim.joint_names, settings.frame_id)
        self._joint_state_publisher = JOINT_STATES.create(self)
        self._tool_publisher = TOOL_POSITION.create(self)
        self._diagnostics_publisher = DIAGNOSTICS.create(self)
        self._clock_publisher = CLOCK.create(self) if settings.publish_clock else None
        self._timeline_publisher = COMMANDED_TRAJECTORY.create(self)
        self._contract_publisher = FOLLOWER_CONTRACT.create(self)
        self._publish_contract()
        self._published_timeline = None
        self._unacknowledged_states = 0
        # Per state stream: whether its last acknowledgement wait timed out (_keep_readers_up).
        self._stuck_readers = {self._joint_state_publisher: False, self._tool_publisher: False}
        self._stopping = threading.Event()
        self._stopped = False  # the abort was published
        PLANNED_TRAJECTORY.create(self, self._on_trajectory)
        self._start_announced = False
        self.get_logger().info(self._start_message()[1])
        self._sim.call('states')
        self._sim.configure(settings.real_time_factor, settings.steps_per_state)
        self.get_logger().info(
            f"ready: {self._sim.urdf_path}, step {settings.time_step} s, real-time factor "
            f"{settings.real_time_factor}, {self.resolve_topic_name('planned_trajectory')} -> "
            f"{self.resolve_topic_name('joint_states')}"
        )

    def _on_settings_changed(self, previous, settings):
        self._sim.update_rules(**_rules(settings))
        self._publish_contract()
        if settings.real_time_factor != previous.real_time_factor:
            self._sim.configure(settings.real_time_factor, settings.steps_per_state)

    def _publish_contract(self):
        """Publish the rules the simulator applies, so a planner's OK means accepted."""
        self._contract_publisher.publish(
            follower_contract_status(f"{self._status_prefix}: follower contract", self._sim.rules)
        )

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
            publish_clock = self.settings.publish_clock
            encoder = self._encoder
            for time, clock_ns, positions, velocities, efforts, tool in zip(
                *(values.tolist() for values in batch)
            ):
                stamp = _stamp_of(time) if publish_clock else divmod(clock_ns, 10**9)
                if self._clock_publisher is not None:
                    self._clock_publisher.publish(encoder.clock(stamp))
                self._joint_state_publisher.publish(
                    encoder.joint_state(stamp, positions, velocities, efforts)
                )
                self._tool_publisher.publish(encoder.tool_position(stamp, tool))
            self._announce_start()
            self._publish_reports(snapshot)
            self._publish_timeline(snapshot)
            if self.settings.real_time_factor == 0:
                self._keep_readers_up(len(batch.times))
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
        self.get_logger().error(f"the simulation stopped: {error}")
        self._publish_status(
            'simulation',
            DiagnosticStatus.ERROR,
            f"simulation stopped: {error}",
            {},
            self.get_clock().now().seconds_nanoseconds(),
        )

    def _keep_readers_up(self, count):
        """Fast mode: let every reliable state-stream reader acknowledge what it was sent.

        The worker waits meanwhile (it runs at most ``MAX_AHEAD`` states ahead of what was taken),
        so a slow reliable reader of ``joint_states`` or ``tool_position`` slows the simulation
        instead of losing states.
        """
        self._unacknowledged_states += count
        if self._unacknowledged_states < STATES_PER_ACKNOWLEDGEMENT:
            return
        self._unacknowledged_states = 0
        for publisher, stuck in self._stuck_readers.items():
            timeout = STUCK_READER_TIMEOUT if stuck else ACKNOWLEDGEMENT_TIMEOUT
            acknowledged = publisher.wait_for_all_acked(Duration(seconds=timeout))
            self._stuck_readers[publisher] = not acknowledged
            if not (acknowledged or stuck):
                self.get_logger().warning(
                    f"a reliable {publisher.topic_name} reader has not acknowledged the states "
                    f"within {ACKNOWLEDGEMENT_TIMEOUT:g} s: stepping on without it (it may lose "
                    "states once its history is full)",
                    throttle_duration_sec=10.0,
                )

    def _stamp(self, snapshot, sim_time=None):
        """``(sec, nanosec)`` in the bridge's stamp base: simulated time or the node clock.

        ``sim_time`` (s, default the snapshot's) with ``publish_clock``, else the snapshot's
        clock.
        """
        if self.settings.publish_clock:
            return _stamp_of(snapshot.time if sim_time is None else sim_time)
        return divmod(snapshot.clock_ns, 10**9)

    def _publish_timeline(self, snapshot):
        """Publish the command from the snapshot's time on when it changed."""
        if snapshot.timeline_version == self._published_timeline:
            return
        self._timeline_publisher.publish(
            command_timeline_cdr(
                self._stamp(snapshot), self._sim.joint_names, self._sim.command_timeline()
            )
        )
        self._published_timeline = snapshot.timeline_version

    def _publish_reports(self, snapshot, reason=''):
        for report in self._sim.take_reports():
            self._diagnostics_publisher.publish(
                report_diagnostics(
                    stamp_msg(self._stamp(snapshot, report.end_time)),
                    f"{self._status_prefix}: execution",
                    report,
                    reason,
                )
            )
            line = (
                f"trajectory {report.outcome} after {report.duration:.3f} s, RMS error "
                f"{np.array2string(report.rms_error, precision=6)} rad"
                + (f" ({reason})" if reason else '')
            )
            # One call site per severity: rclpy refuses to log one site at two.
            if report.completed:
                self.get_logger().info(line)
            else:
                self.get_logger().warning(line)

    def _publish_status(self, task, level, message, values, stamp):
        self._diagnostics_publisher.publish(
            diagnostic_array(
                stamp_msg(stamp), f"{self._status_prefix}: {task}", level, message, values
            )
        )

    def _start_message(self):
        positions = np.asarray(self.settings.initial_positions)
        where = np.array2string(positions, precision=4, separator=', ')
        return positions, f"started at rest at {where} rad (initial_positions), simulated time 0"

    def _announce_start(self):
        """Say where the arm started on ``/diagnostics``, once a reader is there to hear it.

        A restarted bridge starts afresh from ``initial_positions``; ``/diagnostics`` is volatile,
        so the status waits for its first reader (the log says it at once).
        """
        if self._start_announced or not self._diagnostics_publisher.get_subscription_count():
            return
        self._start_announced = True
        positions, message = self._start_message()
        values = {
            f'position.{name}': repr(float(q)) for name, q in zip(self._sim.joint_names, positions)
        }
        self._publish_status('start', DiagnosticStatus.OK, message, values, self._stamp_now())

    def _stamp_now(self):
        if self.settings.publish_clock:
            return _stamp_of(self._sim.time)
        return self.get_clock().now().seconds_nanoseconds()

    # -- commands --------------------------------------------------------------------------------
    def _on_trajectory(self, msg):
        settings = self.settings
        try:
            samples = trajectory_from_msg(
                msg, self._sim.joint_names, settings.max_points, settings.max_duration
            )
        except ValueError as error:
            self._rejected(str(error), self._stamp_now())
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
                self._rejected(f"internal error: {error}", self._stamp_now())
        except Exception as error:  # noqa: BLE001 - a bug must not take the node down with it
            self.get_logger().error(
                f"internal error on planned_trajectory:\n{traceback.format_exc()}"
            )
            self._rejected(f"internal error: {type(error).__name__}: {error}", self._stamp_now())

    def _followed(self, samples, start_time, error):
        """The worker's answer to a trajectory, published in stream order (reader thread)."""
        snapshot_stamp = self._stamp_now()
        if isinstance(error, SimulatorError):
            self.get_logger().error(f"internal error on planned_trajectory: {error}")
            self._rejected(f"internal error: {error}", snapshot_stamp)
            return
        if error is not None:
            self._rejected(str(error), snapshot_stamp)
            return
        snapshot = self._sim.last_snapshot
        self._publish_reports(snapshot)
        self._publish_timeline(snapshot)
        points, duration = len(samples.times), float(samples.times[-1])
        self._diagnostics_publisher.publish(
            accepted_diagnostics(
                stamp_msg(self._stamp(snapshot)),
                f"{self._status_prefix}: trajectory",
                points,
                duration,
            )
        )
        self.get_logger().info(
            f"executing {points} points over {duration:.3f} s from simulated time "
            f"{start_time:.3f} s"
        )

    def _rejected(self, reason, stamp):
        self.get_logger().warning(f"rejected planned_trajectory: {reason}")
        self._diagnostics_publisher.publish(
            rejected_diagnostics(stamp_msg(stamp), f"{self._status_prefix}: trajectory", reason)
        )

    # -- stopping --------------------------------------------------------------------------------
    def stop_simulation(self, reason='the bridge is stopping'):
        """Abort what runs or waits, make sure the report arrives, then end the worker.

        The aborted execution reports (ERROR, outcome ``aborted``, with the figures so far) and
        the hold that follows on ``commanded_trajectory`` are published, then the node waits up to
        ``SHUTDOWN_DELIVERY_TIMEOUT`` s for every reliable reader to acknowledge them. Idempotent;
        :meth:`destroy_node` calls it.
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
                for publisher in (self._diagnostics_publisher, self._timeline_publisher):
                    publisher.wait_for_all_acked(Duration(seconds=SHUTDOWN_DELIVERY_TIMEOUT))
        self._sim.close()

    def _aborted(self, reason):
        snapshot = self._sim.last_snapshot
        self._publish_reports(snapshot, reason)
        self._publish_timeline(snapshot)

    def destroy_node(self):
        """Stop the simulation (aborting a running trajectory), then destroy the node."""
        self.stop_simulation()
        return super().destroy_node()


def _stamp_of(sim_time):
    """``(sec, nanosec)`` of a simulated time (s), rounded to the nanosecond."""
    return divmod(round(sim_time * 1e9), 10**9)


def main(args=None):
    """Entry point of the ``bridge_node`` console script.

    ``ros2 run fivebfive_sim_bridge bridge_node`` runs it; SIGINT or SIGTERM aborts a running
    trajectory with a delivered report, then the node exits 0.
    """
    return spin_node(SimBridgeNode, 'fivebfive_sim_bridge', args)


if __name__ == '__main__':
    raise SystemExit(main())
