"""The demo's waypoint files.

The packaged default, the format's rules, one error per rule with its line.
"""

import textwrap

import numpy as np
import pytest
from fivebfive_planner.client.waypoints_yaml import (
    WaypointFileError,
    default_waypoints_path,
    load_waypoints,
    parse_waypoints,
)
from fivebfive_planner.core.kinematics import YOUBOT, youbot_forward_kinematics

GOOD = textwrap.dedent("""\
    name: test motion
    joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]
    waypoints:
      - time: 0.0
        positions: [0.0, 1.5, -1.0, 0.5, 0.0]
      - time: 1.5
        positions: [0.5, 1.2, -0.8, 0.4, 0.2]
      - time: 3.0
        positions: [1.0, 1.0, -0.5, 0.3, 0.4]
    """)


def parse(text):
    return parse_waypoints(textwrap.dedent(text), source='motion.yaml')


def edited(old, new):
    assert old in GOOD
    return GOOD.replace(old, new)


def test_default_file_is_a_pick_and_place_inside_the_ranges():
    taught = load_waypoints(default_waypoints_path())
    n = taught.positions.shape[0]
    assert 6 <= n <= 10
    assert taught.joint_names == YOUBOT.joint_names
    assert np.all(taught.positions >= YOUBOT.position_lower) and np.all(
        taught.positions <= YOUBOT.position_upper
    )
    assert taught.times[0] == 0 and np.all(np.diff(taught.times) > 0)
    tool = youbot_forward_kinematics(taught.positions).positions
    # It goes down to a part and back up: the lowest tool points are well below the start and end.
    assert tool[:, 2].min() < min(tool[0, 2], tool[-1, 2]) - 0.1
    assert tool[:, 2].min() > 0.0  # never below the arm's base plate
    assert len(taught.labels) == n and 'pick' in taught.labels and 'place' in taught.labels


def test_good_file_parses_in_the_arms_joint_order():
    text = edited(
        "[arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]",
        "[arm_joint_5, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_1]",
    )
    taught = parse(text)
    np.testing.assert_array_equal(taught.times, [0.0, 1.5, 3.0])
    # The file's first column is joint 5 and its last joint 1; the result is in the arm's order.
    np.testing.assert_array_equal(taught.positions[2], [0.4, 1.0, -0.5, 0.3, 1.0])
    assert taught.name == 'test motion' and taught.labels == ('0', '1', '2')
    assert not taught.positions.flags.writeable


def test_degrees_and_no_times():
    text = textwrap.dedent("""\
        units: deg
        joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]
        waypoints:
          - {positions: [0, 90, -45, 30, 0], name: start}
          - {positions: [10, 80, -40, 20, 5]}
        """)
    taught = parse_waypoints(text, source='/some/dir/motion.yaml')
    assert taught.times is None
    np.testing.assert_allclose(taught.positions[0], np.radians([0, 90, -45, 30, 0]), rtol=1e-15)
    assert taught.labels == ('start', '1') and taught.name == 'motion'


@pytest.mark.parametrize(
    'text, line, match',
    [
        # YAML syntax: the parser's line.
        ("joint_names: [arm_joint_1\nwaypoints: []\n", 2, r"document: not valid YAML"),
        ("", None, r"document: is empty"),
        ("- a\n- b\n", 1, r"must be a mapping with keys"),
        (edited("name: test motion", "nmae: test motion"), 1, r"nmae: unknown key 'nmae'"),
        (
            edited("name: test motion\n", "name: test motion\nname: again\n"),
            2,
            r"name: key 'name' given twice",
        ),
        (
            edited(
                "joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]\n",
                "",
            ),
            1,
            r"joint_names: is missing",
        ),
        (
            "joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]\n",
            1,
            r"waypoints: is missing",
        ),
        (
            edited("name: test motion", "name: test motion\nunits: grad"),
            2,
            r"units: must be one of \['rad', 'deg'\]",
        ),
        (
            edited("arm_joint_2, arm_joint_3", "arm_joint_2, elbow"),
            2,
            r"joint_names\[2\]: unknown joint 'elbow'",
        ),
        (
            edited("arm_joint_2, arm_joint_3", "arm_joint_2, arm_joint_2"),
            2,
            r"joint_names\[2\]: 'arm_joint_2' repeats joint_names\[1\]",
        ),
        (
            edited(", arm_joint_5]", "]"),
            2,
            r"joint_names: is missing the joints \['arm_joint_5'\]",
        ),
        (
            edited("joint_names: [arm_joint_1", "joint_names: [7"),
            2,
            r"joint_names\[0\]: must be a non-empty string",
        ),
        (
            edited(
                "  - time: 1.5\n    positions: [0.5, 1.2, -0.8, 0.4, 0.2]\n  - time: 3.0\n"
                "    positions: [1.0, 1.0, -0.5, 0.3, 0.4]\n",
                "",
            ),
            4,
            r"waypoints: needs at least 2 waypoints, got 1",
        ),
        (
            GOOD.split("waypoints:")[0] + "waypoints: 3\n",
            3,
            r"waypoints: must be a list, got a scalar",
        ),
        (
            edited("  - time: 1.5\n", "  - 1.5\n  - time: 1.5\n"),
            6,
            r"waypoints\[1\]: must be a mapping",
        ),
        (
            edited(
                "    positions: [0.5, 1.2, -0.8, 0.4, 0.2]",
                "    position: [0.5, 1.2, -0.8, 0.4, 0.2]",
            ),
            7,
            r"waypoints\[1\].position: unknown key 'position'",
        ),
        (
            edited(
                "  - time: 1.5\n    positions: [0.5, 1.2, -0.8, 0.4, 0.2]\n", "  - time: 1.5\n"
            ),
            6,
            r"waypoints\[1\].positions: is missing",
        ),
        (
            edited("[0.5, 1.2, -0.8, 0.4, 0.2]", "[0.5, 1.2, -0.8, 0.4]"),
            7,
            r"waypoints\[1\].positions: has 4 values, expected 5",
        ),
        (
            edited("[0.5, 1.2, -0.8, 0.4, 0.2]", "{a: 1}"),
            7,
            r"waypoints\[1\].positions: must be a list",
        ),
        # A non-numeric value, with its own line (positions written one per line).
        (
            edited(
                "    positions: [0.5, 1.2, -0.8, 0.4, 0.2]",
                "    positions:\n      - 0.5\n      - 1.2\n      - abc\n      - 0.4\n      - 0.2",
            ),
            10,
            r"waypoints\[1\].positions\[2\]: must be a number, got 'abc'",
        ),
        (
            edited("[0.5, 1.2, -0.8, 0.4, 0.2]", "[0.5, 1.2, '-0.8', 0.4, 0.2]"),
            7,
            r"positions\[2\]: must be a number, got '-0.8'",
        ),
        (
            edited("[0.5, 1.2, -0.8, 0.4, 0.2]", "[0.5, yes, -0.8, 0.4, 0.2]"),
            7,
            r"positions\[1\]: must be a number, got True",
        ),
        (
            edited("[0.5, 1.2, -0.8, 0.4, 0.2]", "[0.5, .nan, -0.8, 0.4, 0.2]"),
            7,
            r"positions\[1\]: must be finite, got nan",
        ),
        (
            edited("[0.5, 1.2, -0.8, 0.4, 0.2]", "[0.5, 3.0, -0.8, 0.4, 0.2]"),
            6,
            r"waypoints\[1\].positions\[1\]: 3 rad is outside the range "
            r"\[0, 2.70526\] rad of 'arm_joint_2'",
        ),
        (
            edited("  - time: 1.5\n", "  - time: fast\n"),
            6,
            r"waypoints\[1\].time: must be a number, got 'fast'",
        ),
        (edited("  - time: 1.5\n", "  - time: .inf\n"), 6, r"waypoints\[1\].time: must be finite"),
        (
            edited("  - time: 1.5\n    positions", "  - positions"),
            6,
            r"waypoints\[1\].time: is missing but waypoints\[0\] has one",
        ),
        (
            edited("  - time: 0.0\n    positions", "  - positions"),
            4,
            r"waypoints\[0\].time: is missing but waypoints\[1\] has one",
        ),
        (
            edited("  - time: 0.0\n", "  - time: 0.5\n"),
            4,
            r"waypoints\[0\].time: must be 0 .* got 0.5",
        ),
        (
            edited("  - time: 3.0\n", "  - time: 1.5\n"),
            8,
            r"waypoints\[2\].time: 1.5 s is not after waypoints\[1\].time = 1.5 s",
        ),
        (
            edited("  - time: 1.5\n", "  - time: 1.5\n    name: ''\n"),
            7,
            r"waypoints\[1\].name: must be a non-empty string",
        ),
    ],
)
def test_each_rule_names_the_line_and_field(text, line, match):
    with pytest.raises(WaypointFileError, match=match) as caught:
        parse_waypoints(text, source='motion.yaml')
    assert caught.value.line == line
    prefix = 'motion.yaml' if line is None else f'motion.yaml:{line}'
    assert str(caught.value).startswith(f'{prefix}: ')
    assert isinstance(caught.value, ValueError)


def test_the_range_is_checked_in_the_files_units():
    text = edited("name: test motion", "units: deg").replace(
        "[0.5, 1.2, -0.8, 0.4, 0.2]", "[0, 170, 0, 0, 0]"
    )
    with pytest.raises(
        WaypointFileError, match=r"positions\[1\]: 170 deg is outside the range \[0, 155\] deg"
    ):
        parse_waypoints(text, source='motion.yaml')


def test_unreadable_file(tmp_path):
    missing = tmp_path / 'nope.yaml'
    with pytest.raises(WaypointFileError, match=r"nope.yaml: file: cannot be read"):
        load_waypoints(missing)


def test_load_reads_a_file(tmp_path):
    path = tmp_path / 'motion.yaml'
    path.write_text(GOOD.replace("time: 3.0", "time: [3]"), encoding='utf-8')
    with pytest.raises(
        WaypointFileError, match=rf"{path}:8: waypoints\[2\].time: must be a number, got a list"
    ):
        load_waypoints(path)
