"""A node's topics in one table: the node creates its endpoints from it, the docs show it.

A node lists its topics as :class:`TopicSpec` rows (name, message type, direction, QoS from
:mod:`~.qos`, a sentence for the docs) and creates each publisher or subscription
with :meth:`TopicSpec.create`; ``scripts/generate_reference.py`` renders the same rows into the
topic tables of ``docs/``, so the two cannot drift apart.
"""

from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SUBSCRIBE = 'in'
PUBLISH = 'out'


@dataclass(frozen=True)
class TopicSpec:
    """One topic of a node.

    Attributes
    ----------
    name : str
        Relative (namespaces and remapping apply) or absolute (``/diagnostics``).
    msg_type : type
        The message class (``trajectory_msgs.msg.JointTrajectory``, ...).
    direction : str
        :data:`SUBSCRIBE` (``'in'``) or :data:`PUBLISH` (``'out'``).
    qos : rclpy.qos.QoSProfile
    description : str
        What flows and when, for the docs.
    """

    name: str
    msg_type: type
    direction: str
    qos: QoSProfile
    description: str

    def __post_init__(self):
        if self.direction not in (SUBSCRIBE, PUBLISH):
            raise ValueError(
                f"topic {self.name!r}: direction must be {SUBSCRIBE!r} or {PUBLISH!r}, "
                f"got {self.direction!r}"
            )

    @property
    def type_name(self):
        """str: the interface name, ``package/msg/Type``."""
        package = self.msg_type.__module__.split('.')[0]
        return f"{package}/msg/{self.msg_type.__name__}"

    def create(self, node, callback=None, **kwargs):
        """The publisher (``'out'``) or the subscription (``'in'``, with ``callback``) on ``node``.

        ``kwargs`` go to ``create_subscription`` / ``create_publisher`` (``raw=True``, a callback
        group, ...).
        """
        if self.direction == PUBLISH:
            if callback is not None:
                raise ValueError(f"topic {self.name!r} is published: it takes no callback")
            return node.create_publisher(self.msg_type, self.name, self.qos, **kwargs)
        if callback is None:
            raise ValueError(f"topic {self.name!r} is subscribed: it needs a callback")
        return node.create_subscription(self.msg_type, self.name, callback, self.qos, **kwargs)


def qos_summary(qos):
    """The QoS in words, e.g. ``'reliable, keep last 10, volatile'``."""
    reliability = {
        ReliabilityPolicy.RELIABLE: 'reliable',
        ReliabilityPolicy.BEST_EFFORT: 'best effort',
    }.get(qos.reliability, qos.reliability.short_key)
    history = qos.history.short_key
    if qos.history == HistoryPolicy.KEEP_LAST:
        history = f"keep last {qos.depth}"
    durability = {
        DurabilityPolicy.VOLATILE: 'volatile',
        DurabilityPolicy.TRANSIENT_LOCAL: 'transient local',
    }.get(qos.durability, qos.durability.short_key)
    return f"{reliability}, {history}, {durability}"
