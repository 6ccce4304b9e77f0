"""``colcon build`` of ros2_ws works, and the installed ``planner_node`` starts from a sourced install."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

pytestmark = pytest.mark.slow


def test_colcon_build_installs_a_planner_node_that_starts(tmp_path):
    env = {**os.environ, 'PATH': f"{VENV_BIN}{os.pathsep}{os.environ['PATH']}"}
    build = subprocess.run(
        [str(VENV_BIN / 'colcon'), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', str(REPOSITORY / 'ros2_ws' / 'src'),
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert build.returncode == 0, build.stdout + build.stderr
    assert 'Summary: 2 packages finished' in build.stdout, build.stdout

    # As `ros2 run fivebfive_planner planner_node` would: find the package's prefix in the ament
    # index of the sourced install, start lib/<package>/planner_node, stop it once it is ready.
    script = r'''
source install/setup.bash
prefix=$(python -c "from ament_index_python.packages import get_package_prefix as p; print(p('fivebfive_planner'))")
python -c "import fivebfive_planner; print('module', fivebfive_planner.__file__)"
"$prefix/lib/fivebfive_planner/planner_node" --ros-args -p sample_period:=0.02 > node.log 2>&1 &
node=$!
for _ in $(seq 300); do
  grep -q 'ready:' node.log && break
  kill -0 $node 2>/dev/null || break
  sleep 0.1
done
kill -INT $node
wait $node
status=$?
echo "prefix $prefix"
cat node.log
exit $status
'''
    run = subprocess.run(['bash', '-c', script], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"prefix {tmp_path / 'install' / 'fivebfive_planner'}" in run.stdout
    assert f"module {tmp_path / 'install'}" in run.stdout, run.stdout
    assert 'ready: method 5b5' in run.stdout, run.stdout
