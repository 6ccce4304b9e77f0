"""``fivebfive_sim_bridge.sim``.

Quintic Hermite follower, computed-torque tracking, idle hold, rejections.
"""

import numpy as np
import pytest
from fivebfive_planner.client.waypoints_yaml import default_waypoints_path, load_waypoints
from fivebfive_planner.core import State, plan_5b5
from fivebfive_planner.core.follower_contract import BLEND_TIME
from fivebfive_planner.core.hermite import make_hermite
from fivebfive_planner.core.kinematics import YOUBOT, youbot_forward_kinematics
from fivebfive_sim_bridge.plant import default_urdf_path
from fivebfive_sim_bridge.sim import ArmSim
from hypothesis import given, settings
from hypothesis import strategies as st
from motions import rest_to_rest

# A youBot pick-and-place-like tour in DH angles (rad): candle, three poses across the ranges,
# back up.
WAYPOINTS = np.array(
    [
        YOUBOT.candle_positions,
        [0.5, 1.0, 0.6, 1.2, 0.3],
        [1.2, 0.6, 1.0, 0.5, -0.5],
        [-0.4, 1.3, -0.5, 1.9, 0.8],
        YOUBOT.candle_positions + [0.3, -0.3, 0.4, -0.2, 0.1],
    ]
)
LIMITS = YOUBOT.limits
SAMPLE_PERIOD = 0.01
# Accuracy goals of the tracking (the controller's, per joint).
RMS_GOAL = 0.005
FINAL_GOAL = 0.002


@pytest.fixture
def sim():
    with ArmSim() as simulation:
        yield simulation


def planned_samples(times=None, waypoints=WAYPOINTS):
    trajectory = plan_5b5(times, waypoints, limits=LIMITS)
    samples = trajectory.sample(SAMPLE_PERIOD)
    return samples._replace(times=samples.times - samples.times[0])


def default_plan_samples():
    """The 5-B-5 plan of the project's default youBot waypoint set (the demo's pick-and-place)."""
    taught = load_waypoints(default_waypoints_path())
    return planned_samples(taught.times, taught.positions), taught.positions


# --- the simulated arm ---


def test_default_urdf_is_the_package_file():
    assert default_urdf_path().name == 'youbot_arm.urdf' and default_urdf_path().is_file()


def test_starts_at_rest_in_the_candle_pose(sim):
    states = sim.joint_states()
    np.testing.assert_allclose(states.positions, YOUBOT.candle_positions)
    np.testing.assert_array_equal(states.velocities, 0.0)
    assert sim.time == 0.0 and not sim.is_executing
    np.testing.assert_allclose(sim.position_upper, YOUBOT.position_upper, atol=1e-9)
    np.testing.assert_allclose(sim.max_effort, YOUBOT.max_effort)


@pytest.mark.parametrize(
    'pose',
    [
        YOUBOT.candle_positions,
        np.array([0.0, 0.0, 0.0, np.pi / 2, 0.0]),
        np.array([1.0, 0.4, 1.2, 0.3, -1.0]),
    ],
)
def test_idle_arm_holds_against_gravity(pose):
    with ArmSim(initial_positions=pose) as sim:
        sim.run(10.0)
        drift = np.abs(sim.joint_states().positions - pose)
        efforts = sim.joint_states().efforts
    assert np.all(drift < 1e-3), f"drift {drift} rad over 10 s"
    if pose[1] < 1.0:
        # A leaning arm is held by real torque, not by luck.
        assert abs(efforts[1]) > 1.0


def test_tracks_the_5b5_plan_of_the_default_waypoints():
    samples, waypoints = default_plan_samples()
    with ArmSim(initial_positions=waypoints[0]) as sim:
        sim.follow(*samples)
        sim.run(samples.times[-1] + 0.1)
        (report,) = sim.take_reports()
        final_positions = sim.joint_states().positions
        assert not sim.is_executing
    assert report.completed
    assert report.duration == pytest.approx(samples.times[-1], abs=2 * sim.time_step)
    assert np.all(report.rms_error <= RMS_GOAL), report.rms_error
    assert np.all(report.max_error <= RMS_GOAL), report.max_error
    assert np.all(report.final_error <= FINAL_GOAL), report.final_error
    # The efforts stayed within the limits: the clamp never acted (peak_effort <= max_effort could
    # not fail, the applied torque is clamped).
    np.testing.assert_array_equal(report.saturated_steps, 0)
    # Gravity and motion load joints 2-4 for real.
    assert np.all(report.peak_effort[1:4] > 0.5) and np.all(
        report.effort_squared_integral[1:4] > 0
    )
    np.testing.assert_allclose(final_positions, waypoints[-1], atol=FINAL_GOAL)


def test_tool_position_is_the_core_kinematics_of_the_measured_joints(sim):
    sim.follow(*planned_samples())
    for _ in range(5):
        sim.run(0.7)
        expected = youbot_forward_kinematics(sim.joint_states().positions).positions
        np.testing.assert_allclose(sim.tool_position(), expected, atol=1e-4)


def test_holds_the_goal_after_the_trajectory(sim):
    times, *states = rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[1], 2.0)
    sim.follow(times, *states)
    sim.run(2.0 + 10.0)
    np.testing.assert_allclose(sim.joint_states().positions, WAYPOINTS[1], atol=1e-3)


def test_preemption_by_a_continuous_trajectory(sim):
    times, *states = rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[1], 3.0)
    sim.follow(times, *states)
    sim.run(1.2)
    current = sim.commanded_state()
    # The replacement starts exactly where the running command is, moving, and ends at rest.
    goal = WAYPOINTS[2]
    bridge = make_hermite(
        [0.0, 2.0],
        [current.positions, goal],
        [current.velocities, np.zeros(5)],
        [current.accelerations, np.zeros(5)],
    )
    new_times = np.arange(0.0, 2.0 + 1e-9, SAMPLE_PERIOD)
    sim.follow(new_times, *bridge.state(new_times))
    (preempted,) = sim.take_reports()
    assert not preempted.completed and preempted.duration == pytest.approx(1.2)
    assert np.all(preempted.rms_error < RMS_GOAL)
    sim.run(2.5)
    (finished,) = sim.take_reports()
    assert finished.completed and np.all(finished.rms_error < RMS_GOAL)
    np.testing.assert_array_equal(finished.saturated_steps, 0)
    np.testing.assert_allclose(sim.joint_states().positions, goal, atol=FINAL_GOAL)


def test_a_later_start_waits_and_is_checked_against_the_state_commanded_then(sim):
    times, *states = rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[1], 3.0)
    sim.follow(times, *states)
    sim.run(0.5)
    start = 1.2
    running = make_hermite(times, *states)
    then, now = running.state(start), sim.commanded_state()
    new_times = np.arange(0.0, 2.0 + 1e-9, SAMPLE_PERIOD)
    rest = np.zeros(5)
    from_now = make_hermite(
        [0.0, 2.0],
        [now.positions, WAYPOINTS[2]],
        [now.velocities, rest],
        [now.accelerations, rest],
    )
    with pytest.raises(ValueError, match="away from the commanded state"):
        sim.follow(new_times, *from_now.state(new_times), start_time=start)
    from_then = make_hermite(
        [0.0, 2.0],
        [then.positions, WAYPOINTS[2]],
        [then.velocities, rest],
        [then.accelerations, rest],
    )
    sim.follow(new_times, *from_then.state(new_times), start_time=start)
    assert sim.pending_start_time == pytest.approx(start)
    sim.run(start - 0.5 - sim.time_step)
    # Until its start the running trajectory carries on; the new one takes over at its start.
    assert not sim.take_reports() and sim.is_executing
    sim.step()
    np.testing.assert_allclose(sim.commanded_state().positions, then.positions)
    (preempted,) = sim.take_reports()
    assert not preempted.completed and preempted.duration == pytest.approx(start)
    assert np.isnan(sim.pending_start_time)
    sim.step()
    np.testing.assert_allclose(sim.commanded_state().positions, from_then(sim.time_step))
    sim.run(2.5)
    (finished,) = sim.take_reports()
    assert finished.completed and finished.duration == pytest.approx(2.0, abs=2 * sim.time_step)
    assert np.all(finished.rms_error < RMS_GOAL)
    np.testing.assert_allclose(sim.joint_states().positions, WAYPOINTS[2], atol=FINAL_GOAL)


def test_a_waiting_trajectory_is_replaced_by_the_next_one(sim):
    times, *states = rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[1], 2.0)
    sim.follow(times, *states, start_time=1.0)
    sim.follow(times, *states, start_time=0.5)
    (replaced,) = sim.take_reports()
    assert not replaced.completed and replaced.duration == 0.0
    assert sim.pending_start_time == pytest.approx(0.5)
    sim.run(0.5 - sim.time_step)
    assert not sim.is_executing
    sim.step()
    assert sim.is_executing
    sim.run(2.0)
    (finished,) = sim.take_reports()
    assert finished.completed
    np.testing.assert_allclose(sim.joint_states().positions, WAYPOINTS[1], atol=FINAL_GOAL)


@pytest.mark.parametrize('start_time', [-0.01, float('nan')])
def test_rejects_a_start_before_now(sim, start_time):
    sim.run(0.1)
    with pytest.raises(ValueError, match="start_time must be finite and not before now"):
        sim.follow([0.0, 1.0], [YOUBOT.candle_positions] * 2, start_time=start_time)


def test_small_start_offset_is_blended_out_without_a_jump(sim):
    offset = np.array([0.01, -0.01, 0.005, 0.0, 0.01])
    times, *states = rest_to_rest(YOUBOT.candle_positions + offset, WAYPOINTS[1], 2.0)
    before = sim.commanded_state()
    sim.follow(times, *states)
    after = sim.commanded_state()
    for got, expected in zip(after, before):
        np.testing.assert_allclose(got, expected, atol=1e-12)
    sim.run(1.0)  # the blend is over (stretched for joint 2's acceleration limit)
    np.testing.assert_allclose(
        sim.commanded_state().positions,
        make_hermite(times, *states).state(sim.time).positions,
        atol=1e-12,
    )


def test_a_later_first_sample_near_the_commanded_state_is_reached_from_it(sim):
    start = YOUBOT.candle_positions + [0.01, -0.01, 0.0, 0.015, 0.0]
    times, *states = rest_to_rest(start, WAYPOINTS[1], 2.0)
    sim.follow(times + 1.0, *states)
    np.testing.assert_allclose(
        sim.commanded_state().positions, YOUBOT.candle_positions, atol=1e-12
    )
    sim.run(1.0)
    np.testing.assert_allclose(sim.commanded_state().positions, start, atol=1e-12)
    sim.run(2.2)
    (report,) = sim.take_reports()
    np.testing.assert_array_equal(report.saturated_steps, 0)
    np.testing.assert_allclose(sim.joint_states().positions, WAYPOINTS[1], atol=FINAL_GOAL)


def test_positions_only_come_to_rest_at_every_sample(sim):
    sim.follow([0.0, 3.0, 6.0], [YOUBOT.candle_positions, WAYPOINTS[1], WAYPOINTS[2]])
    sim.run(3.0)
    np.testing.assert_allclose(sim.commanded_state().velocities, 0.0, atol=1e-9)
    sim.run(3.2)
    np.testing.assert_allclose(sim.joint_states().positions, WAYPOINTS[2], atol=FINAL_GOAL)


def test_a_short_blend_lasts_its_full_time(sim):
    # The command is 10 ms long, the offset is still blended out over BLEND_TIME, not in 10 ms.
    offset = np.array([0.015, 0.0, 0.0, 0.0, 0.0])
    target = YOUBOT.candle_positions + offset
    sim.follow([0.0, 0.01], [target, target])
    sim.run(BLEND_TIME / 2)
    assert sim.is_executing
    halfway = sim.commanded_state().positions[0] - YOUBOT.candle_positions[0]
    assert 0.3 * offset[0] < halfway < 0.7 * offset[0]
    sim.run(BLEND_TIME)
    (report,) = sim.take_reports()
    assert report.completed and report.duration == pytest.approx(BLEND_TIME, abs=2 * sim.time_step)
    np.testing.assert_allclose(sim.joint_states().positions, target, atol=FINAL_GOAL)


def test_a_large_offset_is_blended_out_within_half_the_acceleration_limit(sim):
    # 0.019 rad on joint 2 (1 rad/s^2) over BLEND_TIME would need 1.75 rad/s^2: the blend is
    # stretched until it needs at most half the limit, leaving the rest to the trajectory.
    offset = np.array([0.0, 0.019, 0.0, 0.0, 0.0])
    target = YOUBOT.candle_positions + offset
    sim.follow([0.0, 0.01], [target, target])
    commanded = []
    while sim.is_executing:
        commanded.append(sim.commanded_state())
        sim.step()
    (report,) = sim.take_reports()
    assert report.completed and report.duration > 1.5 * BLEND_TIME
    accelerations = np.array([state.accelerations for state in commanded])
    assert 0.3 < np.abs(accelerations[:, 1]).max() <= 0.5 * YOUBOT.max_acceleration[1]
    sim.run(0.5)
    np.testing.assert_allclose(sim.joint_states().positions, target, atol=FINAL_GOAL)


# --- rejections leave the running trajectory alone ---


@pytest.fixture
def running(sim):
    times, *states = rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[1], 2.0)
    sim.follow(times, *states)
    sim.run(0.5)
    return sim


def still_completes(sim):
    sim.run(2.0)
    (report,) = sim.take_reports()
    assert report.completed
    np.testing.assert_allclose(sim.joint_states().positions, WAYPOINTS[1], atol=FINAL_GOAL)


def test_rejects_a_jump(running):
    current = running.commanded_state().positions
    times, *states = rest_to_rest(current + [0, 0.3, 0, 0, 0], WAYPOINTS[2], 2.0)
    with pytest.raises(
        ValueError, match=r"first point's position of arm_joint_2 is \+0.3000 rad away"
    ):
        running.follow(times, *states)
    still_completes(running)


@pytest.mark.parametrize('first_time', [0.1, 2.0])
def test_rejects_a_jump_to_a_later_first_point(running, first_time):
    # The reviewer's case: a 0.08 rad step reached in 0.1 s saturated the efforts when it was
    # accepted.
    current = running.commanded_state().positions
    target = current + [0, 0.08, 0, 0, 0]
    with pytest.raises(
        ValueError, match=r"first point's position of arm_joint_2 is \+0.0800 rad away"
    ):
        running.follow([first_time, first_time + 0.1], [target, target])
    still_completes(running)


def test_rejects_a_connection_beyond_the_acceleration_limits(sim):
    # Within the position tolerance, but reached in 30 ms: about 120 rad/s^2 on joint 2, far more
    # than its motor gives (the acceleration limits are chosen to fit the effort limits).
    target = YOUBOT.candle_positions + [0, 0.019, 0, 0, 0]
    with pytest.raises(
        ValueError,
        match=r"acceleration of arm_joint_2 reaches [+-]?\d+\.\d{4} rad/s\^2 at t = 0.0\d\d s, "
        r"outside its limits \[-1.0100, 1.0100\] rad/s\^2",
    ):
        sim.follow([0.03, 1.0], [target, target])
    assert not sim.is_executing
    sim.follow([1.0, 2.0], [target, target])  # the same offset over 1 s is gentle
    assert sim.is_executing


def test_rejects_a_velocity_jump(running):
    current = running.commanded_state()
    times, positions, velocities, accelerations = rest_to_rest(
        current.positions, WAYPOINTS[2], 2.0
    )
    with pytest.raises(ValueError, match=r"first point's velocity of arm_joint_\d is"):
        running.follow(times, positions, velocities, accelerations)
    still_completes(running)


def test_rejects_a_trajectory_beyond_the_position_range(sim):
    goal = YOUBOT.candle_positions.copy()
    goal[1] = YOUBOT.position_upper[1] + 0.1
    with pytest.raises(
        ValueError,
        match=r'position of arm_joint_2 reaches 2.8053 rad at t = 3.000 s, outside its '
        r'limits \[-0.0000, 2.7053\] rad',
    ):
        sim.follow(*rest_to_rest(YOUBOT.candle_positions, goal, 3.0))
    assert not sim.is_executing


def test_rejects_a_trajectory_over_the_velocity_limit(running):
    current = running.commanded_state()
    rest = np.zeros(5)
    with pytest.raises(
        ValueError,
        match=r'velocity of arm_joint_1 reaches \d.\d{4} rad/s at t = 0.\d{3} s, '
        r'outside its limits \[-1.5724, 1.5724\] rad/s',
    ):
        running.follow(
            [0.0, 0.3],
            [current.positions, current.positions + [1.0, 0, 0, 0, 0]],
            [current.velocities, rest],
            [current.accelerations, rest],
        )
    still_completes(running)


def test_the_velocity_check_finds_a_peak_between_samples(sim):
    # Two samples at rest 1.6 s apart: the quintic between them peaks at
    # 15/8 * 1.35 / 1.6 = 1.58 rad/s, over joint 1's limit, though both samples are at rest.
    start = YOUBOT.candle_positions
    with pytest.raises(
        ValueError, match=r'velocity of arm_joint_1 reaches 1.5820 rad/s at t = 0.800 s'
    ):
        sim.follow([0.0, 1.6], [start, start + [1.35, 0, 0, 0, 0]])


def test_the_limit_check_costs_points_not_duration(sim):
    # A day-long hold: a control-grid check would evaluate 86.4 million steps.
    start = YOUBOT.candle_positions
    with pytest.raises(ValueError, match=r"times\[1\] = 86400.0 s is beyond max_duration = 3600"):
        sim.follow([0.0, 86_400.0], [start, start])
    sim.update_rules(max_duration=1e6)
    sim.follow([0.0, 86_400.0], [start, start])
    assert sim.is_executing


def test_rejects_a_trajectory_that_does_not_end_at_rest(sim):
    with pytest.raises(ValueError, match=r"last point's velocity of arm_joint_3 is 0.5 rad/s"):
        sim.follow([1.0], [WAYPOINTS[1]], [[0, 0, 0.5, 0, 0]])


@pytest.mark.parametrize(
    'times, positions, match',
    [
        ([], np.zeros((0, 5)), r'times must hold at least one sample'),
        (
            [-1.0, 0.0],
            np.zeros((2, 5)),
            r'times must be >= 0 \(relative to the start\), got times\[0\]=-1.0',
        ),
        (
            [0.0, 1.0],
            np.zeros((2, 4)),
            r'positions must have shape \(2, 5\) for 2 times, got shape \(2, 4\)',
        ),
        ([[0.0]], np.zeros((1, 5)), r'times must have 1 dimension\(s\), got shape \(1, 1\)'),
        ([1.0], [[np.inf, 0, 0, 0, 0]], r'positions must be finite, got inf at index \(0, 0\)'),
    ],
)
def test_rejects_bad_samples(sim, times, positions, match):
    with pytest.raises(ValueError, match=match):
        sim.follow(times, positions)


def test_rejects_misshaped_velocities(sim):
    with pytest.raises(ValueError, match=r'velocities must have shape \(1, 5\) like positions'):
        sim.follow([1.0], [WAYPOINTS[1]], np.zeros((2, 5)))


@pytest.mark.parametrize(
    'kwargs, match',
    [
        (
            {'initial_positions': [0.0, -0.5, 0.0, 0.0, 0.0]},
            r'initial_positions\[1\] = -0.5 is outside',
        ),
        (
            {'initial_positions': [0.0, 1.0]},
            r'initial_positions must have shape \(5,\), got shape \(2,\)',
        ),
        ({'time_step': 0.0}, r'time_step must be in \(0, 0.01\] s, got 0.0'),
        ({'natural_frequency': -1.0}, r'natural_frequency must be > 0, got -1.0'),
        ({'robot': '/nonexistent.urdf'}, r"urdf_path '/nonexistent.urdf' cannot be read"),
    ],
)
def test_rejects_bad_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ArmSim(**kwargs)


def test_simulations_in_one_process_are_independent():
    with ArmSim() as moving, ArmSim(initial_positions=WAYPOINTS[1]) as still:
        moving.follow(*rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[2], 3.0))
        moving.run(3.5)
        assert still.time == 0.0
        np.testing.assert_allclose(still.joint_states().positions, WAYPOINTS[1])
        np.testing.assert_allclose(moving.joint_states().positions, WAYPOINTS[2], atol=FINAL_GOAL)


# --- the command timeline ---


def timeline_interpolant(samples):
    """The follower's command described by a timeline: Hermite, or a hold for one sample."""
    if len(samples.times) == 1:
        return lambda t: State(
            np.broadcast_to(samples.positions[0], (len(t), 5)),
            np.zeros((len(t), 5)),
            np.zeros((len(t), 5)),
        )
    return make_hermite(*samples).state


def assert_timeline_is_the_command(sim, steps):
    """Step ``sim`` and compare what it commands at each step with its timeline from before."""
    version, start = sim.timeline_version, sim.time
    timeline = sim.command_timeline()
    assert timeline.times[0] == 0.0 and np.all(np.diff(timeline.times) > 0)
    interpolant = timeline_interpolant(timeline)
    commanded = []
    for _ in range(steps):
        commanded.append(sim.commanded_state())
        sim.step()
    offsets = np.arange(steps) * sim.time_step
    expected = interpolant(offsets)
    for nu, tolerance in enumerate((1e-9, 1e-7, 1e-5)):
        got = np.array([state[nu] for state in commanded])
        np.testing.assert_allclose(got, expected[nu], atol=tolerance, err_msg=f"derivative {nu}")
    return version, start


def motion_from(state, goal, duration, offset=0.0, delay=0.0, period=0.01):
    """Samples from ``state`` (moving or not) to rest at ``goal``; first time ``delay``."""
    segment = make_hermite(
        [0.0, duration],
        [state.positions + offset, goal],
        [state.velocities, np.zeros(5)],
        [state.accelerations, np.zeros(5)],
    )
    samples = segment.sample(period)
    return (samples.times + delay, *samples[1:])


actions = st.lists(
    st.tuples(
        st.sampled_from(['now', 'blend', 'later', 'connection', 'abort']),
        st.floats(0.0, 1.5),  # simulated s to run before the action
        st.floats(0.05, 1.0),  # s ahead for 'later', delay for 'connection'
        st.integers(0, 3),  # which goal
        st.floats(1.0, 3.0),  # motion duration
    ),
    min_size=1,
    max_size=4,
)


@settings(max_examples=15, deadline=None)
@given(script=actions)
def test_the_command_timeline_is_the_command_after_any_changes(script):
    """Whatever was accepted, running or waiting, the timeline's interpolant is the command."""
    with ArmSim() as sim:
        assert len(sim.command_timeline().times) == 1
        for kind, before, ahead, goal_index, duration in script:
            sim.run(before)
            goal = WAYPOINTS[1 + goal_index]
            now = sim.time
            start = round(now + ahead, 3) if kind == 'later' else now
            current = sim.commanded_state(start)
            version = sim.timeline_version
            if kind == 'abort':
                sim.abort()
            else:
                motion = motion_from(
                    current,
                    goal,
                    duration,
                    offset=0.01 if kind == 'blend' else 0.0,
                    delay=ahead if kind == 'connection' else 0.0,
                )
                try:
                    sim.follow(*motion, start_time=start)
                except ValueError:
                    assert sim.timeline_version == version  # nothing changed
            assert_timeline_is_the_command(sim, 300)
        # Through the end of everything: the hold.
        sim.run(10.0)
        assert len(sim.command_timeline().times) == 1
        assert_timeline_is_the_command(sim, 50)


def test_the_timeline_holds_a_waiting_trajectory_after_the_running_one(sim):
    times, *states = rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[1], 2.0)
    sim.follow(times, *states)
    sim.run(0.5)
    later = sim.time + 2.5  # the first trajectory is over by then: a hold in between
    sim.follow(*rest_to_rest(WAYPOINTS[1], WAYPOINTS[2], 2.0), start_time=later)
    timeline = sim.command_timeline()
    assert timeline.times[-1] == pytest.approx(2.5 + 2.0)
    # The first trajectory's end (at rest) and the waiting one's start (same position, at rest).
    ends = np.isin(np.round(timeline.times, 9), [1.5, 2.5])
    np.testing.assert_allclose(timeline.positions[ends], [WAYPOINTS[1]] * 2, atol=1e-12)
    np.testing.assert_allclose(timeline.velocities[ends], 0.0, atol=1e-15)
    assert_timeline_is_the_command(sim, 4600)


def test_abort_reports_the_figures_so_far_and_holds(sim):
    times, *states = rest_to_rest(YOUBOT.candle_positions, WAYPOINTS[1], 2.0)
    sim.follow(times, *states)
    sim.follow(*rest_to_rest(WAYPOINTS[1], WAYPOINTS[2], 2.0), start_time=5.0)
    sim.run(1.0)
    commanded = sim.commanded_state().positions
    sim.abort()
    waiting, running = sim.take_reports()
    assert waiting.outcome == 'aborted' and waiting.duration == 0.0
    assert running.outcome == 'aborted' and running.duration == pytest.approx(1.0)
    assert np.all(running.rms_error > 0) and np.all(running.peak_effort > 0)
    assert not sim.is_executing and np.isnan(sim.pending_start_time)
    (held,) = sim.command_timeline().positions
    np.testing.assert_array_equal(held, commanded)
    sim.abort()  # nothing left: nothing happens
    assert not sim.take_reports()
