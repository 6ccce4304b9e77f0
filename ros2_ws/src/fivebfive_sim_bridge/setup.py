"""Setup script of the fivebfive_sim_bridge ROS 2 package (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'fivebfive_sim_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The parameter file (make reference) and the Foxglove layout for the demo's bag.
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.json')),
    ],
    install_requires=['setuptools', 'numpy', 'pybullet', 'rosbags'],
    zip_safe=True,
    maintainer='fivebfive maintainers',
    maintainer_email='maintainers@fivebfive.invalid',
    description='Headless PyBullet youBot arm that executes planned joint trajectories',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bridge_node = fivebfive_sim_bridge.bridge_node:main',
            'fivebfive_demo = fivebfive_sim_bridge.demo.cli:main',
        ],
        # Loopback DDS and a private domain for every pytest session of this environment.
        'pytest11': ['fivebfive = fivebfive_sim_bridge.testing.plugin'],
    },
)
