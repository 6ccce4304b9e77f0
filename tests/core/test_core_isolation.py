"""The math core stands alone, without rclpy, pybullet or matplotlib.

It imports and plans without rclpy, pybullet or matplotlib, and its modules import nothing but
numpy, scipy, the standard library and each other.
"""

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import fivebfive_planner.core
import pytest

CORE = Path(fivebfive_planner.core.__file__).parent
BLOCKED = ('rclpy', 'pybullet', 'matplotlib')
THIRD_PARTY_ALLOWED = {'numpy', 'scipy'}

ISOLATED_RUN = textwrap.dedent(f"""
    import importlib.abc
    import sys

    BLOCKED = {BLOCKED!r}

    def blocked(name):
        return name.partition('.')[0] in BLOCKED

    class Unimportable(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if blocked(name):
                raise ModuleNotFoundError(
                    f"{{name}} is made unimportable for this test", name=name
                )
            return None

    # Whatever site start-up loaded is forgotten, so a later import has to go through the finder.
    for name in [name for name in sys.modules if blocked(name)]:
        del sys.modules[name]
    sys.meta_path.insert(0, Unimportable())
    for name in BLOCKED + ('rclpy.node', 'matplotlib.pyplot'):
        try:
            __import__(name)
        except ImportError:
            pass
        else:
            sys.exit(f"the finder failed: {{name}} imported")

    import numpy as np
    import fivebfive_planner.core as core
    from fivebfive_planner.core import (
        NurbsCurve, make_interp_nurbs, quintic_segment, plan_5b5, plan_353, plan_bspline,
        plan_minjerk, Trajectory, Limits, metrics, PlanningError)
    from fivebfive_planner.core.kinematics import youbot_forward_kinematics

    times = np.array([0.0, 1.0, 2.5, 3.5, 5.0])
    positions = np.array([[0.0, 0.5, -0.5, 0.3, 0.0], [0.4, 0.9, -1.0, 0.6, 0.2],
                          [0.8, 1.2, -1.3, 0.2, 0.5], [1.0, 0.9, -0.8, 0.1, 0.3],
                          [1.2, 0.6, -0.4, 0.4, 0.0]])
    for planner in (plan_5b5, plan_353, plan_bspline, plan_minjerk):
        trajectory = planner(times, positions, limits=Limits(max_velocity=1.0))
        error = metrics(
            trajectory, (times * trajectory.info['time_scale'], positions)
        ).waypoint_error
        if not error < 1e-9:
            sys.exit(f"{{planner.__name__}} misses its waypoints by {{error}}")
    tool = youbot_forward_kinematics(plan_5b5(times, positions).sample(0.1).positions)
    if not np.all(np.isfinite(tool.positions)):
        sys.exit("forward kinematics gave non-finite tool positions")
    leaked = sorted(name for name in sys.modules if blocked(name))
    if leaked:
        sys.exit(f"blocked modules were loaded: {{leaked}}")
    print("core ok:", len(tool.positions), "tool poses")
""")


def test_core_imports_and_plans_with_rclpy_pybullet_and_matplotlib_unimportable():
    result = subprocess.run(
        [sys.executable, '-c', ISOLATED_RUN], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr + result.stdout
    assert result.stdout.startswith('core ok:')


def test_the_isolated_run_fails_when_the_core_needs_a_blocked_module():
    # The same harness, with a core that imports matplotlib: it must not pass.
    needy = ISOLATED_RUN.replace(
        'import fivebfive_planner.core as core', 'import matplotlib.pyplot as core'
    )
    result = subprocess.run(
        [sys.executable, '-c', needy], capture_output=True, text=True, timeout=120
    )
    assert result.returncode != 0
    assert 'matplotlib is made unimportable' in result.stderr


# -- static check of every import in core/ --------------------------------------------------------
def forbidden_imports(source, siblings):
    """Imports of ``source`` that are not numpy, scipy, the standard library or a sibling module.

    Parameters
    ----------
    source : str
        Python source of one module of the core.
    siblings : set of str
        Names of the core's modules (and subpackages).

    Returns
    -------
    list of str
        One description per offending import, dynamic imports included.
    """
    allowed = THIRD_PARTY_ALLOWED | set(sys.stdlib_module_names)
    problems = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if not _allowed_absolute(alias.name, allowed, siblings):
                    problems.append(f"line {node.lineno}: import {alias.name}")
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                ok = _allowed_absolute(node.module, allowed, siblings)
            elif node.level == 1 and node.module:
                ok = node.module.partition('.')[0] in siblings
            elif node.level == 1:
                ok = all(alias.name in siblings for alias in node.names)
            else:
                ok = False  # beyond core/: the package's ROS or sim side
            if not ok:
                problems.append(
                    f"line {node.lineno}: from {'.' * node.level}{node.module or ''} import ..."
                )
        elif isinstance(node, ast.Call):
            function = node.func
            name = (
                function.attr
                if isinstance(function, ast.Attribute)
                else getattr(function, 'id', None)
            )
            if name in ('__import__', 'import_module'):
                problems.append(f"line {node.lineno}: dynamic import via {name}()")
    return problems


def _allowed_absolute(module, allowed, siblings):
    top, _, rest = module.partition('.')
    if top in allowed:
        return True
    # fivebfive_planner.core.<sibling> is a sibling too, spelt out.
    return module.startswith('fivebfive_planner.core.') and rest.split('.')[1] in siblings


def core_modules():
    return sorted(CORE.rglob('*.py'))


def sibling_names():
    return {path.stem for path in CORE.glob('*.py')} | {
        path.name for path in CORE.iterdir() if path.is_dir()
    }


def test_the_core_has_modules_to_check():
    names = {path.stem for path in core_modules()}
    assert {
        'trajectory',
        'quintic',
        'planners',
        'limits',
        'metrics',
        'nurbs',
        'kinematics',
    } <= names


@pytest.mark.parametrize('path', core_modules(), ids=lambda path: path.name)
def test_core_module_imports_only_numpy_scipy_stdlib_and_siblings(path):
    assert forbidden_imports(path.read_text(encoding='utf-8'), sibling_names()) == []


@pytest.mark.parametrize(
    'source, offender',
    [
        ('import rclpy', 'import rclpy'),
        ('import numpy as np\nfrom matplotlib import pyplot', 'from matplotlib import ...'),
        ('def plot():\n    import pybullet\n', 'import pybullet'),
        ('from ..planner_node import PlannerNode', 'from ..planner_node import ...'),
        ('from .missing import thing', 'from .missing import ...'),
        (
            'from fivebfive_planner.node.conversions import to_msg',
            'from fivebfive_planner.node.conversions import ...',
        ),
        (
            'import importlib\nviz = importlib.import_module("matplotlib")',
            'dynamic import via import_module()',
        ),
    ],
)
def test_the_static_check_catches_forbidden_imports(source, offender):
    problems = forbidden_imports(source, {'nurbs', 'trajectory'})
    assert len(problems) == 1 and problems[0].endswith(offender)


def test_the_static_check_accepts_what_the_core_may_import():
    source = textwrap.dedent("""
        from __future__ import annotations
        import math, dataclasses
        import numpy as np
        import scipy.linalg
        from scipy.interpolate import PPoly
        from . import nurbs
        from .trajectory import Trajectory
        from fivebfive_planner.core.nurbs import NurbsCurve
    """)
    assert forbidden_imports(source, {'nurbs', 'trajectory'}) == []


# -- the core's import graph runs one way ---------------------------------------------------------
def sibling_imports(source, siblings):
    """The core modules ``source`` imports, deferred (in-function) imports included, as a set."""
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                imported.add(node.module.partition('.')[0])
            else:
                imported.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and (node.module or '').startswith(
            'fivebfive_planner.core.'
        ):
            imported.add(node.module.split('.')[2])
        elif isinstance(node, ast.Import):
            imported.update(
                alias.name.split('.')[2]
                for alias in node.names
                if alias.name.startswith('fivebfive_planner.core.')
            )
    return imported & siblings


def import_cycle(graph):
    """One cycle of ``graph`` (module -> imported modules) as a list of names, or None."""
    state = {}

    def visit(module, path):
        state[module] = 'open'
        for imported in sorted(graph.get(module, ())):
            if state.get(imported) == 'open':
                return path[path.index(imported) :] + [imported]
            if imported not in state:
                found = visit(imported, path + [imported])
                if found:
                    return found
        state[module] = 'done'
        return None

    for module in sorted(graph):
        if module not in state:
            found = visit(module, [module])
            if found:
                return found
    return None


def test_the_core_import_graph_has_no_cycle_even_through_deferred_imports():
    siblings = sibling_names()
    graph = {
        path.stem: sibling_imports(path.read_text(encoding='utf-8'), siblings) - {path.stem}
        for path in CORE.glob('*.py')
        if path.stem != '__init__'
    }
    assert graph['planners'] >= {'fivebfive', 'optimize'}
    assert import_cycle(graph) is None


def test_the_cycle_check_finds_a_deferred_import_cycle():
    siblings = {'planners', 'optimize', 'nurbs'}
    graph = {
        'planners': sibling_imports('from .optimize import optimize_jerk', siblings),
        'optimize': sibling_imports(
            'def solve():\n    from .planners import build_5b5\n', siblings
        ),
        'nurbs': set(),
    }
    assert import_cycle(graph) == ['optimize', 'planners', 'optimize']
