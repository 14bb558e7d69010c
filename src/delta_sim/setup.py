"""delta_sim: pybullet closed-chain plant of the Delta robot, as a library and as the ROS 2 node delta_plant.

Installable both by colcon (ament_python) and by pip into the project's .venv.
"""
from setuptools import find_packages, setup

PACKAGE = 'delta_sim'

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
    description='pybullet closed-chain plant of the Delta robot, as a library and as the ROS 2 node delta_plant.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'delta_plant = delta_sim.plant_node:main',
        ],
    },
)
