"""delta_viz: The Delta robot for viewers: markers for RViz and Foxglove (delta_markers), a live view in the browser (delta_view).

Built by colcon (ament_python) or installed by ``make env`` into the project's venv.
Executables go to ``lib/delta_viz/`` (setup.cfg), where ``ros2 run`` looks for them; data
files go to ``share/delta_viz/`` and are found through the ament index.
"""
import glob

from setuptools import find_packages, setup

PACKAGE = 'delta_viz'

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
    description='The Delta robot for viewers: markers for RViz and Foxglove (delta_markers), a live view in the browser (delta_view).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'delta_markers = delta_viz.markers_node:main',
            'delta_view = delta_viz.view_node:main',
        ],
    },
)
