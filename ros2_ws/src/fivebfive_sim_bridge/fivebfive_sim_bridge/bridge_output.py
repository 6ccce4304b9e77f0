"""What the bridge node publishes, in the order of events and in the bridge's stamp base.

:class:`BridgeOutput` owns the bridge's publishers and turns what the simulator worker reports
into messages: the state batches (``joint_states``, ``tool_position``, ``tf``, ``/clock``), the
execution reports and statuses on ``/diagnostics``, the command timeline on
``commanded_trajectory``, the rules it applies on ``follower_contract``, the URDF it simulates on
``robot_description`` and its fixed joints on ``tf_static``.
Stamps are simulated time with ``publish_clock``, else the system clock the worker read. The node
(:mod:`fivebfive_sim_bridge.bridge_node`) decides when; the messages themselves come from
:mod:`fivebfive_sim_bridge.conversions`, the transforms from
:mod:`fivebfive_sim_bridge.link_transforms`.
"""

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.node.conversions import (
    FollowerTimeBase,
    diagnostic_array,
    follower_contract_status,
)
from std_msgs.msg import String

from .bridge_topics import (
    CLOCK,
    COMMANDED_TRAJECTORY,
    DIAGNOSTICS,
    FOLLOWER_CONTRACT,
    JOINT_STATES,
    ROBOT_DESCRIPTION,
    TF,
    TF_STATIC,
    TOOL_POSITION,
)
from .conversions import (
    StateEncoder,
    accepted_diagnostics,
    command_timeline_cdr,
    rejected_diagnostics,
    report_diagnostics,
    stamp_msg,
)
from .link_transforms import LinkTransforms


class BridgeOutput:
    """The bridge's publishers, and what it publishes on them.

    Parameters
    ----------
    node : SimBridgeNode
        Its ``settings`` (``publish_clock``, ``frame_id``, ``robot``), logger and clock are used.
    sim : SimWorker
        The simulator's proxy: joint names, time, reports and the command timeline.

    The URDF is published on ``robot_description`` once, here, and its fixed joints on
    ``tf_static`` with the first state (both transient local: late joiners get them).
    """

    def __init__(self, node, sim):
        self._node, self._sim = node, sim
        settings = node.settings
        # The full name: several bridges (one per arm, in namespaces) share /diagnostics.
        self._status_prefix = node.get_fully_qualified_name()
        self._encoder = StateEncoder(sim.published_joint_names, settings.frame_id)
        self._joint_state_publisher = JOINT_STATES.create(node)
        self._tool_publisher = TOOL_POSITION.create(node)
        self._diagnostics_publisher = DIAGNOSTICS.create(node)
        self._clock_publisher = CLOCK.create(node) if settings.publish_clock else None
        self._timeline_publisher = COMMANDED_TRAJECTORY.create(node)
        self._contract_publisher = FOLLOWER_CONTRACT.create(node)
        self._description_publisher = ROBOT_DESCRIPTION.create(node)
        self._description_publisher.publish(String(data=settings.robot.urdf))
        self._transforms = LinkTransforms(sim.link_tree)
        self._tf_publisher = TF.create(node)
        self._static_tf_publisher = TF_STATIC.create(node)
        self._static_tf_published = False
        self._published_timeline = None
        self._start_announced = False

    def contract(self, rules):
        """Publish the rules the simulator applies, so that a planner's OK means accepted.

        With them the time base of the bridge's stamps, so a planner can tell whether it reads
        them on the same clock.
        """
        settings = self._node.settings
        time_base = FollowerTimeBase(
            'simulated' if settings.publish_clock else 'system', settings.real_time_factor
        )
        self._contract_publisher.publish(
            follower_contract_status(f"{self._status_prefix}: follower contract", rules, time_base)
        )

    @property
    def state_publishers(self):
        """tuple: the state streams' publishers (fast mode waits for their readers)."""
        return (self._joint_state_publisher, self._tool_publisher)

    @property
    def event_publishers(self):
        """tuple: the reports' and the timeline's publishers (a stopping bridge waits for them)."""
        return (self._diagnostics_publisher, self._timeline_publisher)

    # -- stamps ----------------------------------------------------------------------------------
    def stamp(self, snapshot, sim_time=None):
        """``(sec, nanosec)`` in the bridge's stamp base: simulated time or the node clock.

        ``sim_time`` (s, default the snapshot's) with ``publish_clock``, else the snapshot's
        clock.
        """
        if self._node.settings.publish_clock:
            return _stamp_of(snapshot.time if sim_time is None else sim_time)
        return divmod(snapshot.clock_ns, 10**9)

    def stamp_now(self):
        """``(sec, nanosec)`` of now in the bridge's stamp base."""
        if self._node.settings.publish_clock:
            return _stamp_of(self._sim.time)
        return self._node.get_clock().now().seconds_nanoseconds()

    # -- states ----------------------------------------------------------------------------------
    def publish_states(self, batch):
        """Publish a batch of states, each with its ``/clock`` first when the bridge has one."""
        publish_clock = self._node.settings.publish_clock
        encoder = self._encoder
        stamps_ns = (
            np.round(batch.times * 1e9).astype(np.int64) if publish_clock else batch.clock_ns
        )
        origins, orientations = batch.link_origins, batch.link_orientations
        if not self._static_tf_published:
            self._static_tf_publisher.publish(
                self._transforms.static_message(int(stamps_ns[0]), origins[0], orientations[0])
            )
            self._static_tf_published = True
        transforms = self._transforms.messages(stamps_ns, origins, orientations)
        rows = zip(
            stamps_ns.tolist(),
            batch.positions.tolist(),
            batch.velocities.tolist(),
            batch.efforts.tolist(),
            batch.tool_positions.tolist(),
            transforms,
        )
        for stamp_ns, positions, velocities, efforts, tool, tf in rows:
            stamp = divmod(stamp_ns, 10**9)
            if self._clock_publisher is not None:
                self._clock_publisher.publish(encoder.clock(stamp))
            self._joint_state_publisher.publish(
                encoder.joint_state(stamp, positions, velocities, efforts)
            )
            self._tool_publisher.publish(encoder.tool_position(stamp, tool))
            self._tf_publisher.publish(tf)

    # -- what happened ---------------------------------------------------------------------------
    def publish_events(self, snapshot, reason=''):
        """Publish the reports taken since the last call, then the timeline if it changed."""
        self._publish_reports(snapshot, reason)
        self._publish_timeline(snapshot)

    def _publish_timeline(self, snapshot):
        """Publish the command from the snapshot's time on when it changed."""
        if snapshot.timeline_version == self._published_timeline:
            return
        self._timeline_publisher.publish(
            command_timeline_cdr(
                self.stamp(snapshot), self._sim.joint_names, self._sim.command_timeline()
            )
        )
        self._published_timeline = snapshot.timeline_version

    def _publish_reports(self, snapshot, reason):
        logger = self._node.get_logger()
        for report in self._sim.take_reports():
            self._diagnostics_publisher.publish(
                report_diagnostics(
                    stamp_msg(self.stamp(snapshot, report.end_time)),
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
                logger.info(line)
            else:
                logger.warning(line)

    # -- statuses --------------------------------------------------------------------------------
    def _publish_status(self, task, level, message, values, stamp):
        """A ``/diagnostics`` status named ``<node>: <task>``."""
        self._diagnostics_publisher.publish(
            diagnostic_array(
                stamp_msg(stamp), f"{self._status_prefix}: {task}", level, message, values
            )
        )

    def start_message(self):
        """Where the arm started: ``(positions, log line)``."""
        positions = np.asarray(self._node.settings.initial_positions)
        where = np.array2string(positions, precision=4, separator=', ')
        return positions, f"started at rest at {where} rad (initial_positions), simulated time 0"

    def ready_message(self):
        """The start-up log line: the arm, its joints, the step, the pace and the topics."""
        settings, node = self._node.settings, self._node
        model = settings.robot.model
        return (
            f"ready: {model.name} from {settings.robot.source}, tip {model.tip_link}, joints "
            f"{list(self._sim.published_joint_names)}, step {settings.time_step} s, real-time "
            f"factor {settings.real_time_factor}, {node.resolve_topic_name('planned_trajectory')}"
            f" -> {node.resolve_topic_name('joint_states')}"
        )

    def announce_start(self):
        """Say where the arm started on ``/diagnostics``, once a reader is there to hear it.

        A restarted bridge starts afresh from ``initial_positions``; ``/diagnostics`` is volatile,
        so the status waits for its first reader (the log says it at once).
        """
        if self._start_announced or not self._diagnostics_publisher.get_subscription_count():
            return
        self._start_announced = True
        positions, message = self.start_message()
        values = {
            f'position.{name}': repr(float(q)) for name, q in zip(self._sim.joint_names, positions)
        }
        self._publish_status('start', DiagnosticStatus.OK, message, values, self.stamp_now())

    def accepted(self, snapshot, samples, start_time):
        """The OK status of a trajectory accepted to start at ``start_time`` (s), logged too."""
        points, duration = len(samples.times), float(samples.times[-1])
        self._diagnostics_publisher.publish(
            accepted_diagnostics(
                stamp_msg(self.stamp(snapshot)),
                f"{self._status_prefix}: trajectory",
                points,
                duration,
            )
        )
        self._node.get_logger().info(
            f"executing {points} points over {duration:.3f} s from simulated time "
            f"{start_time:.3f} s"
        )

    def simulation_stopped(self, error):
        """The ERROR status (and log line) of a simulator worker that died."""
        self._node.get_logger().error(f"the simulation stopped: {error}")
        self._publish_status(
            'simulation',
            DiagnosticStatus.ERROR,
            f"simulation stopped: {error}",
            {},
            self._node.get_clock().now().seconds_nanoseconds(),
        )

    def rejected(self, reason, stamp):
        """The ERROR status of a rejected trajectory, logged too."""
        self._node.get_logger().warning(f"rejected planned_trajectory: {reason}")
        self._diagnostics_publisher.publish(
            rejected_diagnostics(stamp_msg(stamp), f"{self._status_prefix}: trajectory", reason)
        )


def _stamp_of(sim_time):
    """``(sec, nanosec)`` of a simulated time (s), rounded to the nanosecond."""
    return divmod(round(sim_time * 1e9), 10**9)
