"""delta_sim: pybullet closed-chain plant of the Delta robot, as a library and as the ROS 2 node delta_plant.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_sim/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_sim/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_sim'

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
    description='pybullet closed-chain plant of the Delta robot, as a library and as the ROS 2 node delta_plant.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'delta_plant = delta_sim.plant_node:main',
        ],
    },
)
