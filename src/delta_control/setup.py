"""delta_control: Computed-torque PD, SMC, fractional-order SMC and super-twisting laws (and the law plug-in interface), Caputo operators, and the ROS 2 nodes delta_controller and delta_trajectory.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_control/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_control/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_control'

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
    description='Computed-torque PD, SMC, fractional-order SMC and super-twisting laws (and the law plug-in interface), Caputo operators, and the ROS 2 nodes delta_controller and delta_trajectory.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'delta_controller = delta_control.controller_node:main',
            'delta_trajectory = delta_control.trajectory_node:main',
        ],
        # the built-in control laws, found as every installed law is (delta_control.law_api)
        'delta_control.laws': [
            'pd = delta_control.laws:PDLaw',
            'smc = delta_control.laws:SMCLaw',
            'fosmc = delta_control.laws:FOSMCLaw',
            'sta = delta_control.laws:STALaw',
        ],
    },
)
