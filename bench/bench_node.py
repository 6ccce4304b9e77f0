"""The planner node's publish path: waypoint callback entry to ``publish()`` return, 10 001 points.

A 10 s youBot plan sampled at 1 kHz, published three ways in the same run:

* ``cdr`` — the node's default: samples encoded to CDR bytes with numpy
  (``fivebfive_planner.cdr``);
* ``message`` — the node's message-object path (``to_joint_trajectory_msg``,
  ``publish_mode:=message``);
* ``naive`` — the straightforward construction: one ``JointTrajectoryPoint`` per sample, fields
  assigned from numpy rows, ``Duration`` from float seconds.

Each figure is the node's own measurement (``PlannerNode.last_publish_latency``) of a real callback
(validation, planning, sampling, conversion, ``publish()``) with a raw subscriber in the same
process; the conversion and ``publish()`` alone are timed separately. Goal: cdr <= 25 ms and >= 4x
faster than naive.
"""

import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from fivebfive_planner.conversions import (
    to_joint_trajectory_cdr,
    to_joint_trajectory_msg,
    waypoints_from_msg,
)
from fivebfive_planner.core import plan_5b5
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.planner_node import PlannerNode
from fivebfive_planner.qos import COMMAND_QOS
from fivebfive_planner.spinning import spin_until
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

GOAL_MS = 25.0
GOAL_SPEEDUP = 4.0
REPEATS = {'full': 30, 'quick': 2}
SAMPLE_PERIOD = 0.001
# Six waypoints over 10 s, gentle enough for the youBot's limits that the plan keeps its times.
WAYPOINT_TIMES = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0)
WAYPOINT_OFFSETS = (
    np.array(
        [
            [0, 0, 0, 0, 0],
            [1, -1, 1, 0.5, -1],
            [0.5, 1, -1, 1, 0],
            [-1, 0.5, 0.5, -1, 1],
            [0.5, -0.5, 1, 0, 0.5],
            [0, 0, 0, 0, 0],
        ]
    )
    * 0.2
)


def naive_msg(stamp, frame_id, joint_names, samples):
    """What a first version of the node would write: a Python loop over the samples."""
    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp[0]), int(stamp[1])
    msg.header.frame_id = frame_id
    msg.joint_names = list(joint_names)
    for k in range(len(samples.times)):
        point = JointTrajectoryPoint()
        point.positions = samples.positions[k].tolist()
        point.velocities = samples.velocities[k].tolist()
        point.accelerations = samples.accelerations[k].tolist()
        t = float(samples.times[k])
        point.time_from_start = Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
        msg.points.append(point)
    return msg


class NaivePlannerNode(PlannerNode):
    """The planner node with the naive message construction in place of its payload step."""

    @staticmethod
    def _trajectory_payload(request, samples, settings):
        return naive_msg(request.stamp, request.frame_id, settings.joint_names, samples)


def waypoints():
    middle = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
    msg = JointTrajectory(joint_names=list(YOUBOT.joint_names))
    for t, offset in zip(WAYPOINT_TIMES, WAYPOINT_OFFSETS):
        msg.points.append(
            JointTrajectoryPoint(
                positions=(middle + offset).tolist(), time_from_start=Duration(sec=int(t))
            )
        )
    return msg


def _median_ms(values):
    return float(np.median(values) * 1e3)


class _Bench:
    """Three planner nodes and a probe, on one executor.

    One node per path, each in its own namespace.
    """

    def __init__(self, context):
        overrides = [Parameter('sample_period', value=SAMPLE_PERIOD)]
        self.nodes = {
            'cdr': PlannerNode(context=context, namespace='cdr', parameter_overrides=overrides),
            'message': PlannerNode(
                context=context,
                namespace='message',
                parameter_overrides=overrides + [Parameter('publish_mode', value='message')],
            ),
            'naive': NaivePlannerNode(
                context=context, namespace='naive', parameter_overrides=overrides
            ),
        }
        for node in self.nodes.values():
            node.get_logger().set_level(rclpy.logging.LoggingSeverity.WARN)
        self.probe = rclpy.create_node('bench_probe', context=context)
        self.received = {mode: [] for mode in (*self.nodes, 'direct')}
        self.publishers = {}
        for mode in self.nodes:
            self.probe.create_subscription(
                JointTrajectory,
                f'/{mode}/planned_trajectory',
                self.received[mode].append,
                COMMAND_QOS,
                raw=True,
            )
            self.publishers[mode] = self.probe.create_publisher(
                JointTrajectory, f'/{mode}/waypoints', COMMAND_QOS
            )
        self.probe.create_subscription(
            JointTrajectory,
            '/direct/planned_trajectory',
            self.received['direct'].append,
            COMMAND_QOS,
            raw=True,
        )
        self.direct = self.probe.create_publisher(
            JointTrajectory, '/direct/planned_trajectory', COMMAND_QOS
        )
        self.diagnostics = []
        self.probe.create_subscription(
            DiagnosticArray, '/diagnostics', self.diagnostics.append, COMMAND_QOS
        )
        self.executor = SingleThreadedExecutor(context=context)
        for node in (*self.nodes.values(), self.probe):
            self.executor.add_node(node)
        self._spin_until(
            lambda: (
                all(p.get_subscription_count() for p in self.publishers.values())
                and self.direct.get_subscription_count()
                and self.probe.count_publishers('/naive/planned_trajectory')
            )
        )

    def _spin_until(self, predicate, timeout=30.0):
        spin_until(self.executor, predicate, timeout, what="the benchmark's reply")

    def callback(self, mode, msg):
        """One request through DDS: (entry-to-publish s, planning ms from the diagnostics)."""
        seen, reports = len(self.received[mode]), len(self.diagnostics)
        self.publishers[mode].publish(msg)
        self._spin_until(
            lambda: len(self.received[mode]) > seen and len(self.diagnostics) > reports
        )
        values = {pair.key: pair.value for pair in self.diagnostics[-1].status[0].values}
        return (
            self.nodes[mode].last_publish_latency,
            float(values['planning_time_ms']),
            int(values['points']),
        )

    def build_and_publish(self, convert, samples):
        """Seconds to build the payload, and to publish it on a probe publisher."""
        seen = len(self.received['direct'])
        start = time.perf_counter()
        payload = convert((0, 0), '', YOUBOT.joint_names, samples)
        built = time.perf_counter()
        self.direct.publish(payload)
        published = time.perf_counter()
        self._spin_until(lambda: len(self.received['direct']) > seen)
        return built - start, published - built

    def close(self):
        self.executor.shutdown()
        for node in (*self.nodes.values(), self.probe):
            node.destroy_node()


def run(quick):
    """Measure and print the table; return the figures (ms) for ``results.json``.

    Parameters
    ----------
    quick : bool
        Two repeats only: proves the benchmark runs, the figures mean little.

    Returns
    -------
    dict
    """
    repeats = REPEATS['quick' if quick else 'full']
    context = Context()
    rclpy.init(context=context)
    bench = _Bench(context)
    msg = waypoints()
    results = {'repeats': repeats}
    try:
        for mode in bench.nodes:
            runs = [bench.callback(mode, msg) for _ in range(repeats + 1)][
                1:
            ]  # the first warms up
            results[f'callback_{mode}_ms'] = _median_ms([latency for latency, _, _ in runs])
            results[f'plan_and_sample_{mode}_ms'] = float(
                np.median([planning for _, planning, _ in runs])
            )
            results['points'] = runs[-1][2]
        settings = bench.nodes['cdr'].settings
        request = waypoints_from_msg(
            msg,
            settings.joint_names,
            settings.position_lower,
            settings.position_upper,
            settings.max_waypoints,
        )
        samples = plan_5b5(request.times, request.positions, limits=settings.limits).sample(
            SAMPLE_PERIOD
        )
        for mode, convert in (
            ('cdr', to_joint_trajectory_cdr),
            ('message', to_joint_trajectory_msg),
            ('naive', naive_msg),
        ):
            runs = [bench.build_and_publish(convert, samples) for _ in range(repeats)]
            results[f'build_{mode}_ms'] = _median_ms([build for build, _ in runs])
            results[f'publish_{mode}_ms'] = _median_ms([publish for _, publish in runs])
    finally:
        bench.close()
        rclpy.try_shutdown(context=context)

    results['speedup_vs_naive'] = results['callback_naive_ms'] / results['callback_cdr_ms']
    results['goal_met'] = bool(
        results['callback_cdr_ms'] <= GOAL_MS and results['speedup_vs_naive'] >= GOAL_SPEEDUP
    )
    _print_table(results)
    return results


def _print_table(results):
    print(
        f"   10 s youBot plan at {1 / SAMPLE_PERIOD:.0f} Hz: {results['points']} points; "
        f"median of {results['repeats']} runs (ms)"
    )
    print(
        f"   {'path':<10}{'callback->publish':>19}{'of it: plan+sample':>20}"
        f"{'build':>9}{'publish()':>11}"
    )
    for mode in ('cdr', 'message', 'naive'):
        print(
            f"   {mode:<10}{results[f'callback_{mode}_ms']:>19.2f}"
            f"{results[f'plan_and_sample_{mode}_ms']:>20.2f}{results[f'build_{mode}_ms']:>9.2f}"
            f"{results[f'publish_{mode}_ms']:>11.2f}"
        )
    verdict = 'met' if results['goal_met'] else 'NOT met'
    print(
        f"   cdr is {results['speedup_vs_naive']:.1f}x faster than naive; "
        f"goal <= {GOAL_MS:.0f} ms and >= {GOAL_SPEEDUP:.0f}x: {verdict}"
    )


if __name__ == '__main__':
    run(quick=False)
