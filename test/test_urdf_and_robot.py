"""The URDF and the robot file: generated from one source, loadable by pybullet, validated."""
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from delta_description import RobotDefinitionError, load_robot
from delta_description.robot import robot_file_path
from delta_description.urdf import urdf

ROBOT = load_robot()


def test_urdf_is_a_tree_with_the_robot_files_numbers():
    root = ET.fromstring(urdf(ROBOT))
    joints = {j.get('name'): j for j in root.findall('joint')}
    links = {l.get('name') for l in root.findall('link')}
    children = [j.find('child').get('link') for j in joints.values()]
    assert len(children) == len(set(children))                  # every link has one parent: a tree
    assert set(children) | {ROBOT.base_frame} == links
    for name, phi in zip(ROBOT.joint_names, ROBOT.chain_angles):
        j = joints[name]
        assert j.get('type') == 'revolute'
        xyz = [float(v) for v in j.find('origin').get('xyz').split()]
        assert np.allclose(xyz, [ROBOT.base_radius * np.cos(phi), ROBOT.base_radius * np.sin(phi), 0], atol=1e-9)
        assert float(j.find('limit').get('effort')) == ROBOT.effort_limit
    masses = sum(float(l.find('inertial/mass').get('value')) for l in root.findall('link')
                 if l.find('inertial') is not None)
    assert masses == pytest.approx(3 * ROBOT.upper_arm_mass + 3 * ROBOT.lower_arm_mass + ROBOT.platform_mass)


def test_pybullet_loads_the_urdf_with_its_inertias(tmp_path):
    pybullet = pytest.importorskip('pybullet')
    path = tmp_path / 'delta.urdf'
    path.write_text(urdf(ROBOT))
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                 physicsClientId=client)
        names = [pybullet.getJointInfo(body, k, physicsClientId=client)[1].decode()
                 for k in range(pybullet.getNumJoints(body, physicsClientId=client))]
        assert set(ROBOT.joint_names) <= set(names)
        k = names.index(ROBOT.joint_names[0])
        mass, _, inertia = pybullet.getDynamicsInfo(body, k, physicsClientId=client)[:3]
        assert mass == pytest.approx(ROBOT.upper_arm_mass)
        assert inertia[1] == pytest.approx(ROBOT.upper_arm_inertia_com + ROBOT.motor_inertia)
    finally:
        pybullet.disconnect(client)


def test_robot_file_errors_name_the_field(tmp_path):
    text = robot_file_path().read_text()
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text.replace('upper_arm_length: 0.18', 'upper_arm_length: -0.18'))
    with pytest.raises(RobotDefinitionError, match='upper_arm_length'):
        load_robot(bad)
    bad.write_text(text.replace('  motor_inertia: 0.035', ''))
    with pytest.raises(RobotDefinitionError, match='motor_inertia'):
        load_robot(bad)
    bad.write_text('[1, 2')
    with pytest.raises(RobotDefinitionError, match='YAML'):
        load_robot(bad)
    with pytest.raises(RobotDefinitionError, match='cannot read'):
        load_robot(tmp_path / 'missing.yaml')


def test_reference_robot_values():
    assert (ROBOT.base_radius, ROBOT.platform_radius, ROBOT.upper_arm_length, ROBOT.lower_arm_length) == \
        (0.12, 0.04, 0.18, 0.35)
    assert ROBOT.joint_names == ('delta_joint_1', 'delta_joint_2', 'delta_joint_3')
