"""``ros.spinning``: the wait loops, and executors spun in threads, stopped cleanly."""

import threading
import time

import pytest
from fivebfive_planner.ros.spinning import SpinThread, WaitTimeout, spin_until, wait_until
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

EXECUTORS = {
    'single': SingleThreadedExecutor,
    'multi-4': lambda context: MultiThreadedExecutor(num_threads=4, context=context),
}


def make_executor(kind, context):
    factory = EXECUTORS[kind]
    return factory(context=context) if kind == 'single' else factory(context)


@pytest.fixture
def thread_errors(monkeypatch):
    """Exceptions that end any thread during the test (rclpy's spin threads included)."""
    errors = []
    monkeypatch.setattr(threading, 'excepthook', errors.append)
    return errors


@pytest.mark.parametrize('kind', EXECUTORS)
def test_a_spin_thread_runs_callbacks_and_stops_without_an_error(kind, ros_context, thread_errors):
    """Stopped right while it spins, ten times over: no error, no callback after stop().

    Each stop ends the thread, no exception is raised in it, and no callback runs once stop() has
    returned. (The race SpinThread avoids by construction, the pinned rclpy shutting an executor
    down under a thread inside ``spin()``, showed in a full suite run as ``'NoneType' object has no
    attribute 'handle'``; it is too rare to reproduce here, so this checks the contract.)
    """
    for cycle in range(10):
        node = Node(f'spinning_probe_{cycle}', context=ros_context, start_parameter_services=False)
        ticks = []
        node.create_timer(0.001, lambda ticks=ticks: ticks.append(time.monotonic()))
        executor = make_executor(kind, ros_context)
        executor.add_node(node)
        spinner = SpinThread(executor, name='probe')
        try:
            wait_until(lambda ticks=ticks: len(ticks) >= 5, 10.0, lambda: time.sleep(0.001))
            assert spinner.stop(), "the spin thread did not end"
            stopped_at = len(ticks)
            time.sleep(0.02)
            assert len(ticks) == stopped_at, "callbacks ran after stop()"
        finally:
            spinner.stop()
            node.destroy_node()
    assert thread_errors == []


def test_spin_until_names_what_it_waited_for(ros_context):
    node = Node('spinning_idle', context=ros_context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        with pytest.raises(WaitTimeout, match=r"after 0\.05 s waiting for the answer"):
            spin_until(executor, lambda: False, 0.05, what='the answer')
    finally:
        executor.shutdown()
        node.destroy_node()
