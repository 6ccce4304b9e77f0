"""Setuptools packaging of the ``fivebfive_planner`` ROS 2 package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'fivebfive_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The youBot's URDF (python -m fivebfive_planner.robot.youbot_urdf).
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
        # Each shipped robot's MoveIt joint_limits.yaml, config/robots/<robot>/.
        *(
            ('share/' + package_name + '/' + folder, glob(folder + '/*.yaml'))
            for folder in sorted(glob('config/robots/*'))
        ),
        # The parameter file (make reference), the default waypoints and the Fast DDS profile.
        (
            'share/' + package_name + '/config',
            sorted(
                glob('config/*.yaml')
                + glob('config/*.xml')
                + glob('fivebfive_planner/data/*.yaml')
            ),
        ),
    ],
    package_data={package_name: ['data/*.yaml']},
    install_requires=['setuptools', 'numpy', 'scipy'],
    zip_safe=True,
    maintainer='fivebfive maintainers',
    maintainer_email='maintainers@fivebfive.invalid',
    description='5-B-5 joint trajectory planner (quintic - NURBS - quintic)',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner_node = fivebfive_planner.node.planner_node:main',
        ],
    },
)
