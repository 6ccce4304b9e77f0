"""A subscription read on demand: the newest message, none before the first, names as remapped."""

import time

import rclpy
from fivebfive_planner.node.topics import JOINT_STATES
from fivebfive_planner.ros.newest_message import NewestMessage
from fivebfive_planner.ros.spinning import wait_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState


def published(position):
    return JointState(name=['joint'], position=[float(position)])


def test_the_newest_of_a_burst_is_taken_and_kept_until_a_newer_one(ros_context):
    owner = rclpy.create_node('owner', context=ros_context, namespace='/cell')
    reader = NewestMessage(owner, JOINT_STATES)
    driver = rclpy.create_node('driver', context=ros_context)
    publisher = driver.create_publisher(JointState, '/cell/joint_states', 10)
    try:
        assert reader.take() is None
        assert reader.subscription.topic_name == '/cell/joint_states'
        assert 'owner_joint_states_reader' in owner.get_node_names()
        wait_until(
            lambda: reader.subscription.get_publisher_count() == 1,
            10.0,
            time.sleep,
            what='matching',
        )
        # Published until one arrives (matching is seen from each side at its own time), then a
        # burst: the reader keeps the last.
        wait_until(
            lambda: reader.take() is not None,
            10.0,
            lambda: (publisher.publish(published(-1)), time.sleep(0.01)),
            what='a first message',
        )
        before = time.time_ns()
        for k in range(50):
            publisher.publish(published(k))

        def newest():
            taken = reader.take()
            return deserialize_message(taken[0], JointState).position[0] if taken else None

        wait_until(lambda: newest() == 49.0, 10.0, lambda: time.sleep(0.01), what='the 50th')
        serialized, received = reader.take()
        assert received >= before
        assert deserialize_message(serialized, JointState).position[0] == 49.0  # kept
    finally:
        reader.destroy()
        driver.destroy_node()
        owner.destroy_node()


def test_the_owners_node_specific_remapping_names_the_topic(ros_context):
    owner = rclpy.create_node(
        'owner', context=ros_context, cli_args=['--ros-args', '-r', 'owner:joint_states:=/arm/js']
    )
    reader = NewestMessage(owner, JOINT_STATES)
    try:
        assert reader.subscription.topic_name == '/arm/js'
    finally:
        reader.destroy()
        owner.destroy_node()


def test_no_executor_takes_its_messages(ros_context):
    # The owner spun as usual: its executor never sees the reader's subscription.
    owner = rclpy.create_node('owner', context=ros_context)
    reader = NewestMessage(owner, JOINT_STATES)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(owner)
    publisher = owner.create_publisher(JointState, 'joint_states', 10)
    try:
        wait_until(
            lambda: reader.take() is not None,
            10.0,
            lambda: (publisher.publish(published(1)), executor.spin_once(timeout_sec=0.01)),
            what='a message the executor left',
        )
        assert all(s is not reader.subscription for s in owner.subscriptions)
    finally:
        executor.shutdown()
        reader.destroy()
        owner.destroy_node()
