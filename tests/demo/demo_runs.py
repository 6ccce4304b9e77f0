"""What the demo tests share: one quick youBot demo run, and the child processes of a process."""

import os
from contextlib import redirect_stderr, redirect_stdout
from io import StringIO
from pathlib import Path

from fivebfive_sim_bridge.demo.cli import main


def child_pids(pid):
    """Live child processes of ``pid`` (from /proc; zombies count as gone)."""
    children = set()
    for task in Path(f'/proc/{pid}/task').iterdir():
        children.update(int(c) for c in (task / 'children').read_text().split())
    return {c for c in children if alive(c)}


def alive(pid):
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != 'Z'


def quick_demo_run(out):
    """``fivebfive_demo --quick --out out`` in this process.

    Returns
    -------
    dict
        ``status`` (the exit status), ``out``, ``stdout`` (stdout and stderr),
        ``children_before`` and ``children_after`` (this process's live children).
    """
    before = child_pids(os.getpid())
    printed = StringIO()
    with redirect_stdout(printed), redirect_stderr(printed):
        status = main(['--quick', '--out', str(out)])
    return {
        'status': status,
        'out': out,
        'stdout': printed.getvalue(),
        'children_before': before,
        'children_after': child_pids(os.getpid()),
    }
