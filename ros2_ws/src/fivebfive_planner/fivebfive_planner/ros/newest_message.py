"""The newest message of a topic, taken when asked instead of by an executor.

A driver publishes ``joint_states`` at 500 Hz to 1 kHz, a fast-mode bridge at thousands per
second; an executor would wake, take and call back for each one, costing the process about half a
core to keep a state it reads once per plan. :class:`NewestMessage` subscribes with a node of its
own that no executor spins: the middleware keeps the newest message (the topic's QoS should keep
the last one), and :meth:`NewestMessage.take` takes what is there when a caller needs it.
"""

import threading
import time

import rclpy


class NewestMessage:
    """A subscription to ``spec``'s topic, as ``node`` resolves it, read only by :meth:`take`.

    Parameters
    ----------
    node : rclpy.node.Node
        The owner: its namespace and remappings name the topic; the reader node is
        ``<node's name>_<topic>_reader`` beside it, without parameters or rosout.
    spec : fivebfive_planner.ros.topic_specs.TopicSpec
        A subscribed topic; its QoS should be keep last 1.
    """

    def __init__(self, node, spec):
        self._msg_type = spec.msg_type
        self._reader = rclpy.create_node(
            f"{node.get_name()}_{spec.name.strip('/').replace('/', '_')}_reader",
            context=node.context,
            namespace=node.get_namespace(),
            use_global_arguments=False,  # the topic is resolved by the owner, remappings applied
            start_parameter_services=False,
            enable_rosout=False,
        )
        self.subscription = self._reader.create_subscription(
            spec.msg_type, node.resolve_topic_name(spec.name), _never_called, spec.qos, raw=True
        )
        self._lock = threading.Lock()
        self._newest = None

    def take(self):
        """The newest message so far: ``(serialized bytes, receipt ns on the system clock)``.

        None before the first. Safe from any thread.
        """
        with self._lock:
            handle = self.subscription.handle
            with handle:
                while (taken := handle.take_message(self._msg_type, True)) is not None:
                    serialized, info = taken
                    self._newest = (serialized, info.get('received_timestamp') or time.time_ns())
            return self._newest

    def destroy(self):
        """Destroy the reader node (before the owner's context shuts down)."""
        self._reader.destroy_node()


def _never_called(_message):
    """No executor spins the reader node."""
