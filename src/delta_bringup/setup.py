"""delta_bringup: Process supervision and graph discovery used by scripts/bringup.py and the tests: starts nodes as child processes on a private ROS domain.

Installable both by colcon (ament_python) and by pip into the project's .venv.
"""
from setuptools import find_packages, setup

PACKAGE = 'delta_bringup'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*', '*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    description='Process supervision and graph discovery used by scripts/bringup.py and the tests: starts nodes as child processes on a private ROS domain.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
