"""delta_node_common: What every node of the Delta stack shares: main(), the spin loop, the topics' QoS and the Fast DDS profile.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_node_common/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_node_common/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_node_common'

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
    description="What every node of the Delta stack shares: main(), the spin loop, the topics' QoS and the Fast DDS profile.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
