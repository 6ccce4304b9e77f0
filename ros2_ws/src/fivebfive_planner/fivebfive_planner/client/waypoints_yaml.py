"""Taught waypoints from a YAML file, checked once, with errors that name the line and the field.

The format (``fivebfive_planner/data/default_waypoints.yaml`` is an example)::

    name: youBot pick-and-place          # optional, a label for reports
    units: rad                           # optional: rad (default) or deg
    joint_names: [arm_joint_1, arm_joint_2, arm_joint_3, arm_joint_4, arm_joint_5]
    waypoints:
      - {time: 0.0, positions: [0.0, 1.906, -1.11, 0.205, 0.0], name: home}
      - {time: 2.7, positions: [-0.9, 1.448, -1.06, 0.212, 0.4]}
      ...

* ``joint_names``: every joint of the arm exactly once, in any order; ``positions`` follow this
  order.
* ``waypoints``: at least 2; each a mapping with ``positions`` (one number per joint, inside the
  joint ranges), optional ``time`` (s from the start of the motion) and optional ``name`` (a
  label).
* ``time`` is given in every waypoint or in none (then times are assigned from the joint limits);
  the first is 0 (the motion starts at the first waypoint) and they strictly increase.

Angles are DH angles of :mod:`fivebfive_planner.core.kinematics` (the arm stretched horizontally at
zero). Unknown keys are errors, so a typo never silently drops a setting.
"""

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from fivebfive_planner.core import YOUBOT
from fivebfive_planner.yaml_document import FileFormatError, YamlDocument

TOP_LEVEL_KEYS = ('name', 'units', 'joint_names', 'waypoints')
WAYPOINT_KEYS = ('time', 'positions', 'name')
UNITS = {'rad': 1.0, 'deg': np.pi / 180.0}
MIN_WAYPOINTS = 2


def default_waypoints_path():
    """The packaged default taught waypoints of ``make demo`` (a pick-and-place motion), a Path."""
    return Path(str(resources.files('fivebfive_planner') / 'data' / 'default_waypoints.yaml'))


class WaypointFileError(FileFormatError):
    """A waypoint file breaks one rule of the format (``field``: ``'waypoints[3].time'``, ...)."""


@dataclass(frozen=True)
class TaughtWaypoints:
    """Validated waypoints of one file, in the arm's joint order.

    Attributes
    ----------
    joint_names : tuple of str
        The arm's joints (the order of ``positions``' columns), not necessarily the file's order.
    times : ndarray, shape (n,), or None
        s, from 0, strictly increasing; None when the file gives none.
    positions : ndarray, shape (n, dof)
        rad.
    labels : tuple of str
        One per waypoint: its ``name`` or its index.
    name : str
    source : str
    """

    joint_names: tuple
    times: Optional[np.ndarray]
    positions: np.ndarray
    labels: tuple
    name: str
    source: str

    def __post_init__(self):
        for array in (self.times, self.positions):
            if array is not None:
                array.setflags(write=False)


def parse_waypoints(
    text,
    source='<string>',
    joint_names=YOUBOT.joint_names,
    position_lower=YOUBOT.position_lower,
    position_upper=YOUBOT.position_upper,
):
    """Parse and validate the text of a waypoint file.

    Parameters
    ----------
    text : str
        YAML in the format of the module docstring.
    source : str
        Named in error messages.
    joint_names : sequence of str, length dof
        The arm's joints; the file must name exactly these (any order).
    position_lower, position_upper : array_like, shape (dof,)
        Joint ranges (rad) in ``joint_names`` order.

    Returns
    -------
    TaughtWaypoints

    Raises
    ------
    WaypointFileError
        (a ``ValueError``) for the first broken rule, naming ``source:line``, the field and the
        value.
    """
    document = YamlDocument(text, source, WaypointFileError)
    if document.root is None:
        document.fail(None, 'document', f"is empty; expected the keys {list(TOP_LEVEL_KEYS)}")
    top = document.mapping(document.root, '', TOP_LEVEL_KEYS)
    for required in ('joint_names', 'waypoints'):
        if required not in top:
            document.fail(
                document.root, required, "is missing (required keys: joint_names, waypoints)"
            )
    name = document.string(top['name'], 'name') if 'name' in top else Path(source).stem
    units = 'rad'
    if 'units' in top:
        units = (
            document.scalar(top['units']) if isinstance(top['units'], yaml.ScalarNode) else None
        )
        if units not in UNITS:
            document.fail(top['units'], 'units', f"must be one of {list(UNITS)}, got {units!r}")
    order = _column_order(document, top['joint_names'], tuple(joint_names))
    waypoint_nodes = document.sequence(top['waypoints'], 'waypoints')
    if len(waypoint_nodes) < MIN_WAYPOINTS:
        document.fail(
            top['waypoints'],
            'waypoints',
            f"needs at least {MIN_WAYPOINTS} waypoints, got {len(waypoint_nodes)}",
        )

    dof = len(joint_names)
    positions = np.empty((len(waypoint_nodes), dof))
    times, time_nodes, labels = [], [], []
    for k, node in enumerate(waypoint_nodes):
        field = f"waypoints[{k}]"
        items = document.mapping(node, field, WAYPOINT_KEYS)
        if 'positions' not in items:
            document.fail(node, f"{field}.positions", "is missing")
        values = document.sequence(items['positions'], f"{field}.positions")
        if len(values) != dof:
            document.fail(
                items['positions'],
                f"{field}.positions",
                f"has {len(values)} values, expected {dof} (one per joint_names entry)",
            )
        positions[k, order] = [
            document.number(value, f"{field}.positions[{i}]") for i, value in enumerate(values)
        ]
        labels.append(
            document.string(items['name'], f"{field}.name") if 'name' in items else str(k)
        )
        if 'time' in items:
            times.append(document.number(items['time'], f"{field}.time"))
            time_nodes.append((k, items['time']))
    times = _checked_times(document, times, time_nodes, waypoint_nodes)

    positions *= UNITS[units]
    lower, upper = np.asarray(position_lower, dtype=float), np.asarray(position_upper, dtype=float)
    outside = (positions < lower) | (positions > upper)
    if outside.any():
        k, j = (int(i) for i in np.argwhere(outside)[0])
        column = order.index(j)
        scale = UNITS[units]
        document.fail(
            waypoint_nodes[k],
            f"waypoints[{k}].positions[{column}]",
            f"{positions[k, j] / scale:.6g} {units} is outside the range "
            f"[{lower[j] / scale:.6g}, {upper[j] / scale:.6g}] {units} of {joint_names[j]!r}",
        )
    return TaughtWaypoints(tuple(joint_names), times, positions, tuple(labels), name, source)


def _column_order(document, node, joint_names):
    """For each of the file's joint_names entries, its column in the arm's joint order."""
    entries = document.sequence(node, 'joint_names')
    names = [document.string(entry, f"joint_names[{i}]") for i, entry in enumerate(entries)]
    for i, joint in enumerate(names):
        if joint not in joint_names:
            document.fail(
                entries[i],
                f"joint_names[{i}]",
                f"unknown joint {joint!r}; the arm's joints are {list(joint_names)}",
            )
        if joint in names[:i]:
            document.fail(
                entries[i],
                f"joint_names[{i}]",
                f"{joint!r} repeats joint_names[{names.index(joint)}]",
            )
    missing = [joint for joint in joint_names if joint not in names]
    if missing:
        document.fail(
            node, 'joint_names', f"is missing the joints {missing} (every joint exactly once)"
        )
    return [joint_names.index(joint) for joint in names]


def _checked_times(document, times, time_nodes, waypoint_nodes):
    """The waypoint times as an array (None when none given).

    Checked: complete, from 0, increasing.
    """
    if not times:
        return None
    timed = {k for k, _ in time_nodes}
    untimed = [k for k in range(len(waypoint_nodes)) if k not in timed]
    if untimed:
        k = untimed[0]
        document.fail(
            waypoint_nodes[k],
            f"waypoints[{k}].time",
            f"is missing but waypoints[{time_nodes[0][0]}] has one: give time in every "
            "waypoint or in none",
        )
    if times[0] != 0.0:
        document.fail(
            time_nodes[0][1],
            'waypoints[0].time',
            f"must be 0 (the motion starts at the first waypoint), got {times[0]:g}",
        )
    for (k, node), previous, current in zip(time_nodes[1:], times, times[1:]):
        if current <= previous:
            document.fail(
                node,
                f"waypoints[{k}].time",
                f"{current:g} s is not after waypoints[{k - 1}].time = {previous:g} s "
                "(times must strictly increase)",
            )
    return np.array(times)


def load_waypoints(path, **ranges):
    """Read and validate a waypoint file; see :func:`parse_waypoints` for the keyword arguments.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    TaughtWaypoints

    Raises
    ------
    WaypointFileError
        For a file that cannot be read or breaks a rule of the format.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as error:
        raise WaypointFileError(str(path), None, 'file', f"cannot be read: {error}") from error
    return parse_waypoints(text, source=str(path), **ranges)
