"""Executor arrangements for launch-free tests and benchmarks: the same nodes, spun four ways.

Users spin the planner, the bridge and their client in one ``SingleThreadedExecutor``, in one
``MultiThreadedExecutor`` (any thread count), or each in its own executor and thread; the bridge
must behave the same in all of them. :class:`Spinning` sets one of :data:`ARRANGEMENTS` up and
gives the waiting side one call, :meth:`Spinning.wait_until`.
"""

import time

from fivebfive_planner.ros.spinning import SpinThread, spin_until, wait_until
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

ARRANGEMENTS = {
    'single': "one SingleThreadedExecutor",
    'multi-2': "one MultiThreadedExecutor(num_threads=2)",
    'multi-4': "one MultiThreadedExecutor(num_threads=4)",
    'separate': "each node in its own SingleThreadedExecutor and thread",
}


class Spinning:
    """``nodes`` spun in ``arrangement`` (a key of :data:`ARRANGEMENTS`) until :meth:`close`.

    'single' is spun by the waiting thread, one callback at a time (``spin_until``); the others
    spin in threads (:class:`~fivebfive_planner.ros.spinning.SpinThread`: ``executor.spin()``, as
    multi-threaded executors are used, stopped before the executor is shut down) while the waiting
    thread polls.

    Parameters
    ----------
    context : rclpy.context.Context
    arrangement : str
    nodes : sequence of rclpy.node.Node
    """

    def __init__(self, context, arrangement, nodes):
        if arrangement not in ARRANGEMENTS:
            raise ValueError(
                f"arrangement must be one of {list(ARRANGEMENTS)}, got {arrangement!r}"
            )
        self.arrangement = arrangement
        self._spinners, self._executor = [], None
        if arrangement == 'single':
            groups = [(SingleThreadedExecutor(context=context), nodes)]
        elif arrangement == 'separate':
            groups = [(SingleThreadedExecutor(context=context), [node]) for node in nodes]
        else:
            threads = int(arrangement.split('-')[1])
            groups = [(MultiThreadedExecutor(num_threads=threads, context=context), nodes)]
        for executor, members in groups:
            for node in members:
                executor.add_node(node)
        if arrangement == 'single':
            self._executor = groups[0][0]
            return
        self._spinners = [SpinThread(executor) for executor, _ in groups]

    def wait_until(self, predicate, timeout, what='the condition', check=None):
        """Until ``predicate()`` holds; ``check()`` every turn; WaitTimeout after ``timeout`` s."""
        if self._executor is not None:
            spin_until(self._executor, predicate, timeout, what=what, check=check)
            return
        wait_until(predicate, timeout, lambda: time.sleep(0.005), what=what, check=check)

    def close(self):
        """Stop the spinning threads, then shut every executor down, its thread pool included."""
        for spinner in self._spinners:
            spinner.stop()
            if isinstance(spinner.executor, MultiThreadedExecutor):
                # rclpy 7.1.6's shutdown() leaves the pool's threads running (docs/upstream.md).
                spinner.executor._executor.shutdown(wait=True)
        if self._executor is not None:
            self._executor.shutdown()
