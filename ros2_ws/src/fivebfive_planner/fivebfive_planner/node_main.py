"""The Jazzy entry point shared by the project's console scripts (planner_node, bridge_node)."""
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException


def spin_node(node_factory, logger_name, args=None):
    """Initialise rclpy, spin one node until shutdown or Ctrl-C, then clean up.

    Parameters
    ----------
    node_factory : callable
        ``node_factory() -> rclpy.node.Node``, called after ``rclpy.init`` (so ``--ros-args`` apply).
    logger_name : str
        Logger for a fatal start-up error (an invalid parameter override).
    args : list of str, optional
        Command-line arguments, ``--ros-args -p name:=value -r from:=to`` included.

    Returns
    -------
    int
        Exit status: 0 after a normal shutdown, 1 when a parameter override was invalid.
    """
    rclpy.init(args=args)
    node = None
    try:
        node = node_factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterException as error:
        rclpy.logging.get_logger(logger_name).fatal(f"invalid parameters: {error}")
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
