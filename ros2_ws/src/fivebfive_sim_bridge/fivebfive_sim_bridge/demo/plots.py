"""The demo's figures (the paper's Fig. 5-10), with matplotlib's object API on the Agg canvas.

No pyplot: every figure is a standalone :class:`matplotlib.figure.Figure` (no global state, no
display needed). The functions take plain numpy arrays, so they know nothing of ROS or the
planners; the core never imports this module.
"""

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

# Methods in distinguishable styles (colour and dash both differ, so the figures survive grey
# print).
_STYLES = {
    '5b5': dict(color='tab:blue', linestyle='-', linewidth=2.0),
    '5b5-opt5': dict(color='tab:green', linestyle='-', linewidth=1.4),
    '5b5-opt3': dict(color='tab:olive', linestyle=(0, (5, 1)), linewidth=1.4),
    '353': dict(color='tab:red', linestyle=':', linewidth=1.8),
    'bspline': dict(color='tab:orange', linestyle='--', linewidth=1.6),
    'minjerk': dict(color='0.35', linestyle=(0, (1, 2, 4, 2)), linewidth=1.2),
}
_FALLBACK_STYLE = dict(color='tab:purple', linestyle='-.', linewidth=1.4)
QUANTITIES = {
    0: ('angle', 'rad'),
    1: ('velocity', 'rad/s'),
    2: ('acceleration', 'rad/s²'),
    3: ('jerk', 'rad/s³'),
}
_DPI = 100


def style(key):
    """Line style keywords (colour, dash, width) of a method key."""
    return _STYLES.get(key, _FALLBACK_STYLE)


def _mark_waypoints(axis, waypoint_times):
    for t in waypoint_times:
        axis.axvline(t, color='0.8', linewidth=0.8, zorder=0)


def _save(figure, path):
    path = Path(path)
    figure.savefig(path, dpi=_DPI)
    return path


def plot_joint_quantity(
    path, nu, curves, labels, joint_names, waypoint_times, waypoint_positions=None, title=''
):
    """One derivative of every joint against time, the methods overlaid (the paper's Fig. 5-7).

    Parameters
    ----------
    path : str or Path
        PNG to write.
    nu : {0, 1, 2, 3}
        Angle, velocity, acceleration or jerk.
    curves : dict of str to (ndarray, ndarray)
        Method key -> ``times`` shape (m,) (s) and values shape (m, dof) in the unit of ``nu``.
    labels : dict of str to str
        Method key -> legend label.
    joint_names : sequence of str, length dof
    waypoint_times : ndarray, shape (n,)
        s; drawn as vertical lines.
    waypoint_positions : ndarray, shape (n, dof), optional
        rad; drawn as markers (angles only).
    title : str

    Returns
    -------
    Path
    """
    quantity, unit = QUANTITIES[nu]
    dof = len(joint_names)
    figure = Figure(figsize=(9.0, 1.9 * dof + 1.0), layout='constrained')
    axes = figure.subplots(dof, 1, sharex=True)
    for j, axis in enumerate(np.atleast_1d(axes)):
        _mark_waypoints(axis, waypoint_times)
        for key, (times, values) in curves.items():
            axis.plot(times, values[:, j], label=labels[key], **style(key))
        if waypoint_positions is not None:
            axis.plot(
                waypoint_times,
                waypoint_positions[:, j],
                'o',
                color='black',
                markersize=4,
                label='waypoints',
                zorder=5,
            )
        axis.set_ylabel(f"{joint_names[j]}\n{quantity} ({unit})")
        axis.grid(True, alpha=0.3)
    axis.set_xlabel("time (s)")
    np.atleast_1d(axes)[0].legend(loc='upper left', bbox_to_anchor=(1.0, 1.0), fontsize='small')
    figure.suptitle(title or f"Joint {quantity} of each method (grey lines: waypoint times)")
    return _save(figure, path)


def plot_tool_paths(
    path, paths, labels, waypoint_tool_positions, waypoint_labels, executed=None, title=''
):
    """The tool's path for each method, in 3-D and from above, with the waypoints (Fig. 8 and 10).

    Parameters
    ----------
    path : str or Path
    paths : dict of str to ndarray
        Method key -> planned tool positions, shape (m, 3), metres (forward kinematics of the
        plan).
    labels : dict of str to str
    waypoint_tool_positions : ndarray, shape (n, 3)
        m.
    waypoint_labels : sequence of str, length n
    executed : dict of str to ndarray, optional
        Method key -> tool positions the simulated arm reported, shape (k, 3), m; thin black lines.
    title : str

    Returns
    -------
    Path
    """
    figure = Figure(figsize=(14.0, 6.5), layout='constrained')
    space = figure.add_subplot(1, 2, 1, projection='3d')
    top = figure.add_subplot(1, 2, 2)
    points = 1e3 * waypoint_tool_positions
    everything = [points, *(1e3 * xyz for xyz in paths.values())]
    for key, xyz in paths.items():
        space.plot(*(1e3 * xyz.T), label=f"{labels[key]} (planned)", **style(key))
        top.plot(*(1e3 * xyz[:, :2].T), **style(key))
    for key, xyz in (executed or {}).items():
        line = dict(color='black', linewidth=0.6, alpha=0.7)
        space.plot(*(1e3 * xyz.T), label=f"{labels[key]} (executed)", **line)
        top.plot(*(1e3 * xyz[:, :2].T), **line)
    space.scatter(*points.T, color='black', s=25, depthshade=False, label='waypoints', zorder=5)
    top.plot(*points[:, :2].T, 'o', color='black', markersize=5, zorder=5)
    seen = set()
    for label, point in zip(waypoint_labels, points):
        if label not in seen:  # a motion that returns home would print its label twice
            space.text(*point, f" {label}", fontsize='small')
            top.annotate(
                label, point[:2], textcoords='offset points', xytext=(4, 4), fontsize='small'
            )
            seen.add(label)
    # Equal scales on every axis: a path's shape is what the figure is about.
    stacked = np.vstack(everything)
    space.set_box_aspect(np.maximum(np.ptp(stacked, axis=0), 1e-3))
    top.set_aspect('equal', adjustable='datalim')
    space.set_xlabel("x (mm)")
    space.set_ylabel("y (mm)")
    space.set_zlabel("z (mm)")
    top.set_xlabel("x (mm)")
    top.set_ylabel("y (mm)")
    top.set_title("seen from above", fontsize='medium')
    top.grid(True, alpha=0.3)
    space.legend(loc='upper left', fontsize='small')
    figure.suptitle(title or "Tool path in the arm's base frame")
    return _save(figure, path)


def plot_joint_series(path, series, labels, joint_names, waypoint_times, quantity, unit, title=''):
    """A measured quantity of every joint against time, the methods overlaid.

    For the torques and the tracking error.

    Parameters
    ----------
    path : str or Path
    series : dict of str to (ndarray, ndarray)
        Method key -> ``times`` shape (m,) (s, from the start of the motion) and values shape (m,
        dof).
    labels : dict of str to str
    joint_names : sequence of str, length dof
    waypoint_times : ndarray, shape (n,)
    quantity, unit : str
        For the axis labels.
    title : str

    Returns
    -------
    Path
    """
    dof = len(joint_names)
    figure = Figure(figsize=(9.0, 1.9 * dof + 1.0), layout='constrained')
    axes = np.atleast_1d(figure.subplots(dof, 1, sharex=True))
    for j, axis in enumerate(axes):
        _mark_waypoints(axis, waypoint_times)
        for key, (times, values) in series.items():
            axis.plot(times, values[:, j], label=labels[key], **style(key))
        axis.set_ylabel(f"{joint_names[j]}\n{quantity} ({unit})")
        axis.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(loc='upper left', bbox_to_anchor=(1.0, 1.0), fontsize='small')
    figure.suptitle(title or f"Joint {quantity} of each method")
    return _save(figure, path)
