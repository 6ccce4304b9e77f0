"""The planner node's benchmarks: the publish path and bursts of requests.

The publish path, :func:`run` — receipt of a request to ``publish()`` return, for a 10 s plan
sampled at 1 kHz (10 001 points; 100 Hz in quick mode) for each arm given (the youBot, the 7-joint
Panda with its shipped joint_limits.yaml, as ``fivebfive_sim_bridge.demo.robots`` gives the nodes
an arm), three ways in the same run:

* ``cdr`` — the node's default: samples encoded to CDR bytes with numpy
  (``fivebfive_planner.ros.cdr``);
* ``message`` — the node's message-object path (``to_joint_trajectory_msg``,
  ``publish_mode:=message``);
* ``naive`` — the straightforward construction: one ``JointTrajectoryPoint`` per sample, fields
  assigned from numpy rows, ``Duration`` from float seconds.

Each figure is the node's own measurement (``PlannerNode.last_publish_latency``) of a real request
(validation, planning, sampling, the follower's acceptance check, conversion, ``publish()``) with
a raw subscriber in the same process, every arm's and path's requests interleaved; in two
arrangements:
each planner node alone on its own executor and thread, as its console script spins it
(``own executor``: the goals' figures), and all of them with the client on one executor
(``one executor``: every turn of it also serves the other nodes, and the planning thread waits for
it). The acceptance check, the conversion and ``publish()`` alone are timed separately. Goals, on
the youBot's plan: cdr <= 25 ms and >= 4x faster than naive, cdr <= 0.07x naive.

:func:`run_burst` — 200 back-to-back 10-waypoint requests (``sample_period`` 0.01 and 0.001):
requests sent, statuses received (planned, superseded, rejected), plans received, and the time
from the first publish to the last status and the last plan; against the same requests answered
one at a time (each awaited before the next: the median single request, times 200).

Replanning at full speed is ``bench_replan.py``'s.
"""

import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.core import State, plan_5b5
from fivebfive_planner.core.follower_contract import accepted_command
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import (
    to_joint_trajectory_cdr,
    to_joint_trajectory_msg,
    to_waypoints_msg,
    waypoints_for_settings,
)
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import COMMAND_QOS
from fivebfive_planner.ros.spinning import SpinThread, spin_until
from fivebfive_sim_bridge.demo.robots import demo_robot
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

GOAL_MS = 25.0
GOAL_SPEEDUP = 4.0
GOAL_RATIO = 0.07  # cdr / naive, own executor
REPEATS = {'full': 30, 'quick': 1}
BURSTS = {'full': 200, 'quick': 10}
SINGLE_REQUESTS = {'full': 20, 'quick': 1}
SAMPLE_PERIODS = {'full': 0.001, 'quick': 0.01}  # s between the samples of the published plans
# The planners' parameters besides: quick mode's heartbeat is 10 Hz, so that a client hears the
# planner alive within 0.1 s of matching rather than 1 s (a planner without a follower says it is
# ready only at its heartbeat).
PLANNER_PARAMETERS = {'full': {}, 'quick': {'heartbeat_period': 0.1}}
PATHS = ('cdr', 'message', 'naive')
BURST_SAMPLE_PERIODS = (0.01, 0.001)
MIDDLE = (YOUBOT.position_lower + YOUBOT.position_upper) / 2
NAMES = list(YOUBOT.joint_names)
# Six waypoints over 10 s about the middle of the ranges, gentle enough for the youBot's and the
# Panda's limits that the plan keeps its times: an arm of n joints takes the first n columns.
WAYPOINT_TIMES = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0)
WAYPOINT_OFFSETS = (
    np.array(
        [
            [0, 0, 0, 0, 0, 0, 0],
            [1, -1, 1, 0.5, -1, 0.5, -0.5],
            [0.5, 1, -1, 1, 0, -1, 1],
            [-1, 0.5, 0.5, -1, 1, 0.5, 0],
            [0.5, -0.5, 1, 0, 0.5, 0, -1],
            [0, 0, 0, 0, 0, 0, 0],
        ]
    )
    * 0.2
)
DEADLINE = 60.0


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
    def _trajectory_payload(planned, request, settings):
        return naive_msg(planned.stamp, request.frame_id, settings.joint_names, planned.samples)


def waypoints(arm):
    """The publish path's request for ``arm`` (a ``DemoRobot``): 10 s, six waypoints."""
    middle = (arm.limits.position_lower + arm.limits.position_upper) / 2
    msg = JointTrajectory(joint_names=list(arm.joint_names))
    for t, offset in zip(WAYPOINT_TIMES, WAYPOINT_OFFSETS[:, : len(arm.joint_names)]):
        msg.points.append(
            JointTrajectoryPoint(
                positions=(middle + offset).tolist(), time_from_start=Duration(sec=int(t))
            )
        )
    return msg


def planner_parameters(arm, **values):
    """A planner node's overrides for ``arm`` alone (no bridge: the URDF as robot_description)."""
    values.update(arm.planner_parameters())
    if not arm.is_youbot:
        values['robot_description'] = arm.urdf
    return [Parameter(name, value=value) for name, value in values.items()]


def ten_waypoints(k):
    """The k-th request of a burst: 10 waypoints 1.5 s apart, a different motion each time."""
    rng = np.random.default_rng(k)
    return to_waypoints_msg(
        NAMES, 1.5 * np.arange(10), MIDDLE + rng.uniform(-0.3, 0.3, (10, len(NAMES)))
    )


def _median_ms(values):
    return float(np.median(values) * 1e3)


def status_values(status):
    """A DiagnosticStatus's key/values as a dict."""
    return {pair.key: pair.value for pair in status.values}


def quiet(*nodes):
    """Warnings only from ``nodes`` (logger levels are per name and process: use namespaces)."""
    for node in nodes:
        node.get_logger().set_level(rclpy.logging.LoggingSeverity.WARN)


class _Bench:
    """Three planner nodes per arm and a probe, on one executor until :meth:`spin_apart`.

    One node per arm and path, each in its own namespace (``/<arm>/<path>``), each with its
    client (plans kept raw).
    """

    def __init__(self, context, arms, sample_period, parameters):
        self.arms = arms
        self.nodes = {}
        for key, arm in arms.items():
            for path in PATHS:
                node_type = NaivePlannerNode if path == 'naive' else PlannerNode
                mode = {'publish_mode': 'message'} if path == 'message' else {}
                self.nodes[key, path] = node_type(
                    context=context,
                    namespace=f'/{key}/{path}',
                    parameter_overrides=planner_parameters(
                        arm, sample_period=sample_period, **parameters, **mode
                    ),
                )
        quiet(*self.nodes.values())
        self.probe = rclpy.create_node('bench_probe', context=context)
        self.clients = {
            name: PlannerClient(
                self.probe,
                node.get_fully_qualified_name(),
                f'{node.get_namespace()}/waypoints',
                f'{node.get_namespace()}/planned_trajectory',
                raw_plans=True,
            )
            for name, node in self.nodes.items()
        }
        self.direct_received = []
        self.probe.create_subscription(
            JointTrajectory,
            '/direct/planned_trajectory',
            self.direct_received.append,
            COMMAND_QOS,
            raw=True,
        )
        self.direct = self.probe.create_publisher(
            JointTrajectory, '/direct/planned_trajectory', COMMAND_QOS
        )
        self.executor = SingleThreadedExecutor(context=context)
        for node in (*self.nodes.values(), self.probe):
            self.executor.add_node(node)
        self._own = []  # a SpinThread per node spun apart
        self._spin_until(
            lambda: (
                all(
                    c.alive() and c.publisher.get_subscription_count()
                    for c in self.clients.values()
                )
                and self.direct.get_subscription_count()
            )
        )

    def _spin_until(self, predicate, timeout=30.0):
        spin_until(self.executor, predicate, timeout, what="the benchmark's reply")

    def request(self, name, msg):
        """One request through DDS: (receipt-to-publish s, planning ms from the status, points).

        ``name``: the node's ``(arm, path)``.
        """
        client = self.clients[name]
        seen = len(client.plans)
        number = client.send(msg)
        self._spin_until(lambda: client.answered(number) and len(client.plans) > seen)
        values = status_values(client.status(number))
        return (
            self.nodes[name].last_publish_latency,
            float(values['planning_time_ms']),
            int(values['points']),
        )

    def build_and_publish(self, convert, joint_names, samples):
        """Seconds to build the payload, and to publish it on a probe publisher."""
        seen = len(self.direct_received)
        start = time.perf_counter()
        payload = convert((0, 0), '', joint_names, samples)
        built = time.perf_counter()
        self.direct.publish(payload)
        published = time.perf_counter()
        self._spin_until(lambda: len(self.direct_received) > seen)
        return built - start, published - built

    def spin_apart(self):
        """From now on each planner node spins alone on its own executor, in its own thread."""
        for node in self.nodes.values():
            self.executor.remove_node(node)
            executor = SingleThreadedExecutor(context=self.probe.context)
            executor.add_node(node)
            self._own.append(SpinThread(executor, name=node.get_namespace()))

    def close(self):
        for spinner in self._own:
            spinner.stop()
        self.executor.shutdown()
        for node in (*self.nodes.values(), self.probe):
            node.destroy_node()


def in_context(measure):
    """``measure(context)`` with an initialised context of its own, shut down afterwards."""
    context = Context()
    rclpy.init(context=context)
    try:
        return measure(context)
    finally:
        rclpy.try_shutdown(context=context)


def run(quick, robots=('youbot', 'panda')):
    """Measure and print the publish-path table; return the figures (ms) for ``results.json``.

    Parameters
    ----------
    quick : bool
        One request per arm and path of 1001-point plans (after the warm-up): proves the
        benchmark runs, the figures mean little.
    robots : sequence of str
        The arms (``fivebfive_sim_bridge.demo.robots`` keys), each with its three paths.

    Returns
    -------
    dict
        ``repeats``, ``sample_period_s``, ``robots`` (each arm's figures), and the goals'
        verdicts on the youBot's (``goal_met``, ``ratio_goal_met``) when it is among them.
    """
    mode = 'quick' if quick else 'full'
    repeats, sample_period = REPEATS[mode], SAMPLE_PERIODS[mode]
    arms = {key: demo_robot(key) for key in robots}
    figures = {key: {'title': arm.title} for key, arm in arms.items()}

    def measure(context):
        bench = _Bench(context, arms, sample_period, PLANNER_PARAMETERS[mode])
        requests = {key: waypoints(arm) for key, arm in arms.items()}
        try:
            for arrangement in ('shared', 'own'):
                if arrangement == 'own':
                    bench.spin_apart()
                for name in bench.nodes:  # warm-up
                    bench.request(name, requests[name[0]])
                # The arms and paths take turns, so the machine's drift hits them alike.
                rounds = [
                    [bench.request(name, requests[name[0]]) for name in bench.nodes]
                    for _ in range(repeats)
                ]
                prefix = '' if arrangement == 'own' else 'shared_'
                for k, (key, path) in enumerate(bench.nodes):
                    runs = [row[k] for row in rounds]
                    figures[key][f'{prefix}callback_{path}_ms'] = _median_ms(
                        [latency for latency, _, _ in runs]
                    )
                    figures[key][f'{prefix}plan_and_sample_{path}_ms'] = float(
                        np.median([planning for _, planning, _ in runs])
                    )
                    figures[key]['points'] = runs[-1][2]
            for key in arms:
                figures[key].update(_offline_steps(bench, key, requests[key], repeats))
        finally:
            bench.close()

    in_context(measure)
    for arm in figures.values():
        arm['speedup_vs_naive'] = arm['callback_naive_ms'] / arm['callback_cdr_ms']
        for prefix in ('', 'shared_'):
            arm[f'{prefix}ratio_to_naive'] = (
                arm[f'{prefix}callback_cdr_ms'] / arm[f'{prefix}callback_naive_ms']
            )
    results = {'repeats': repeats, 'sample_period_s': sample_period, 'robots': figures}
    youbot = figures.get('youbot')
    if youbot is not None:
        results['goal_met'] = bool(
            youbot['callback_cdr_ms'] <= GOAL_MS and youbot['speedup_vs_naive'] >= GOAL_SPEEDUP
        )
        results['ratio_goal_met'] = bool(youbot['ratio_to_naive'] <= GOAL_RATIO)
    _print_table(results)
    return results


def _offline_steps(bench, key, request, repeats):
    """The acceptance check, each path's conversion and ``publish()`` alone, for arm ``key``."""
    settings = bench.nodes[key, 'cdr'].settings
    request = waypoints_for_settings(request, settings)
    samples = plan_5b5(request.times, request.positions, limits=settings.limits).sample(
        settings.sample_period
    )
    zeros = np.zeros_like(samples.positions[0])
    start_state = State(samples.positions[0], zeros, zeros)
    checks = []
    for _ in range(repeats):
        begin = time.perf_counter()
        accepted_command(samples, start_state, settings.acceptance_rules)
        checks.append(time.perf_counter() - begin)
    figures = {'acceptance_check_ms': _median_ms(checks)}
    for path, convert in (
        ('cdr', to_joint_trajectory_cdr),
        ('message', to_joint_trajectory_msg),
        ('naive', naive_msg),
    ):
        runs = [
            bench.build_and_publish(convert, settings.joint_names, samples) for _ in range(repeats)
        ]
        figures[f'build_{path}_ms'] = _median_ms([build for build, _ in runs])
        figures[f'publish_{path}_ms'] = _median_ms([publish for _, publish in runs])
    return figures


def _print_table(results):
    print(
        f"   10 s plans at {1 / results['sample_period_s']:.0f} Hz; median of "
        f"{results['repeats']} requests per arm and path, all taking turns (ms)"
    )
    print(
        f"   {'arm, path':<22}{'own executor':>14}{'of it: plan+sample':>20}{'one executor':>14}"
        f"{'build':>9}{'publish()':>11}"
    )
    for arm in results['robots'].values():
        for path in PATHS:
            print(
                f"   {arm['title'] + ', ' + path:<22}{arm[f'callback_{path}_ms']:>14.2f}"
                f"{arm[f'plan_and_sample_{path}_ms']:>20.2f}"
                f"{arm[f'shared_callback_{path}_ms']:>14.2f}{arm[f'build_{path}_ms']:>9.2f}"
                f"{arm[f'publish_{path}_ms']:>11.2f}"
            )
    for arm in results['robots'].values():
        print(
            f"   {arm['title']}: {arm['points']} points; of plan+sample, the follower's "
            "acceptance check (core.follower_contract.accepted_command): "
            f"{arm['acceptance_check_ms']:.2f} ms; cdr {arm['speedup_vs_naive']:.1f}x faster "
            "than naive; cdr / naive "
            f"{arm['ratio_to_naive']:.3f} on its own executor, {arm['shared_ratio_to_naive']:.3f}"
            " on one executor with the others"
        )
    if 'goal_met' in results:
        verdict = 'met' if results['goal_met'] else 'NOT met'
        print(
            f"   youBot goal cdr <= {GOAL_MS:.0f} ms and >= {GOAL_SPEEDUP:.0f}x naive: {verdict}"
        )
        verdict = 'met' if results['ratio_goal_met'] else 'NOT met'
        print(f"   youBot goal cdr / naive <= {GOAL_RATIO} on its own executor: {verdict}")


def _burst(context, sample_period, count, singles, parameters):
    """One burst and the one-at-a-time baseline against a fresh planner."""
    planner = PlannerNode(
        context=context,
        namespace='burst',
        parameter_overrides=[
            Parameter(name, value=value)
            for name, value in {'sample_period': sample_period, **parameters}.items()
        ],
    )
    quiet(planner)
    node = rclpy.create_node('burst_client', context=context, namespace='burst')
    client = PlannerClient(node, planner.get_fully_qualified_name(), raw_plans=True)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(planner)
    executor.add_node(node)
    try:
        spin_until(
            executor,
            lambda: client.alive() and client.publisher.get_subscription_count(),
            DEADLINE,
            what='the planner',
        )
        single = []
        for k in range(singles):
            start = time.perf_counter()
            client.send(ten_waypoints(k))
            spin_until(
                executor,
                lambda: client.answered() and len(client.plans) == client.sent,
                DEADLINE,
                what='an answer',
            )
            single.append(time.perf_counter() - start)
        first, plans_before = client.sent + 1, len(client.plans)
        start = time.perf_counter()
        for k in range(count):
            client.send(ten_waypoints(singles + k))
        last_status = last_plan = None
        deadline = time.monotonic() + DEADLINE
        while last_status is None or last_plan is None:
            if time.monotonic() > deadline:
                raise RuntimeError(f"benchmark: the burst was not answered in {DEADLINE} s")
            executor.spin_once(timeout_sec=0.01)
            statuses = [client.status(n) for n in range(first, client.sent + 1)]
            if last_status is None and all(statuses):
                last_status = time.perf_counter() - start
            planned = sum(s is not None and s.level == DiagnosticStatus.OK for s in statuses)
            if last_status is not None and len(client.plans) - plans_before >= planned:
                last_plan = time.perf_counter() - start
        levels = [client.status(n).level for n in range(first, client.sent + 1)]
        return {
            'sent': count,
            'statuses': len(levels),
            'planned': levels.count(DiagnosticStatus.OK),
            'superseded': levels.count(DiagnosticStatus.WARN),
            'rejected': levels.count(DiagnosticStatus.ERROR),
            'plans_received': len(client.plans) - plans_before,
            'extra_statuses': len(client.extra_statuses),
            'to_last_status_s': last_status,
            'to_last_plan_s': last_plan,
            'one_at_a_time_s': float(np.median(single)) * count,
        }
    finally:
        executor.shutdown()
        planner.destroy_node()
        node.destroy_node()


def run_burst(quick):
    """Bursts of requests at both sample periods: print the table, return the figures."""
    mode = 'quick' if quick else 'full'
    count, singles, parameters = BURSTS[mode], SINGLE_REQUESTS[mode], PLANNER_PARAMETERS[mode]
    results = {
        f'{period:g}': in_context(
            lambda context, p=period: _burst(context, p, count, singles, parameters)
        )
        for period in BURST_SAMPLE_PERIODS
    }
    print(
        f"   {count} back-to-back 10-waypoint requests (one planner, one client, one "
        "SingleThreadedExecutor)"
    )
    print(
        f"   {'sample_period':<15}{'sent':>6}{'statuses':>10}{'planned':>9}{'superseded':>12}"
        f"{'rejected':>10}{'plans':>7}{'last status':>13}{'last plan':>11}{'one by one':>12}"
    )
    for period, row in results.items():
        print(
            f"   {period + ' s':<15}{row['sent']:>6}{row['statuses']:>10}{row['planned']:>9}"
            f"{row['superseded']:>12}{row['rejected']:>10}{row['plans_received']:>7}"
            f"{row['to_last_status_s']:>12.3f}s{row['to_last_plan_s']:>10.3f}s"
            f"{row['one_at_a_time_s']:>11.2f}s"
        )
    return results


if __name__ == '__main__':
    run(quick=False)
    run_burst(quick=False)
