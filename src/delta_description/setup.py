"""delta_description: One robot definition of the Delta robot (geometry, inertia, joint names), URDF, kinematics, Jacobians, joint-space dynamics, regressors and reference trajectories. Pure Python/numpy.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_description/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_description/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_description'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', sorted(glob.glob('config/*'))),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    description='One robot definition of the Delta robot (geometry, inertia, joint names), URDF, kinematics, Jacobians, joint-space dynamics, regressors and reference trajectories. Pure Python/numpy.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
