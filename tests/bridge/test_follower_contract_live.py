"""One follower contract: the planner's OK follows the bridge's acceptance rules as they change.

The bridge, the planner and a client in one process, spun in several executor arrangements. The
bridge's ``start_tolerance`` is changed at run time (``set_parameters``, as the parameter service
does); the planner hears the new rules on ``follower_contract`` and its verdict follows: a request
whose first waypoint is off the arm's commanded position by more than the new tolerance gets an
ERROR and reaches no follower, one within it gets OK and the bridge accepts it.
"""

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fivebfive_planner.client.waypoints_yaml import default_waypoints_path, load_waypoints
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.node.conversions import to_waypoints_msg
from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.ros.qos import REQUEST_QOS, STATUS_QOS
from fivebfive_sim_bridge.arrangements import Spinning
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

NAMES = list(YOUBOT.joint_names)
HOME = load_waypoints(default_waypoints_path()).positions[0]
DEADLINE = 30.0  # s of wall time to wait for any expected message


class NodeCloser:
    """A node destroyed with ``close()`` (for the ``closing`` fixture)."""

    def __init__(self, node):
        self.node = node

    def close(self):
        self.node.destroy_node()


def offset_request(offset):
    """Waypoints from HOME + ``offset`` on the first joint (at t = 0), then a short move."""
    first = HOME.copy()
    first[0] += offset
    last = first.copy()
    last[0] += 0.2
    return to_waypoints_msg(NAMES, [0.0, 1.0], np.vstack([first, last]))


def values_of(status):
    return {pair.key: pair.value for pair in status.values}


@pytest.mark.parametrize('arrangement', ['single', 'multi-2', 'separate'])
def test_the_planners_verdict_follows_the_bridges_start_tolerance(
    ros_context, closing, arrangement
):
    bridge = closing(
        NodeCloser(
            SimBridgeNode(
                context=ros_context,
                parameter_overrides=[Parameter('initial_positions', value=HOME.tolist())],
            )
        )
    ).node
    planner = closing(NodeCloser(PlannerNode(context=ros_context))).node
    client = closing(NodeCloser(rclpy.create_node('contract_client', context=ros_context))).node
    diagnostics = []
    client.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, STATUS_QOS)
    waypoints = client.create_publisher(JointTrajectory, 'waypoints', REQUEST_QOS)
    spinning = closing(Spinning(ros_context, arrangement, [bridge, planner, client]))
    contract = f"{bridge.get_fully_qualified_name()}: follower contract"
    planning = f"{planner.get_fully_qualified_name()}: trajectory planning"
    readiness = f"{planner.get_fully_qualified_name()}: readiness"
    executions = f"{bridge.get_fully_qualified_name()}: trajectory"

    def statuses(name):
        return [s for a in list(diagnostics) for s in a.status if s.name == name]

    def applies(tolerance):
        """Whether the planner's readiness says it checks with the bridge's ``tolerance``."""
        return any(
            values_of(s)['acceptance_rules'] == contract
            and float(values_of(s)['start_tolerance']) == tolerance
            for s in statuses(readiness)
        )

    def set_start_tolerance(tolerance):
        (result,) = bridge.set_parameters([Parameter('start_tolerance', value=tolerance)])
        assert result.successful, result.reason
        assert bridge.sim.rules.start_tolerance == tolerance
        spinning.wait_until(
            lambda: applies(tolerance), DEADLINE, what=f"the planner to apply {tolerance} rad"
        )

    def verdict(offset):
        count = len(statuses(planning))
        waypoints.publish(offset_request(offset))
        spinning.wait_until(
            lambda: len(statuses(planning)) > count, DEADLINE, what="the planner's answer"
        )
        return statuses(planning)[count]

    # Every endpoint matched: the client hears both nodes, the planner's plans reach the bridge.
    spinning.wait_until(
        lambda: (
            waypoints.get_subscription_count()
            and planner._trajectory_publisher.get_subscription_count()
            and statuses(f"{bridge.get_fully_qualified_name()}: start")
            and applies(bridge.settings.start_tolerance)
        ),
        DEADLINE,
        what="the nodes to connect",
    )
    default = bridge.settings.start_tolerance
    assert 0.01 < default < 0.03  # the offsets below straddle it

    # The bridge's default: 0.03 rad off is too far.
    refused = verdict(0.03)
    assert refused.level == DiagnosticStatus.ERROR, refused.message
    assert f"(tolerance {default} rad)" in refused.message

    # Tightened: 0.01 rad off, fine by the defaults, is refused now.
    set_start_tolerance(0.005)
    refused = verdict(0.01)
    assert refused.level == DiagnosticStatus.ERROR, refused.message
    assert "the trajectory follower would reject the plan" in refused.message
    assert "(tolerance 0.005 rad)" in refused.message

    # Loosened: 0.03 rad off is OK now, and the bridge takes the plan.
    set_start_tolerance(0.05)
    planned = verdict(0.03)
    assert planned.level == DiagnosticStatus.OK, planned.message
    assert values_of(planned)['acceptance_rules'] == contract
    spinning.wait_until(lambda: statuses(executions), DEADLINE, what="the bridge's verdict")
    # The refused plans never reached it: its first verdict is this plan's, an acceptance.
    (accepted,) = statuses(executions)
    assert accepted.level == DiagnosticStatus.OK, accepted.message
