"""delta_hardware: CiA 402 servo drives over CANopen for the Delta robot, simulated drives, the node delta_hardware.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_hardware'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*.eds']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', sorted(glob.glob('config/*'))),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    description='CiA 402 servo drives over CANopen for the Delta robot, simulated drives, the node delta_hardware.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'delta_hardware = delta_hardware.hardware_node:main',
            'delta_sim_drives = delta_hardware.sim_drives:main',
            'delta_can_hub = delta_hardware.bus:main',
        ],
        # python-can's extension point for a transport: can.Bus(interface='delta_hub', channel=PATH)
        'can.interface': ['delta_hub = delta_hardware.bus:HubBus'],
    },
)
