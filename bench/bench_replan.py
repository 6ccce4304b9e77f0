"""Replanning at full speed: a request that takes the moving arm over, with a real-time bridge.

:func:`run_replan` — a real-time bridge, the planner and a client in one process: a request sent
while joint 1 moves at >= 1.45 rad/s (limit 1.57) takes the arm over. Figures: how many takeovers
the bridge accepted, the takeover delay (request sent -> the plan's stamp), the largest velocity
change between two joint_states around the switch as a fraction of what ``max_acceleration`` allows
in a state period, and the same figure during the first motion away from the switch (the
baseline); with simulated-time stamps (``publish_clock``, ``use_sim_time``) and with node-clock
stamps, the two taking turns. Each run has a cell (context, nodes, thread) of its own; once its
takeover is over (the first motion preempted, or the second refused) it only waits for the second
motion's end, and the next run starts beside it: the two share no topic (namespaces
``/replan/sim`` and ``/replan/clock``; only the simulated-time bridge publishes ``/clock``).
"""

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import rclpy
from bench_node import DEADLINE, NAMES, in_context, quiet, status_values
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.client.planner_client import PlannerClient
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import to_waypoints_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import STATE_CLIENT_QOS, STATUS_QOS
from fivebfive_planner.ros.spinning import spin_until
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

REPLANS = {'full': 5, 'quick': 1}
# The replanning motion: joint 1 sweeps 2.6 rad from the candle pose (velocity-limited in the
# middle), then is sent back while at full speed.
CANDLE = YOUBOT.candle_positions
FAR = CANDLE + np.array([2.6, 0.3, 0.4, -0.3, 0.5])
BACK = CANDLE + np.array([0.4, -0.2, 0.2, 0.2, -0.4])
FULL_SPEED = 1.45  # rad/s of joint 1 at which the new request is sent
STATE_PERIOD = 0.01  # s of simulated time between the bridge's joint_states


class _Cell:
    """A real-time bridge, a planner and a client, on one executor (how tests run them).

    ``time_base`` 'sim': the bridge publishes /clock, the planner uses it (stamps are simulated
    time); 'clock': both stamp with the node clock. The nodes are in the namespace
    ``/replan/<time_base>``.
    """

    def __init__(self, context, time_base):
        sim_time = time_base == 'sim'
        namespace = f'/replan/{time_base}'
        self.bridge = SimBridgeNode(
            context=context,
            namespace=namespace,
            parameter_overrides=[Parameter('publish_clock', value=sim_time)],
        )
        self.planner = PlannerNode(
            context=context,
            namespace=namespace,
            parameter_overrides=[Parameter('use_sim_time', value=sim_time)],
        )
        quiet(self.bridge, self.planner)
        self.node = rclpy.create_node('replan_client', context=context, namespace=namespace)
        self.client = PlannerClient(self.node, self.planner.get_fully_qualified_name())
        self.states, self.reports, self.refusals = [], [], []
        self.node.create_subscription(
            JointState, 'joint_states', self.states.append, STATE_CLIENT_QOS
        )
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, STATUS_QOS
        )
        self.executor = SingleThreadedExecutor(context=context)
        for node in (self.bridge, self.planner, self.node):
            self.executor.add_node(node)
        self.spin_until(
            lambda: (
                self.client.alive()
                and self.client.publisher.get_subscription_count()
                and self.planner._follower.timeline is not None
            )
        )

    def _on_diagnostics(self, msg):
        bridge = self.bridge.get_fully_qualified_name()
        self.reports.extend(s for s in msg.status if s.name == f'{bridge}: execution')
        self.refusals.extend(
            s.message
            for s in msg.status
            if s.name == f'{bridge}: trajectory' and s.level != DiagnosticStatus.OK
        )

    def spin_until(self, predicate):
        spin_until(self.executor, predicate, DEADLINE, what='the replanning run', step=0.005)

    def request(self, msg):
        number = self.client.send(msg)
        sent = self.planner.get_clock().now().nanoseconds
        self.spin_until(lambda: self.client.answered(number))
        return self.client.status(number), sent

    def commanded_speed(self):
        """Joint 1's commanded velocity now (the planner's timeline and clock): no state lag."""
        timeline = self.planner._follower.timeline
        now = self.planner.get_clock().now().seconds_nanoseconds()
        return 0.0 if timeline is None else float(timeline.state_at(now).velocities[0])

    def close(self):
        self.executor.shutdown()
        for node in (self.node, self.planner, self.bridge):
            node.destroy_node()


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _largest_steps(states, window):
    """Largest velocity and position change between states in ``window``, as limit fractions."""
    positions = np.array([s.position for s in states])[window]
    velocities = np.array([s.velocity for s in states])[window]
    velocity = np.abs(np.diff(velocities, axis=0)) / (YOUBOT.max_acceleration * STATE_PERIOD)
    position = np.abs(np.diff(positions, axis=0)) / (YOUBOT.max_velocity * STATE_PERIOD)
    return float(velocity.max()), float(position.max())


def _replan_once(context, time_base, handed_over):
    """One takeover at full speed: its figures, or ``accepted`` False and the bridge's reason.

    Sets ``handed_over`` (a threading.Event) once the takeover is over, and when it fails.
    """
    try:
        return _takeover(context, time_base, handed_over)
    finally:
        handed_over.set()


def _takeover(context, time_base, handed_over):
    cell = _Cell(context, time_base)
    try:
        first, _ = cell.request(to_waypoints_msg(NAMES, [0.0, 0.0], [CANDLE, FAR]))
        if first.level != DiagnosticStatus.OK:
            raise RuntimeError(f"benchmark: the first motion was refused: {first.message}")
        cell.spin_until(lambda: cell.commanded_speed() >= FULL_SPEED)
        speed = cell.commanded_speed()
        second, sent = cell.request(to_waypoints_msg(NAMES, [1.5, 3.0], [BACK + 0.3, BACK]))
        if second.level != DiagnosticStatus.OK:
            raise RuntimeError(f"benchmark: the planner refused the takeover: {second.message}")
        cell.spin_until(lambda: cell.reports or cell.refusals)
        handed_over.set()  # from here on the run only waits for the second motion's end
        cell.spin_until(lambda: len(cell.reports) >= 2 or cell.refusals)
        if cell.refusals:
            return {'accepted': False, 'reason': cell.refusals[0]}
        sec, _, nanosec = status_values(second)['stamp'].partition('.')
        takeover = int(sec) * 1_000_000_000 + int(nanosec)
        cell.spin_until(lambda: _stamp_ns(cell.states[-1]) > takeover + 1_000_000_000)
        stamps = np.array([_stamp_ns(state) for state in cell.states])
        switch = int(np.argmax(stamps >= takeover))  # the bridge's stamp base, as the plan's
        at_switch = _largest_steps(cell.states, slice(max(switch - 50, 1), switch + 50))
        before = _largest_steps(cell.states, slice(1, max(switch - 60, 2)))
        return {
            'accepted': [s.level for s in cell.reports[:2]]
            == [DiagnosticStatus.WARN, DiagnosticStatus.OK],
            'speed_at_request': speed,
            'takeover_delay_s': (takeover - sent) / 1e9,
            'velocity_step_at_switch': at_switch[0],
            'position_step_at_switch': at_switch[1],
            'velocity_step_before': before[0],
        }
    finally:
        cell.close()


def _replan_summary(runs):
    accepted = [run for run in runs if run['accepted']]
    summary = {'runs': runs, 'accepted': len(accepted), 'count': len(runs)}
    if accepted:
        for key in (
            'speed_at_request',
            'takeover_delay_s',
            'velocity_step_at_switch',
            'position_step_at_switch',
            'velocity_step_before',
        ):
            summary[key] = float(np.median([run[key] for run in accepted]))
        summary['worst_velocity_step_at_switch'] = max(
            run['velocity_step_at_switch'] for run in accepted
        )
    return summary


def _runs_in_turn(bases):
    """:func:`_replan_once` for each of ``bases`` in order, each run beside the one before's end.

    A run starts once the one before has handed over and the one before that has ended: at most
    two at a time, of different time bases when the bases alternate. Returns the runs' figures.
    """
    futures = []
    with ThreadPoolExecutor(2) as pool:
        for base in bases:
            if len(futures) >= 2:
                futures[-2].result()
            handed_over = threading.Event()
            futures.append(
                pool.submit(
                    in_context, lambda context, b=base, e=handed_over: _replan_once(context, b, e)
                )
            )
            handed_over.wait()
        return [future.result() for future in futures]


def run_replan(quick):
    """Replanning at full speed, a few runs per time base: print the table, return the figures."""
    count = REPLANS['quick' if quick else 'full']
    bases = ('sim', 'clock')
    runs = _runs_in_turn(bases * count)
    results = {base: _replan_summary(runs[k :: len(bases)]) for k, base in enumerate(bases)}
    print(
        f"   a request while joint 1 moves at >= {FULL_SPEED} rad/s (limit 1.571), real-time "
        f"bridge in process, {count} runs per time base; velocity change per state as a fraction "
        f"of max_acceleration x {STATE_PERIOD} s, position step of max_velocity x {STATE_PERIOD} s"
    )
    print(
        f"   {'stamps':<24}{'taken over':>11}{'delay':>8}{'dv at switch':>14}{'worst':>7}"
        f"{'dv before':>11}{'dq at switch':>14}"
    )
    labels = {'sim': 'simulated (/clock)', 'clock': 'node clock'}
    for base, row in results.items():
        line = f"   {labels[base]:<24}{row['accepted']:>6} of {row['count']:<2}"
        if row['accepted']:
            line += (
                f"{row['takeover_delay_s']:>7.3f}s{row['velocity_step_at_switch']:>14.2f}"
                f"{row['worst_velocity_step_at_switch']:>7.2f}{row['velocity_step_before']:>11.2f}"
                f"{row['position_step_at_switch']:>14.2f}"
            )
        print(line)
        for run in row['runs']:
            if not run['accepted']:
                print(f"      refused by the bridge: {run.get('reason', 'no execution report')}")
    return results


if __name__ == '__main__':
    run_replan(quick=False)
