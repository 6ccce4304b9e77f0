"""A colcon-installed ``bridge_node`` finds its URDF in ``share/`` and starts from a sourced install."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

pytestmark = pytest.mark.slow


def test_installed_bridge_node_loads_the_installed_urdf(tmp_path):
    env = {**os.environ, 'PATH': f"{VENV_BIN}{os.pathsep}{os.environ['PATH']}"}
    build = subprocess.run(
        [str(VENV_BIN / 'colcon'), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', str(REPOSITORY / 'ros2_ws' / 'src'), '--packages-up-to', 'fivebfive_sim_bridge',
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=240)
    assert build.returncode == 0, build.stdout + build.stderr
    # As `ros2 run fivebfive_sim_bridge bridge_node` would: lib/<package>/bridge_node of the sourced
    # install, stopped with SIGINT once it is ready.
    script = r'''
source install/setup.bash
prefix=$(python -c "from ament_index_python.packages import get_package_prefix as p; print(p('fivebfive_sim_bridge'))")
"$prefix/lib/fivebfive_sim_bridge/bridge_node" --ros-args -p real_time_factor:=0.0 > node.log 2>&1 &
node=$!
for _ in $(seq 300); do
  grep -q 'ready:' node.log && break
  kill -0 $node 2>/dev/null || break
  sleep 0.1
done
kill -INT $node
wait $node
status=$?
cat node.log
exit $status
'''
    run = subprocess.run(['bash', '-c', script], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    installed_urdf = tmp_path / 'install' / 'fivebfive_sim_bridge' / 'share' / 'fivebfive_sim_bridge' / 'urdf'
    assert f"ready: {installed_urdf / 'youbot_arm.urdf'}" in run.stdout, run.stdout
