"""delta_experiments: The paper's experiments, tables and figures (offline runs), and the fault-injection suite of the running stack.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_experiments/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_experiments/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_experiments'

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
    description="The paper's experiments, tables and figures (offline runs), and the fault-injection suite of the running stack.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
