"""The bridge with arms other than the youBot: the planner takes each from its robot_description.

The Panda and the iiwa from pybullet_data's own files (their shipped joint_limits files on the
bridge), the youBot by default, and random serial URDFs (hypothesis): the planner starts without
a robot_description (and no robot parameter at all, but the Panda's tip_link: its fingers branch
the tree), plans for the arm the bridge publishes, the bridge executes it, and the report names
every chain joint. joint_states carries every movable joint (the Panda's fingers too). At
start-up a bad URDF ends the console script with exit code 1 and one line naming the problem.
"""

from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from fivebfive_planner.core.kinematics import YOUBOT
from fivebfive_planner.robot.files import shipped_joint_limits
from fivebfive_sim_bridge.testing.processes import assert_start_up_refused
from fivebfive_sim_bridge.testing.simulated_arm import SimulatedArm
from hypothesis import HealthCheck, Phase, given, settings
from robot.random_urdf import ArmJoint, arm_urdf, random_arms

DATA = Path(pybullet_data.getDataPath())
PANDA = DATA / 'franka_panda' / 'panda.urdf'
IIWA = DATA / 'kuka_iiwa' / 'model.urdf'
RMS_GOAL = 1e-4  # rad (m for a prismatic joint), per joint
CANDLE = np.asarray(YOUBOT.candle_positions)
# Bridge parameters, planner parameters and two taught poses inside the ranges.
ARMS = {
    'youbot': (
        {},
        {},
        [CANDLE + [0.3, -0.3, 0.3, -0.3, 0.3], CANDLE + [-0.3, 0.2, -0.4, 0.2, -0.3]],
    ),
    'panda': (
        {
            'urdf_path': str(PANDA),
            'tip_link': 'panda_hand',
            'joint_limits_file': str(shipped_joint_limits('panda')),
        },
        {'tip_link': 'panda_hand'},
        [[0.3, -0.3, 0.2, -1.0, 0.2, 0.8, 0.3], [-0.2, 0.2, -0.2, -1.5, -0.2, 1.2, -0.3]],
    ),
    'iiwa': (
        {'urdf_path': str(IIWA), 'joint_limits_file': str(shipped_joint_limits('iiwa'))},
        {},
        [[0.3, 0.4, -0.3, -0.8, 0.3, 0.5, 0.2], [-0.3, -0.2, 0.3, 0.4, -0.3, -0.5, -0.2]],
    ),
}
MOVABLE = {
    'youbot': YOUBOT.joint_names,
    'panda': [f'panda_joint{k}' for k in range(1, 8)]
    + ['panda_finger_joint1', 'panda_finger_joint2'],
    'iiwa': [f'lbr_iiwa_joint_{k}' for k in range(1, 8)],
}
# Random arms get efforts that hold any pose (the test is of the chain, not of weak motors) and
# principal moments a body can have: the strategy draws them apart, and a link whose largest moment
# reaches the sum of the other two does not turn in PyBullet at all.
STRONG = 5000.0


def executed(arm, poses, leg=3.0):
    """Plan and execute from where the arm is through ``poses``, ``leg`` s apart.

    Returns the execution and the waypoint positions, shape (len(poses) + 1, dof).
    """
    arm.wait_until(lambda: arm.states(), 30.0, "a joint state")
    start = arm.states()[-1]
    current = dict(zip(start.name, start.position))
    positions = np.vstack([[current[name] for name in arm.joint_names], *poses])
    times = leg * np.arange(len(positions))
    return arm.execute(times, positions, timeout=60.0), positions


def check_execution(arm, execution, positions, movable):
    assert execution.outcome == 'completed', execution.status.message
    assert execution.joint_names == arm.joint_names
    assert np.all(execution.rms_error <= RMS_GOAL), dict(zip(arm.joint_names, execution.rms_error))
    states = arm.states()
    assert list(states[-1].name) == list(movable)
    final = dict(zip(states[-1].name, states[-1].position))
    np.testing.assert_allclose([final[n] for n in arm.joint_names], positions[-1], atol=1e-3)
    sim = arm.bridge.sim
    reached = np.array([s.position[: len(arm.joint_names)] for s in states])
    assert np.all(reached >= sim.position_lower - 1e-6) and np.all(
        reached <= sim.position_upper + 1e-6
    )


@pytest.mark.parametrize('robot', list(ARMS))
def test_the_planner_plans_for_the_bridges_arm_and_the_bridge_executes_it(ros_context, robot):
    bridge, planner, poses = ARMS[robot]
    arm = SimulatedArm(ros_context, bridge=bridge, planner=planner)
    try:
        # The youBot's planner plans for its default youBot until the bridge's URDF replaces it.
        arm.wait_until(
            lambda: arm.planner.settings.arm.source.endswith('/robot_description'),
            30.0,
            "the planner's arm from the bridge's robot_description",
        )
        assert (
            arm.joint_names == arm.bridge.sim.joint_names == tuple(MOVABLE[robot][: len(poses[0])])
        )
        execution, positions = executed(arm, poses)
        check_execution(arm, execution, positions, MOVABLE[robot])
    finally:
        arm.close()


def _physical(inertia):
    """Principal moments (kg m^2); the largest made the middle one if it reaches their sum."""
    smallest, middle, largest = sorted(inertia)
    if largest < smallest + middle:
        return tuple(inertia)
    return tuple(middle if moment == largest else moment for moment in inertia)


def _strong(random_arm):
    joints = [
        joint._replace(effort=STRONG, inertia=_physical(joint.inertia))
        for joint in random_arm.joints
    ]
    return random_arm._replace(urdf=arm_urdf(random_arm.name, joints, random_arm.has_tool))


def _pose(joint, share):
    """A taught position of a random joint inside its range: ``share`` of the way to an end."""
    if joint.lower is None:
        return 0.5 * share
    return share * min(0.6, (joint.upper if share > 0 else -joint.lower))


# Each example starts a planner, a bridge and its worker process (seconds): a few, not shrunk.
@settings(
    max_examples=6,
    deadline=None,
    phases=[Phase.explicit, Phase.reuse, Phase.generate],
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(random_arm=random_arms(max_joints=6).map(_strong))
def test_random_serial_arms_are_planned_executed_and_reported(ros_context, random_arm):
    bridge = {'robot_description': random_arm.urdf, 'tip_link': random_arm.tip_link}
    arm = SimulatedArm(ros_context, bridge=bridge)
    try:
        names = tuple(joint.name for joint in random_arm.joints)
        assert arm.joint_names == names
        poses = [[_pose(joint, 0.5) for joint in random_arm.joints]]
        execution, positions = executed(arm, poses, leg=4.0)
        check_execution(arm, execution, positions, names)
        assert np.allclose(arm.bridge.sim.rules.position_lower[0], -np.inf) == (
            random_arm.joints[0].lower is None
        )
    finally:
        arm.close()


BRANCHED = "tip_link is required; candidate tips"


@pytest.mark.parametrize(
    'parameters, problem',
    [
        ({'urdf_path': 'BROKEN'}, r"broken\.urdf: not well-formed XML"),
        ({'urdf_path': str(PANDA)}, r"panda\.urdf: the movable joints do not form one path"),
        (
            {'urdf_path': 'NO_INERTIAL'},
            r"link 'link_2' \(moved by joint 'joint_2'\) has no <inertial>",
        ),
    ],
    ids=['malformed', 'branching', 'no-inertial'],
)
def test_a_bad_urdf_at_start_up_exits_1_with_one_line(ros_context, tmp_path, parameters, problem):
    broken = tmp_path / 'broken.urdf'
    broken.write_text('<robot name="broken"><link name="base"></robot>')
    no_inertial = tmp_path / 'no_inertial.urdf'
    no_inertial.write_text(_without_inertial())
    files = {'BROKEN': str(broken), 'NO_INERTIAL': str(no_inertial)}
    parameters = {name: files.get(value, value) for name, value in parameters.items()}
    assert_start_up_refused(
        'bridge_node', parameters, tmp_path, ros_context.get_domain_id(), problem
    )


def _without_inertial():
    """A two-joint arm whose second moving link has no <inertial>."""
    joints = [
        ArmJoint(
            f'joint_{k}',
            'revolute',
            parent,
            f'link_{k}',
            (0, 0, 0.2),
            (0, 0, 0),
            (0, 0, 1),
            -1.0,
            1.0,
            1.0,
            10.0,
            1.0,
            (0.01, 0.01, 0.01),
        )
        for k, parent in ((1, 'base_link'), (2, 'link_1'))
    ]
    text = arm_urdf('no_inertial', joints, has_tool=False)
    start = text.index('<link name="link_2">')
    inertial = text.index('<inertial>', start)
    end = text.index('</inertial>', inertial) + len('</inertial>')
    return text[:inertial] + text[end:]
