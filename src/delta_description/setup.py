"""delta_description: One robot definition of the Delta robot (geometry, inertia, joint names), URDF, kinematics, Jacobians, joint-space dynamics, regressors and reference trajectories. Pure Python/numpy.

Installable both by colcon (ament_python) and by pip into the project's .venv.
"""
from setuptools import find_packages, setup

PACKAGE = 'delta_description'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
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
