"""delta_ident: Bag recording (delta_recorder), PSO and least-squares identification of the dynamic model, and PSO gain tuning.

Installable both by colcon (ament_python) and by pip into the project's .venv.
"""
from setuptools import find_packages, setup

PACKAGE = 'delta_ident'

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
    description='Bag recording (delta_recorder), PSO and least-squares identification of the dynamic model, and PSO gain tuning.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
