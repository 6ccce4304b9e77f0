"""The simulation bridge node: ``planned_trajectory`` in, the simulated youBot's state out.

A thin adapter around :class:`fivebfive_sim_bridge.sim.YoubotSim`: message -> numpy
(:mod:`fivebfive_sim_bridge.conversions`) -> simulator -> messages. A steady-clock timer advances
the simulation one state period per tick and publishes the state after each.
"""

import time
import traceback

import numpy as np
from fivebfive_planner.conversions import seconds
from fivebfive_planner.node_main import spin_node
from fivebfive_planner.parameters import NodeParameters
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.node import Node

from .bridge_settings import BRIDGE_PARAMETERS, settings_from_parameters
from .bridge_topics import CLOCK, DIAGNOSTICS, JOINT_STATES, PLANNED_TRAJECTORY, TOOL_POSITION
from .conversions import (
    accepted_diagnostics,
    clock_msg,
    joint_state_msg,
    point_stamped_msg,
    rejected_diagnostics,
    report_diagnostics,
    time_msg,
    trajectory_from_msg,
)
from .sim import YoubotSim


def _make_sim(settings):
    """The simulator for ``settings``.

    A bad URDF or start pose raises InvalidParameterValueException.
    """
    try:
        sim = YoubotSim(
            settings.urdf_path,
            settings.time_step,
            start_tolerance=settings.start_tolerance,
            start_velocity_tolerance=settings.start_velocity_tolerance,
        )
    except (ValueError, OSError) as error:
        raise InvalidParameterValueException(
            'urdf_path', settings.urdf_path or '', str(error)
        ) from error
    try:
        sim.reset(settings.initial_positions)
    except ValueError as error:
        sim.close()
        raise InvalidParameterValueException(
            'initial_positions', list(settings.initial_positions), str(error)
        ) from error
    return sim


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
        self._joint_state_publisher = JOINT_STATES.create(self)
        self._tool_publisher = TOOL_POSITION.create(self)
        self._diagnostics_publisher = DIAGNOSTICS.create(self)
        self._clock_publisher = CLOCK.create(self) if settings.publish_clock else None
        PLANNED_TRAJECTORY.create(self, self._on_trajectory)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = None
        self._wall_start = None
        self._sim_start = 0.0
        self._start_timer()
        self._publish_state()
        self.get_logger().info(
            f"ready: {self._sim.urdf_path}, step {settings.time_step} s, real-time factor "
            f"{settings.real_time_factor}, {self.resolve_topic_name('planned_trajectory')} -> "
            f"{self.resolve_topic_name('joint_states')}"
        )

    def _on_settings_changed(self, previous, settings):
        self._sim.start_tolerance = settings.start_tolerance
        self._sim.start_velocity_tolerance = settings.start_velocity_tolerance
        if settings.real_time_factor != previous.real_time_factor:
            self._start_timer()

    @property
    def settings(self):
        """BridgeSettings: the parameters in force."""
        return self._declared_parameters.settings

    @property
    def sim(self):
        """YoubotSim: the simulated arm (for in-process inspection)."""
        return self._sim

    @property
    def achieved_real_time_factor(self):
        """float: simulated seconds per wall second since the timer (re)started.

        nan before a tick.
        """
        if self._wall_start is None:
            return float('nan')
        elapsed = time.perf_counter() - self._wall_start
        return (self._sim.time - self._sim_start) / elapsed if elapsed > 0 else float('nan')

    # -- stepping --------------------------------------------------------------------------------
    def _start_timer(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
        settings = self.settings
        state_period = settings.steps_per_state * settings.time_step
        # Fast mode: a zero period fires on every executor turn, still serving subscriptions
        # between.
        period = (
            0.0 if settings.real_time_factor == 0 else state_period / settings.real_time_factor
        )
        self._wall_start = None
        self._timer = self.create_timer(period, self._on_tick, clock=self._steady)

    def _on_tick(self):
        if self._wall_start is None:
            self._wall_start, self._sim_start = time.perf_counter(), self._sim.time
        # One state period per tick, also in fast mode: rclpy takes one message per subscription
        # per executor turn, so a burst of states would overrun an in-process subscriber's queue.
        self._sim.step(self.settings.steps_per_state)
        try:
            self._publish_state()
            self._publish_reports()
        except Exception:
            # SIGINT shuts the context down from the signal handler, possibly in the middle of a
            # tick (likely in fast mode); publishing then fails, and the executor stops right
            # after.
            if self.context.ok():
                raise

    def _stamp(self):
        if self.settings.publish_clock:
            return time_msg(self._sim.time)
        return self.get_clock().now().to_msg()

    def _start_time(self, stamp, duration):
        """Simulated time (s) at which a trajectory stamped ``stamp``, ``duration`` s long, starts.

        ``stamp`` is in the base of the bridge's own stamps: simulated time with ``publish_clock``,
        else the node's clock, whose seconds are ``real_time_factor`` simulated ones (the timer's
        pace). Zero means now; a stamp within one state period in the past starts now too, since
        the trajectory cannot start between two ticks.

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

    def _publish_state(self):
        stamp = self._stamp()
        if self._clock_publisher is not None:
            self._clock_publisher.publish(clock_msg(stamp))
        states = self._sim.joint_states()
        self._joint_state_publisher.publish(joint_state_msg(stamp, self._sim.joint_names, *states))
        self._tool_publisher.publish(
            point_stamped_msg(stamp, self.settings.frame_id, self._sim.tool_position())
        )

    def _publish_reports(self):
        for report in self._sim.take_reports():
            self._diagnostics_publisher.publish(
                report_diagnostics(self._stamp(), f"{self._status_prefix}: execution", report)
            )
            state = 'completed' if report.completed else 'preempted'
            self.get_logger().info(
                f"trajectory {state} after {report.duration:.3f} s, RMS error "
                f"{np.array2string(report.rms_error, precision=6)} rad"
            )

    # -- commands --------------------------------------------------------------------------------
    def _on_trajectory(self, msg):
        name = f"{self._status_prefix}: trajectory"
        settings = self.settings
        try:
            samples = trajectory_from_msg(
                msg, self._sim.joint_names, settings.max_points, settings.max_duration
            )
            start_time = self._start_time(msg.header.stamp, float(samples.times[-1]))
            self._sim.follow(*samples, start_time=start_time)
        except ValueError as error:
            self._diagnostics_publisher.publish(
                rejected_diagnostics(self._stamp(), name, str(error))
            )
            self.get_logger().warning(f"rejected planned_trajectory: {error}")
            return
        except Exception as error:  # noqa: BLE001 - a bug must not take the node down with it
            # follow() changes nothing before it accepts, so the running trajectory carries on.
            self.get_logger().error(
                f"internal error on planned_trajectory:\n{traceback.format_exc()}"
            )
            reason = f"internal error: {type(error).__name__}: {error}"
            self._diagnostics_publisher.publish(rejected_diagnostics(self._stamp(), name, reason))
            return
        self._publish_reports()
        duration = float(samples.times[-1])
        self._diagnostics_publisher.publish(
            accepted_diagnostics(self._stamp(), name, len(samples.times), duration)
        )
        self.get_logger().info(
            f"executing {len(samples.times)} points over {duration:.3f} s from simulated "
            f"time {start_time:.3f} s"
        )

    def destroy_node(self):
        """Release the physics server with the node."""
        self._sim.close()
        return super().destroy_node()


def main(args=None):
    """Entry point of the ``bridge_node`` console script.

    ``ros2 run fivebfive_sim_bridge bridge_node`` runs it.
    """
    return spin_node(SimBridgeNode, 'fivebfive_sim_bridge', args)


if __name__ == '__main__':
    raise SystemExit(main())
