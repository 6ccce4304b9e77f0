"""Print exact pins of the distributions pip installed in this interpreter's environment.

The ROS wheels also carry egg-info metadata of the packages bundled inside them (``rclpy``,
``action_msgs``, ...); those are not separate distributions on PyPI, so they are left out.
"""

from importlib.metadata import distributions

SKIP = {'pip', 'setuptools', 'wheel'}

pins = set()
for dist in distributions():
    name = dist.metadata['Name']
    if name.lower() in SKIP or (dist.read_text('INSTALLER') or '').strip() != 'pip':
        continue
    pins.add(f"{name}=={dist.version}")
print('\n'.join(sorted(pins, key=str.lower)))
