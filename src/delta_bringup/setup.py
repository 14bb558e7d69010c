"""delta_bringup: Process supervision and graph discovery: starts the stack as child processes on a private ROS domain (scripts/bringup.py) and observes the run.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_bringup/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_bringup/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_bringup'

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
    description='Process supervision and graph discovery: starts the stack as child processes on a private ROS domain (scripts/bringup.py) and observes the run.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
