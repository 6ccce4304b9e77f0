"""End-to-end check of the containerised nodes: waypoints in, the arm at the last waypoint out.

Run next to a planner node and a bridge node (``docker/test.sh`` starts it in a third container
that shares their network and IPC namespaces)::

    python check_client.py [--sample-period S] [--timeout S] [--tolerance RAD]

Steps, each printed as it passes:

1. the bridge's ``joint_states`` arrive and name every arm joint; the planner subscribes
   ``waypoints`` and the bridge ``planned_trajectory``;
2. a malformed ``waypoints`` message (times not increasing) is published and must not be planned;
3. waypoints from the arm's present pose through two via poses to a final pose (offsets from the
   upright "candle" pose, well inside the joint ranges) are published; the ``planned_trajectory``
   that follows must start and end at the first and last waypoints, its times increasing in steps
   of ``--sample-period`` when given (which proves a ROS argument reached the planner);
4. the arm must start moving within ``MOVE_TIMEOUT_S`` (else the waypoints are published again:
   the client cannot see whether the planner has matched the bridge yet, up to ``PLAN_ATTEMPTS``
   times);
5. ``joint_states`` must reach the last waypoint within ``--tolerance`` on every joint and stay
   there for ``SETTLE_S`` seconds, before the planned duration plus ``--timeout`` has passed.

Exit status 0 when every step passed, 1 otherwise (with the reason on stderr).
"""

import argparse
import sys
import time

import numpy as np
import rclpy
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import seconds, to_waypoints_msg
from fivebfive_planner.ros.spinning import WaitTimeout, spin_for, spin_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

JOINT_NAMES = YOUBOT.joint_names
# DH angles (rad) of the upright pose; the waypoints are offsets from it.
CANDLE = YOUBOT.candle_positions
VIA_OFFSETS = np.array(
    [
        [0.5, -0.3, 0.4, -0.3, 0.6],
        [-0.4, 0.25, -0.35, 0.35, -0.5],
        [0.3, -0.2, 0.3, -0.25, 0.4],
    ]
)
SEGMENT_S = 2.0
SETTLE_S = 0.5
STARTUP_TIMEOUT_S = 30.0
DISCOVERY_SETTLE_S = 3.0
# A plan the bridge executes moves the arm this far (rad) within MOVE_TIMEOUT_S (s); else it is
# published again, up to PLAN_ATTEMPTS times in all.
MOVED_RAD = 0.05
MOVE_TIMEOUT_S = 3.0
PLAN_ATTEMPTS = 3


class CheckFailed(RuntimeError):
    """A step of the check did not pass."""


class Client:
    """Keeps the latest joint state and every planned trajectory, spinning one node."""

    def __init__(self):
        self.node = rclpy.create_node('fivebfive_container_check')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.joint_state = None
        self.joint_state_count = 0
        self.plans = []
        self.node.create_subscription(
            JointState, 'joint_states', self._on_joint_state, qos_profile_sensor_data
        )
        self.node.create_subscription(
            JointTrajectory,
            'planned_trajectory',
            self.plans.append,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        )
        # Transient local is compatible with volatile and transient-local subscriptions alike.
        self.waypoints = self.node.create_publisher(
            JointTrajectory,
            'waypoints',
            QoSProfile(
                depth=10,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        )

    def _on_joint_state(self, msg):
        self.joint_state = msg
        self.joint_state_count += 1

    def spin_until(self, condition, timeout_s, what):
        """Spin until ``condition()`` holds; raise CheckFailed after ``timeout_s`` seconds."""
        try:
            spin_until(self.executor, condition, timeout_s, what=what, step=0.05)
        except WaitTimeout as error:
            raise CheckFailed(str(error)) from None

    def spin_for(self, seconds):
        """Spin the node for ``seconds`` seconds."""
        spin_for(self.executor, seconds, step=0.05)

    def arm_positions(self):
        """Arm joint positions (5,), rad, from the latest joint state, in JOINT_NAMES order."""
        index = {name: i for i, name in enumerate(self.joint_state.name)}
        missing = [name for name in JOINT_NAMES if name not in index]
        if missing:
            raise CheckFailed(
                f'joint_states lacks joints {missing}; names {list(self.joint_state.name)}'
            )
        return np.array([self.joint_state.position[index[name]] for name in JOINT_NAMES])


def check_plan(plan, waypoints, sample_period):
    """Check a planned trajectory against the waypoints; return its duration, s.

    Raise CheckFailed unless plan starts and ends at the waypoints' ends, sampled every
    sample_period seconds (the last step may be shorter).
    """
    if tuple(plan.joint_names) != JOINT_NAMES:
        raise CheckFailed(
            f'planned_trajectory joint_names {list(plan.joint_names)} != {list(JOINT_NAMES)}'
        )
    if len(plan.points) < 2:
        raise CheckFailed(f'planned_trajectory has {len(plan.points)} points')
    times = np.array([seconds(p.time_from_start) for p in plan.points])
    steps = np.diff(times)
    if np.any(steps <= 0):
        raise CheckFailed(f'planned_trajectory times not increasing: {times}')
    if sample_period is not None and not np.allclose(steps[:-1], sample_period, rtol=0, atol=1e-6):
        raise CheckFailed(
            f'planned_trajectory steps {np.unique(steps.round(6))} s, not the planner\'s '
            f'sample_period {sample_period} s'
        )
    for which, point, wanted in (
        ('first', plan.points[0], waypoints.points[0]),
        ('last', plan.points[-1], waypoints.points[-1]),
    ):
        error = np.max(np.abs(np.subtract(point.positions, wanted.positions)))
        if error > 1e-6:
            raise CheckFailed(
                f'planned_trajectory {which} point {list(point.positions)} is {error:.3g} rad '
                f'from the {which} waypoint {list(wanted.positions)}'
            )
    return times[-1]


def run(args):
    """Run the check's steps against the running nodes, printing each as it passes."""
    client = Client()
    started = time.monotonic()
    client.spin_until(lambda: client.joint_state is not None, STARTUP_TIMEOUT_S, 'joint_states')
    start = client.arm_positions()
    print(
        f'ok  joint_states arrive and name {list(JOINT_NAMES)}; '
        f'arm at {np.round(start, 4).tolist()} rad'
    )
    client.spin_until(
        lambda: client.waypoints.get_subscription_count() > 0,
        STARTUP_TIMEOUT_S,
        'a subscriber of waypoints (the planner)',
    )
    client.spin_until(
        lambda: client.node.count_subscribers('planned_trajectory') >= 2,
        STARTUP_TIMEOUT_S,
        'a subscriber of planned_trajectory besides this client (the bridge)',
    )
    print(
        f'ok  the planner subscribes waypoints, the bridge planned_trajectory '
        f'({time.monotonic() - started:.1f} s after start)'
    )

    # This client sees the planner's and the bridge's endpoints, not whether the planner has
    # matched the bridge's subscription yet. Seen to take over 1 s; Fast DDS re-announces a
    # participant every 3 s (DISCOVERY_SETTLE_S), and a plan the bridge misses all the same is
    # published again below.
    client.spin_for(DISCOVERY_SETTLE_S)

    positions = np.vstack([start, CANDLE + VIA_OFFSETS])
    times = SEGMENT_S * np.arange(len(positions))
    # Ends elsewhere than the good request, so a plan made from it would fail check_plan.
    bad_times = times.copy()
    bad_times[[1, 2]] = bad_times[[2, 1]]
    client.waypoints.publish(
        to_waypoints_msg(JOINT_NAMES, bad_times, np.vstack([positions[:-1], start]))
    )
    good = to_waypoints_msg(JOINT_NAMES, times, positions)
    for attempt in range(1, PLAN_ATTEMPTS + 1):
        client.waypoints.publish(good)
        client.spin_until(
            lambda attempt=attempt: len(client.plans) >= attempt,
            args.plan_timeout,
            'planned_trajectory',
        )
        plan_duration = check_plan(client.plans[-1], good, args.sample_period)
        if attempt == 1:
            print(
                f'ok  malformed waypoints (times {bad_times.tolist()} s) were not planned; '
                f'the planner kept serving'
            )
            print(
                f'ok  planned_trajectory: {len(client.plans[0].points)} points '
                f'over {plan_duration:.3f} s, '
                f'from the first to the last of {len(positions)} waypoints'
                + ('' if args.sample_period is None else f', every {args.sample_period} s')
            )
        plan_received = time.monotonic()
        try:
            client.spin_until(
                lambda: np.max(np.abs(client.arm_positions() - start)) > MOVED_RAD,
                MOVE_TIMEOUT_S,
                f'the arm to move {MOVED_RAD} rad',
            )
            break
        except CheckFailed:
            if attempt == PLAN_ATTEMPTS:
                raise CheckFailed(
                    f'the arm did not move within {MOVE_TIMEOUT_S} s of any of '
                    f'{PLAN_ATTEMPTS} plans: the bridge does not execute planned_trajectory'
                ) from None
            print(
                f'warn the arm did not move within {MOVE_TIMEOUT_S} s of plan {attempt} '
                f'(the bridge had not matched the planner yet?): publishing the waypoints again'
            )
    print(
        f'ok  the bridge executes the plan: the arm moved {MOVED_RAD} rad '
        f'{time.monotonic() - plan_received:.2f} s after it'
    )

    goal = positions[-1]
    counted_from = client.joint_state_count
    settled_since = None

    def settled():
        nonlocal settled_since
        error = np.max(np.abs(client.arm_positions() - goal))
        now = time.monotonic()
        if error > args.tolerance:
            settled_since = None
        elif settled_since is None:
            settled_since = now
        return settled_since is not None and now - settled_since >= SETTLE_S

    client.spin_until(
        settled,
        plan_duration + args.timeout,
        f'joint_states within {args.tolerance} rad of the last waypoint {goal.tolist()}',
    )
    elapsed = time.monotonic() - plan_received
    error = np.abs(client.arm_positions() - goal)
    rate = (client.joint_state_count - counted_from) / elapsed
    print(
        f'ok  joint_states reached the last waypoint {elapsed - SETTLE_S:.2f} s after the plan '
        f'(planned {plan_duration:.2f} s) and held it {SETTLE_S} s: '
        f'max error {error.max():.2e} rad '
        f'(tolerance {args.tolerance}); joint_states at {rate:.0f} Hz'
    )
    if len(client.plans) != attempt:
        raise CheckFailed(
            f'{len(client.plans)} planned trajectories for {attempt} valid waypoints messages'
        )


def main():
    """Parse the arguments and run the check; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument(
        '--tolerance',
        type=float,
        default=1e-3,
        help='largest joint error accepted at the last waypoint, rad (default 1e-3)',
    )
    parser.add_argument(
        '--timeout',
        type=float,
        default=20.0,
        help='time allowed beyond the planned duration to reach it, s (default 20)',
    )
    parser.add_argument(
        '--sample-period',
        type=float,
        help="the planner's sample_period parameter, s: check the plan's time steps",
    )
    parser.add_argument(
        '--plan-timeout',
        type=float,
        default=20.0,
        help='time allowed for the planner to answer, s (default 20)',
    )
    args = parser.parse_args()
    rclpy.init()
    try:
        run(args)
    except CheckFailed as failure:
        print(f'FAIL {failure}', file=sys.stderr)
        return 1
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
