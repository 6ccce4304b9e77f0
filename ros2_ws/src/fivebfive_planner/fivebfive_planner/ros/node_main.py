"""The Jazzy entry point shared by the project's console scripts (planner_node, bridge_node)."""

import signal
import threading

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from fivebfive_planner.ros.allocator import keep_freed_memory
from fivebfive_planner.ros.dds_profile import select_dds_profile

# How often the main loop looks at the stop flag while no callback is due (s).
STOP_CHECK_PERIOD = 0.1


def prepare_process():
    """Set a process up to run the project's nodes; call it before ``rclpy.init``.

    Selects the project's Fast DDS profile unless the environment names one
    (:mod:`.dds_profile`) and keeps large freed buffers (:mod:`.allocator`). The entry points call
    it; a process that embeds the nodes (a benchmark, your own launcher) calls it first.
    """
    select_dds_profile()
    keep_freed_memory()


def spin_node(node_factory, logger_name, args=None):
    """Initialise rclpy, spin one node until SIGINT, SIGTERM or shutdown, then clean up.

    The process is set up by :func:`prepare_process` first.

    Parameters
    ----------
    node_factory : callable
        ``node_factory() -> rclpy.node.Node``, called after ``rclpy.init`` (so ``--ros-args``
        apply).
    logger_name : str
        Logger for a fatal start-up error (an invalid parameter override).
    args : list of str, optional
        Command-line arguments, ``--ros-args -p name:=value -r from:=to`` included.

    Returns
    -------
    int
        Exit status: 0 after a normal shutdown, 1 when a parameter override was invalid.

    Notes
    -----
    rclpy's own signal handlers shut the context down from outside the executor, which races with a
    callback in flight ("failed to initialize wait set", "publisher's context is invalid", seen in
    about one stop in six). Here SIGINT and SIGTERM only set a flag; the executor finishes the
    callback it is in, the loop sees the flag, and the node is destroyed before rclpy shuts down.
    The flag handlers stay in place until the node is destroyed: a node's ``destroy_node`` may
    still publish and wait for delivery (the bridge's abort report), and a second Ctrl-C or a
    repeated SIGTERM must not cut that short.
    """
    prepare_process()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    received = []

    def on_signal(number, _frame):
        received.append(signal.Signals(number).name)
        stop.set()

    previous = {
        number: signal.signal(number, on_signal) for number in (signal.SIGINT, signal.SIGTERM)
    }
    node = None
    try:
        node = node_factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=STOP_CHECK_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterException as error:
        rclpy.logging.get_logger(logger_name).fatal(f"invalid parameters: {error}")
        return 1
    finally:
        if node is not None:
            if received:
                node.get_logger().info(f"{received[0]} received: stopping")
            node.destroy_node()
        for number, handler in previous.items():
            signal.signal(number, handler)
        rclpy.try_shutdown()
    return 0
