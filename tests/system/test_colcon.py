"""``colcon build`` of ros2_ws works; the installed nodes start and the installed demo plans.

One build serves every check; each node is started as ``ros2 run <package> <node>`` would: find the
package's prefix in the ament index of the sourced install, start ``lib/<package>/<node>``, stop it
with SIGINT once it is ready, and expect a clean exit. The demo (a subpackage, which an install
without it would silently drop) plans from the install in ``--plan-only`` mode.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
ENV = {**os.environ, 'PATH': f"{VENV_BIN}{os.pathsep}{os.environ['PATH']}"}

pytestmark = pytest.mark.slow

START_INSTALLED_NODE = r'''
source install/setup.bash
prefix=$(python -c \
  "from ament_index_python.packages import get_package_prefix as p; print(p('$0'))")
python -c "import $0; print('module', $0.__file__)"
"$prefix/lib/$0/$1" --ros-args "${@:2}" > "$1.log" 2>&1 &
node=$!
for _ in $(seq 300); do
  grep -q 'ready:' "$1.log" && break
  kill -0 $node 2>/dev/null || break
  sleep 0.1
done
kill -INT $node
wait $node
status=$?
echo "prefix $prefix"
cat "$1.log"
exit $status
'''

# The demo is a subpackage of fivebfive_sim_bridge: its console script runs from the install too.
RUN_INSTALLED_DEMO = r'''
source install/setup.bash
prefix=$(python -c \
  "from ament_index_python.packages import get_package_prefix as p; print(p('$0'))")
python -c "import $0.demo.cli as cli; print('module', cli.__file__)"
echo "prefix $prefix"
"$prefix/lib/$0/fivebfive_demo" --plan-only --quick --out demo_output
'''


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """A colcon build and install of both packages, made once for this module."""
    root = tmp_path_factory.mktemp('colcon')
    build = subprocess.run(
        [
            str(VENV_BIN / 'colcon'),
            '--log-base',
            str(root / 'log'),
            'build',
            '--base-paths',
            str(REPOSITORY / 'ros2_ws' / 'src'),
            '--build-base',
            str(root / 'build'),
            '--install-base',
            str(root / 'install'),
        ],
        cwd=root,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    assert 'Summary: 2 packages finished' in build.stdout, build.stdout
    return root


def run_installed(workspace, script, package, *arguments):
    """Run a bash ``script`` in the sourced install; it reports the package's prefix and module."""
    run = subprocess.run(
        ['bash', '-c', script, package, *arguments],
        cwd=workspace,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"prefix {workspace / 'install' / package}" in run.stdout, run.stdout
    assert f"module {workspace / 'install'}" in run.stdout, run.stdout
    return run.stdout


def start_installed(workspace, package, executable, *ros_arguments):
    return run_installed(workspace, START_INSTALLED_NODE, package, executable, *ros_arguments)


FIND_INSTALLED_CONFIG = r'''
source install/setup.bash
python -c "
from ament_index_python.packages import get_package_share_directory
from fivebfive_planner.ros.share import share_file
print('index', get_package_share_directory('$0'))
print('share_file', share_file('$0', 'config/$1.yaml'))
"
'''


@pytest.mark.parametrize(
    'package, executable, argument, ready',
    [
        ('fivebfive_planner', 'planner_node', 'sample_period:=0.02', 'ready: method 5b5'),
        (
            'fivebfive_sim_bridge',
            'bridge_node',
            'real_time_factor:=0.0',
            'ready: youbot_arm from {install}/fivebfive_planner/share/fivebfive_planner/urdf/'
            'youbot_arm.urdf',
        ),
    ],
    ids=['planner_node', 'bridge_node'],
)
def test_the_installed_node_starts_reading_its_installed_parameter_file(
    workspace, package, executable, argument, ready
):
    """share/<package>/config/<node>.yaml: in the ament index, found by share_file, readable.

    One start of the installed node with that file, a remapped namespace and a ``-p`` after them:
    the planner is ready with its method, the bridge with the installed URDF.
    """
    run = subprocess.run(
        ['bash', '-c', FIND_INSTALLED_CONFIG, package, executable],
        cwd=workspace,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    share = workspace / 'install' / package / 'share' / package
    installed = share / 'config' / f'{executable}.yaml'
    assert f"index {share}\n" in run.stdout and f"share_file {installed}\n" in run.stdout, (
        run.stdout
    )
    source = REPOSITORY / 'ros2_ws' / 'src' / package / 'config' / f'{executable}.yaml'
    assert installed.read_text() == source.read_text()
    output = start_installed(
        workspace,
        package,
        executable,
        '--params-file',
        str(installed),
        '-r',
        '__ns:=/left',
        '-p',
        argument,
    )
    assert 'ready:' in output and '/left/' in output, output
    assert ready.format(install=workspace / 'install') in output, output


def test_the_fast_dds_profile_is_installed_and_found(workspace):
    run = subprocess.run(
        ['bash', '-c', 'source install/setup.bash && python -m fivebfive_planner.ros.dds_profile'],
        cwd=workspace,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    installed = (
        workspace / 'install' / 'fivebfive_planner' / 'share' / 'fivebfive_planner' / 'config'
    )
    assert run.returncode == 0 and run.stdout == f"{installed / 'fastdds.xml'}\n", run.stderr
    source = REPOSITORY / 'ros2_ws' / 'src' / 'fivebfive_planner' / 'config' / 'fastdds.xml'
    assert (installed / 'fastdds.xml').read_text() == source.read_text()


def test_the_foxglove_layout_is_installed_beside_the_bridges_parameter_file(workspace):
    name = 'foxglove_layout.json'
    installed = workspace / 'install' / 'fivebfive_sim_bridge' / 'share' / 'fivebfive_sim_bridge'
    source = REPOSITORY / 'ros2_ws' / 'src' / 'fivebfive_sim_bridge' / 'config' / name
    assert (installed / 'config' / name).read_text() == source.read_text()


def test_installed_demo_plans_from_the_install(workspace):
    output = run_installed(workspace, RUN_INSTALLED_DEMO, 'fivebfive_sim_bridge')
    for name in ('report.md', 'metrics.json', 'tool_path.png'):
        assert (workspace / 'demo_output' / name).is_file(), output
