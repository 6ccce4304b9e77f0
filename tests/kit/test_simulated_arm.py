"""The test kit's ``simulated_arm`` fixture as users use it, in every arrangement."""

import multiprocessing
import threading

import numpy as np
import pytest
import rclpy
from fivebfive_planner.core import YOUBOT
from fivebfive_sim_bridge.testing.simulated_arm import (
    ARRANGEMENTS,
    READY_TIMEOUT,
    RequestRejected,
    SimulatedArm,
)
from rclpy.context import Context

CANDLE = YOUBOT.candle_positions
STEP = np.array([0.05, -0.04, 0.03, -0.02, 0.04])  # rad: a short hop, well within every limit


def hop(forward):
    """A rest-to-rest hop away from the candle pose (forward) or back to it.

    Asked in 0.5 s, planned in 0.78 s (the jerk limits); a via point half-way made it 1.05 s of
    simulation per execution for nothing the kit's tests look at.
    """
    start, end = (CANDLE, CANDLE + STEP) if forward else (CANDLE + STEP, CANDLE)
    return [0.0, 0.5], np.array([start, end])


@pytest.mark.parametrize('simulated_arm', list(ARRANGEMENTS), indirect=True)
def test_an_execution_reports_per_joint_and_the_states_show_the_motion(simulated_arm):
    times, positions = hop(forward=True)
    execution = simulated_arm.execute(times, positions)
    assert execution.outcome == 'completed'
    assert execution.joint_names == tuple(YOUBOT.joint_names)
    planned = execution.plan.trajectory.points[-1].time_from_start
    assert execution.duration == pytest.approx(planned.sec + planned.nanosec * 1e-9, abs=0.01)
    assert np.all(execution.rms_error <= 1e-4) and np.all(execution.final_error <= 1e-4)
    last = simulated_arm.states()[-1]
    assert list(last.name)[:5] == list(YOUBOT.joint_names)
    np.testing.assert_allclose(last.position[:5], CANDLE + STEP, atol=1e-3)


@pytest.mark.parametrize('simulated_arm', list(ARRANGEMENTS), indirect=True)
def test_a_rejected_request_raises_with_the_planners_reason(simulated_arm):
    with pytest.raises(RequestRejected, match='a jump is a mechanical shock') as caught:
        simulated_arm.execute([0.0, 1.0], np.array([CANDLE + 0.5, CANDLE]))
    assert 'planner rejected' in str(caught.value)
    # And it keeps serving.
    assert simulated_arm.execute(*hop(forward=True)).outcome == 'completed'


@pytest.mark.parametrize('simulated_arm', list(ARRANGEMENTS), indirect=True)
def test_a_hundred_executions_back_to_back_all_complete(simulated_arm):
    outcomes = [simulated_arm.execute(*hop(forward=k % 2 == 0)).outcome for k in range(100)]
    assert outcomes == ['completed'] * 100


@pytest.mark.parametrize(
    'simulated_arm', [{'arrangement': 'multi', 'planner': {'method': '353'}}], indirect=True
)
def test_a_dict_sets_node_parameters(simulated_arm):
    assert simulated_arm.planner.settings.method == '353'
    assert simulated_arm.arrangement == 'multi'


def test_the_users_node_is_spun_with_the_arm(simulated_arm):
    from std_msgs.msg import String

    heard = []
    simulated_arm.node.create_subscription(String, 'chatter', heard.append, 10)
    publisher = simulated_arm.node.create_publisher(String, 'chatter', 10)
    simulated_arm.wait_until(lambda: publisher.get_subscription_count() > 0, 10.0, 'a match')
    publisher.publish(String(data='hello'))
    simulated_arm.wait_until(lambda: heard, 10.0, 'the message on chatter')
    assert heard[0].data == 'hello'


def test_a_timeout_names_what_was_awaited_and_what_arrived(simulated_arm):
    from fivebfive_planner.ros.spinning import WaitTimeout

    with pytest.raises(WaitTimeout, match='waiting for nothing at all; arrived: none'):
        simulated_arm.wait_until(lambda: False, 0.2, 'nothing at all', arrived=lambda: 'none')


def test_bad_waypoint_shapes_are_refused_naming_the_shape(simulated_arm):
    with pytest.raises(ValueError, match=r'positions must have shape \(2, 5\).*got \(2, 3\)'):
        simulated_arm.execute([0.0, 1.0], np.zeros((2, 3)))


@pytest.mark.parametrize('arrangement', list(ARRANGEMENTS))
def test_nothing_is_left_behind(arrangement):
    context, probe_context = Context(), Context()
    rclpy.init(context=context)
    rclpy.init(context=probe_context)
    probe = rclpy.create_node('probe', context=probe_context)
    threads_before = set(threading.enumerate())
    try:
        arm = SimulatedArm(context, arrangement)
        arm.execute(*hop(forward=True))
        names = {arm.planner.get_name(), arm.bridge.get_name()}
        arm.close()
        rclpy.try_shutdown(context=context)
        assert not multiprocessing.active_children()
        assert set(threading.enumerate()) <= threads_before
        executor = rclpy.executors.SingleThreadedExecutor(context=probe_context)
        executor.add_node(probe)
        from fivebfive_planner.ros.spinning import spin_until

        spin_until(
            executor,
            lambda: not names & {name for name, _ in probe.get_node_names_and_namespaces()},
            READY_TIMEOUT,
            what='the arm\'s nodes to leave the graph',
        )
        executor.shutdown()
    finally:
        probe.destroy_node()
        rclpy.try_shutdown(context=probe_context)
