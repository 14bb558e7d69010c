"""delta_ident: Bag recording (delta_recorder), PSO and least-squares identification of the dynamic model, and PSO gain tuning.

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_ident/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_ident/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_ident'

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
    description='Bag recording (delta_recorder), PSO and least-squares identification of the dynamic model, and PSO gain tuning.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'delta_recorder = delta_ident.recorder_node:main',
        ],
    },
)
