"""The simulation bridge node: ``planned_trajectory`` in, the simulated youBot's state out.

A thin adapter around :class:`fivebfive_sim_bridge.sim.YoubotSim`: message -> numpy
(:mod:`fivebfive_sim_bridge.conversions`) -> simulator -> messages. The node owns a simulation
thread that steps the simulator one state period at a time and publishes after each (rclpy
publishers may be used from any thread); subscriptions and parameter changes, in whatever
executor the node is spun, hand their work over under one lock. The pace comes from a steady
clock (:class:`~fivebfive_sim_bridge.pacing.Pacer`), never from an executor, so the bridge runs the
same in a ``SingleThreadedExecutor``, a ``MultiThreadedExecutor`` of any size or its own executor
thread; a zero-period timer would not (rclpy's ``MultiThreadedExecutor`` re-queues a due but
unstarted timer task thousands of times a second while holding the GIL).
"""

import threading
import traceback

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.conversions import diagnostic_array, seconds
from fivebfive_planner.node_main import spin_node
from fivebfive_planner.parameters import NodeParameters
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node

from .bridge_settings import BRIDGE_PARAMETERS, settings_from_parameters
from .bridge_topics import (
    CLOCK,
    COMMANDED_TRAJECTORY,
    DIAGNOSTICS,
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
from .pacing import Pacer
from .sim import YoubotSim

# How long a stopping bridge waits for its readers to acknowledge the abort report (s).
SHUTDOWN_DELIVERY_TIMEOUT = 2.0
# In fast mode, states published between waits for every reliable reader to acknowledge them: at
# most this many are ever unacknowledged, well inside the writer's history (STATE_QOS depth), so a
# reader that keeps the states (KEEP_ALL or that depth) loses none, however slow it is.
STATES_PER_ACKNOWLEDGEMENT = 200
# Longest wait for those acknowledgements (s) before stepping on (a reader that stopped reading).
ACKNOWLEDGEMENT_TIMEOUT = 1.0


def _make_sim(settings):
    """The simulator for ``settings``.

    A bad URDF or start pose raises InvalidParameterValueException.
    """
    try:
        sim = YoubotSim(settings.urdf_path, settings.time_step)
    except (ValueError, OSError) as error:
        raise InvalidParameterValueException(
            'urdf_path', settings.urdf_path or '', str(error)
        ) from error
    _apply_rules(sim, settings)
    try:
        sim.reset(settings.initial_positions)
    except ValueError as error:
        sim.close()
        raise InvalidParameterValueException(
            'initial_positions', list(settings.initial_positions), str(error)
        ) from error
    return sim


def _apply_rules(sim, settings):
    """The acceptance rules the parameters set (the ranges and velocities are the URDF's)."""
    sim.update_rules(
        start_tolerance=settings.start_tolerance,
        start_velocity_tolerance=settings.start_velocity_tolerance,
        max_points=settings.max_points,
        max_duration=settings.max_duration,
    )


class SimBridgeNode(Node):
    """Executes ``planned_trajectory`` on the simulated youBot arm and publishes its state.

    Topics: :data:`fivebfive_sim_bridge.bridge_topics.BRIDGE_TOPICS` (relative names, so
    namespaces and remapping apply, except the global ones). Parameters:
    :data:`fivebfive_sim_bridge.bridge_settings.BRIDGE_PARAMETERS`. Both tables are in
    docs/bridge.md. ``time_from_start`` counts from ``header.stamp``, in the time base of the
    bridge's own stamps (docs/bridge.md): zero starts on receipt; a future stamp waits, at most
    ``max_duration`` ahead, while the running trajectory carries on until then; a stamp more than
    one state period past, or a trajectory already over, is rejected.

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
        self._lock = threading.Lock()  # the simulator and the order of what is published
        try:
            self._declared_parameters = NodeParameters(
                self, BRIDGE_PARAMETERS, settings_from_parameters, self._on_settings_changed
            )
            self._sim = _make_sim(self.settings)
        except ParameterException:
            super().destroy_node()
            raise
        settings = self.settings
        # The full name: several bridges (one per arm, in namespaces) share /diagnostics.
        self._status_prefix = self.get_fully_qualified_name()
        self._encoder = StateEncoder(self._sim.joint_names, settings.frame_id)
        self._joint_state_publisher = JOINT_STATES.create(self)
        self._tool_publisher = TOOL_POSITION.create(self)
        self._diagnostics_publisher = DIAGNOSTICS.create(self)
        self._clock_publisher = CLOCK.create(self) if settings.publish_clock else None
        self._timeline_publisher = COMMANDED_TRAJECTORY.create(self)
        self._published_timeline = None
        PLANNED_TRAJECTORY.create(self, self._on_trajectory)
        self._pacer = Pacer()
        self._stopping = threading.Event()
        self._stopped = False  # the abort was published
        self._unacknowledged_states = 0
        with self._lock:
            self._publish_state()
            self._publish_timeline()
            self._announce_start()
        self._thread = threading.Thread(
            target=self._simulate, name=f'{self.get_name()} simulation', daemon=True
        )
        self._thread.start()
        self.get_logger().info(
            f"ready: {self._sim.urdf_path}, step {settings.time_step} s, real-time factor "
            f"{settings.real_time_factor}, {self.resolve_topic_name('planned_trajectory')} -> "
            f"{self.resolve_topic_name('joint_states')}"
        )

    def _on_settings_changed(self, previous, settings):
        with self._lock:
            _apply_rules(self._sim, settings)

    @property
    def settings(self):
        """BridgeSettings: the parameters in force."""
        return self._declared_parameters.settings

    @property
    def sim(self):
        """YoubotSim: the simulated arm (for in-process inspection; step it only when stopped)."""
        return self._sim

    @property
    def achieved_real_time_factor(self):
        """float: simulated seconds per wall second since the pace was (re)set; nan before."""
        return self._pacer.achieved_factor(self._sim.time)

    # -- stepping --------------------------------------------------------------------------------
    def _simulate(self):
        """The simulation thread: step, publish, keep the pace, until the node stops."""
        try:
            pace = None
            while not self._stopping.is_set():
                settings = self.settings
                if settings.real_time_factor != pace:
                    pace = settings.real_time_factor
                    self._pacer.restart(self._sim.time, pace)
                with self._lock:
                    self._sim.step(settings.steps_per_state)
                    self._publish_state()
                    self._publish_reports()
                    self._publish_timeline()
                if pace == 0:
                    self._keep_readers_up()
                else:
                    self._stopping.wait(self._pacer.delay(self._sim.time))
        except Exception as error:  # noqa: BLE001 - said on the log and /diagnostics
            if self._stopping.is_set() or not self.context.ok():
                return  # torn down under the thread: nothing to report to
            self.get_logger().error(f"simulation stopped:\n{traceback.format_exc()}")
            self._publish_status(
                'simulation',
                DiagnosticStatus.ERROR,
                f"simulation stopped: {type(error).__name__}: {error}",
                {},
            )

    def _keep_readers_up(self):
        """Fast mode: let every reliable ``joint_states`` reader acknowledge what it was sent.

        Without it a slow reader (or one in this process, sharing the GIL) falls ever further
        behind and loses states once the writer's history wraps.
        """
        self._unacknowledged_states += 1
        if self._unacknowledged_states >= STATES_PER_ACKNOWLEDGEMENT:
            self._unacknowledged_states = 0
            self._joint_state_publisher.wait_for_all_acked(
                Duration(seconds=ACKNOWLEDGEMENT_TIMEOUT)
            )

    def _stamp(self):
        """``(sec, nanosec)`` of now in the bridge's stamp base: simulated time or the clock."""
        if self.settings.publish_clock:
            return divmod(round(self._sim.time * 1e9), 1_000_000_000)
        return self.get_clock().now().seconds_nanoseconds()

    def _start_time(self, stamp, duration):
        """Simulated time (s) at which a trajectory stamped ``stamp``, ``duration`` s long, starts.

        ``stamp`` is in the base of the bridge's own stamps: simulated time with ``publish_clock``,
        else the node's clock, whose seconds are ``real_time_factor`` simulated ones (the pace of
        the simulation thread). Zero means now; a stamp within one state period in the past starts
        now too, since the trajectory cannot start between two states.

        Raises
        ------
        ValueError
            The trajectory is already over; it started more than one state period ago (starting in
            its middle would be a jump); it starts more than ``max_duration`` ahead; or a non-zero
            stamp in fast mode without ``publish_clock``, where simulated time does not follow the
            clock.
        """
        settings, sim_now = self.settings, self._sim.time
        if stamp.sec == 0 and stamp.nanosec == 0:
            return sim_now
        start = seconds(stamp)
        if settings.publish_clock:
            now_ns, sim_per_second = round(sim_now * 1e9), 1.0
        elif settings.real_time_factor > 0:
            now_ns, sim_per_second = self.get_clock().now().nanoseconds, settings.real_time_factor
        else:
            raise ValueError(
                f"header.stamp = {start:.9f} s cannot be honoured in fast mode "
                "(real_time_factor 0) without publish_clock: simulated time does not follow the "
                "node's clock (send a zero stamp to start on receipt)"
            )
        now = now_ns * 1e-9
        # Simulated seconds from now to the trajectory's t = 0 (integer nanoseconds: stamps are
        # ~1e9 s).
        lead = (stamp.sec * 1_000_000_000 + stamp.nanosec - now_ns) * 1e-9 * sim_per_second
        state_period = settings.steps_per_state * settings.time_step
        if lead + duration < 0:
            raise ValueError(
                f"header.stamp = {start:.9f} s plus the trajectory's {duration:.6g} s is before "
                f"now ({now:.9f} s): the whole trajectory is over"
            )
        if lead < -state_period:
            raise ValueError(
                f"header.stamp = {start:.9f} s is {-lead:.6g} s before now ({now:.9f} s), more "
                f"than one state period ({state_period:g} s): starting in the middle of the "
                "trajectory would be a jump"
            )
        if lead > settings.max_duration:
            raise ValueError(
                f"header.stamp = {start:.9f} s is {lead:.6g} s after now ({now:.9f} s), beyond "
                f"max_duration = {settings.max_duration:g} s"
            )
        return sim_now + max(lead, 0.0)

    # -- publishing (all under the lock, so the order of the messages is the order of events) ----
    def _publish_state(self):
        stamp = self._stamp()
        if self._clock_publisher is not None:
            self._clock_publisher.publish(self._encoder.clock(stamp))
        positions, velocities, efforts = self._sim.joint_states()
        self._joint_state_publisher.publish(
            self._encoder.joint_state(
                stamp, positions.tolist(), velocities.tolist(), efforts.tolist()
            )
        )
        self._tool_publisher.publish(
            self._encoder.tool_position(stamp, self._sim.tool_position().tolist())
        )

    def _publish_timeline(self):
        """Publish the command from now on when it changed since the last publication."""
        version = self._sim.timeline_version
        if version == self._published_timeline:
            return
        self._timeline_publisher.publish(
            command_timeline_cdr(
                self._stamp(), self._sim.joint_names, self._sim.command_timeline()
            )
        )
        self._published_timeline = version

    def _publish_reports(self, reason=''):
        for report in self._sim.take_reports():
            self._diagnostics_publisher.publish(
                report_diagnostics(
                    stamp_msg(self._stamp()), f"{self._status_prefix}: execution", report, reason
                )
            )
            log = self.get_logger().info if report.completed else self.get_logger().warning
            log(
                f"trajectory {report.outcome} after {report.duration:.3f} s, RMS error "
                f"{np.array2string(report.rms_error, precision=6)} rad"
                + (f" ({reason})" if reason else '')
            )

    def _publish_status(self, task, level, message, values):
        self._diagnostics_publisher.publish(
            diagnostic_array(
                stamp_msg(self._stamp()), f"{self._status_prefix}: {task}", level, message, values
            )
        )

    def _announce_start(self):
        """Say where the arm starts (a restarted bridge starts afresh), on the log and a status."""
        positions = self._sim.commanded_state().positions
        where = np.array2string(positions, precision=4, separator=', ')
        message = (
            f"started at rest at {where} rad (initial_positions), simulated time "
            f"{self._sim.time:.3f} s, holding it"
        )
        self.get_logger().info(message)
        values = {
            f'position.{name}': repr(float(q)) for name, q in zip(self._sim.joint_names, positions)
        }
        self._publish_status('start', DiagnosticStatus.OK, message, values)

    # -- commands --------------------------------------------------------------------------------
    def _on_trajectory(self, msg):
        settings = self.settings
        try:
            samples = trajectory_from_msg(
                msg, self._sim.joint_names, settings.max_points, settings.max_duration
            )
            with self._lock:
                start_time = self._start_time(msg.header.stamp, float(samples.times[-1]))
                self._sim.follow(*samples, start_time=start_time)
                self._accepted(samples, start_time)
        except ValueError as error:
            self._rejected(str(error))
            self.get_logger().warning(f"rejected planned_trajectory: {error}")
        except Exception as error:  # noqa: BLE001 - a bug must not take the node down with it
            # follow() changes nothing before it accepts, so the running trajectory carries on.
            self.get_logger().error(
                f"internal error on planned_trajectory:\n{traceback.format_exc()}"
            )
            self._rejected(f"internal error: {type(error).__name__}: {error}")

    def _accepted(self, samples, start_time):
        """Under the lock: report what the acceptance replaced, the new timeline, the OK."""
        self._publish_reports()
        self._publish_timeline()
        points, duration = len(samples.times), float(samples.times[-1])
        self._diagnostics_publisher.publish(
            accepted_diagnostics(
                stamp_msg(self._stamp()), f"{self._status_prefix}: trajectory", points, duration
            )
        )
        self.get_logger().info(
            f"executing {points} points over {duration:.3f} s from simulated time "
            f"{start_time:.3f} s"
        )

    def _rejected(self, reason):
        with self._lock:
            self._diagnostics_publisher.publish(
                rejected_diagnostics(
                    stamp_msg(self._stamp()), f"{self._status_prefix}: trajectory", reason
                )
            )

    # -- stopping --------------------------------------------------------------------------------
    def stop_simulation(self, reason='the bridge is stopping'):
        """Stop the simulation thread; abort what runs or waits and make sure the report arrives.

        The aborted execution reports (ERROR, outcome ``aborted``, with the figures so far) and
        the hold that follows on ``commanded_trajectory`` are published, then the node waits up to
        ``SHUTDOWN_DELIVERY_TIMEOUT`` s for every reliable reader to acknowledge them. Idempotent;
        :meth:`destroy_node` calls it.
        """
        self._stopping.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join()
        if self._stopped or not self.context.ok():
            return
        self._stopped = True
        with self._lock:
            self._sim.abort()
            self._publish_reports(reason)
            self._publish_timeline()
        for publisher in (self._diagnostics_publisher, self._timeline_publisher):
            publisher.wait_for_all_acked(Duration(seconds=SHUTDOWN_DELIVERY_TIMEOUT))

    def destroy_node(self):
        """Stop the simulation (aborting a running trajectory), then release the physics server."""
        self.stop_simulation()
        self._stopped = True
        with self._lock:
            self._sim.close()
        return super().destroy_node()


def main(args=None):
    """Entry point of the ``bridge_node`` console script.

    ``ros2 run fivebfive_sim_bridge bridge_node`` runs it; SIGINT or SIGTERM aborts a running
    trajectory with a delivered report, then the node exits 0.
    """
    return spin_node(SimBridgeNode, 'fivebfive_sim_bridge', args)


if __name__ == '__main__':
    raise SystemExit(main())
