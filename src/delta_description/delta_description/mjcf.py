"""MJCF (MuJoCo's model format) of the Delta robot, generated from the robot file (no MuJoCo import).

The same bodies as the pybullet plant, built independently:

* three upper arms on hinges at R u_i about the motor axes v_i (body frame: x along the arm at
  theta = 0, y the motor axis, as in the URDF), the motor's reflected inertia as the hinge's
  ``armature`` (MuJoCo adds it to the joint-space inertia exactly);
* six rods (two per lower arm, m_b / 2 each, solid cylinders of radius ``ROD_RADIUS`` along their
  body x axis) and the platform, each a free body;
* twelve ``connect`` equality constraints (ball joints) between sites: each rod's top end to its
  arm at the elbow +- w/2 along the motor axis, its bottom end to the platform at r u_i +- w/2 v_i.

Bodies are placed at theta = 0 (every arm horizontal), so the model's reference configuration
(qpos0) is a closed one. No
collision geometry (the plant has none). Lengths in m, masses in kg, inertias in kg m^2.
"""
from __future__ import annotations

import math

import numpy as np

from .kinematics import chain_frames, elbow_positions, fkine
from .robot import DeltaRobot

ROD_RADIUS = 0.004      # m, for the rods' inertia only (as the pybullet plant)
SIDES = (1.0, -1.0)     # the two rods of a parallelogram, +w/2 and -w/2 along the motor axis


def rod_inertia(mass: float, length: float, radius: float = ROD_RADIUS) -> tuple[float, float, float]:
    """Solid cylinder along x: (axial, transverse, transverse), kg m^2."""
    axial = 0.5 * mass * radius ** 2
    transverse = mass * (3 * radius ** 2 + length * length) / 12.0
    return axial, transverse, transverse


def quat_x_to(axis) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) rotating the x axis onto the unit vector ``axis``."""
    x = np.array([1.0, 0.0, 0.0])
    axis = np.asarray(axis, dtype=float)
    dot = float(x @ axis)
    if dot < -1 + 1e-12:
        return 0.0, 0.0, 0.0, 1.0
    cross = np.cross(x, axis)
    q = np.array([cross[0], cross[1], cross[2], 1.0 + dot])
    q /= np.linalg.norm(q)
    return float(q[3]), float(q[0]), float(q[1]), float(q[2])


def _v(xs) -> str:
    return ' '.join(f'{float(x):.17g}' for x in xs)


def mjcf(robot: DeltaRobot, period: float = 1e-3, substeps: int = 1, payload: float = 0.0,
         integrator: str = 'Euler', solref: tuple[float, float] | None = None,
         solimp: tuple[float, ...] = (0.9999, 0.9999, 1e-6, 0.5, 2.0)) -> str:
    """The MJCF text. ``solref`` of the loop constraints defaults to (2 dt, 1): the stiffest
    MuJoCo allows without disabling its safety clamp (dt = period / substeps)."""
    dt = period / substeps
    solref = solref or (2.0 * dt, 1.0)
    u, v = chain_frames(robot)
    a, b, w, r, big_r = (robot.upper_arm_length, robot.lower_arm_length, robot.parallelogram_width,
                         robot.platform_radius, robot.base_radius)
    # the reference configuration (qpos0 = 0: every arm horizontal), closed
    q_ref = np.zeros(3)
    p_home = fkine(robot, q_ref)
    elbows = elbow_positions(robot, q_ref)
    ua = rod_inertia(robot.upper_arm_mass, a)
    rod_mass = robot.lower_arm_mass / 2.0
    rod = rod_inertia(rod_mass, b)
    eq = f'solref="{_v(solref)}" solimp="{_v(solimp)}"'
    lines = [f'<mujoco model="{robot.name}">',
             '  <compiler angle="radian" autolimits="true"/>',
             f'  <option timestep="{dt:.17g}" gravity="0 0 {-robot.gravity:.17g}" integrator="{integrator}">',
             '    <flag contact="disable"/>',
             '  </option>',
             '  <worldbody>']
    for i, phi in enumerate(robot.chain_angles):
        half = 0.5 * phi
        lines += [f'    <body name="upper_arm_{i + 1}" pos="{_v(big_r * u[i])}" quat="{_v((math.cos(half), 0, 0, math.sin(half)))}">',
                  f'      <joint name="{robot.joint_names[i]}" type="hinge" axis="0 1 0" armature="{robot.motor_inertia:.17g}"/>',
                  f'      <inertial pos="{robot.upper_arm_com:.17g} 0 0" mass="{robot.upper_arm_mass:.17g}" '
                  f'diaginertia="{_v((ua[0], robot.upper_arm_inertia_com, robot.upper_arm_inertia_com))}"/>']
        for s, sgn in enumerate(SIDES):
            lines.append(f'      <site name="elbow_{i + 1}_{s}" pos="{_v((a, sgn * w / 2, 0.0))}"/>')
        lines.append('    </body>')
    for i in range(3):
        for s, sgn in enumerate(SIDES):
            top = elbows[i] + sgn * w / 2 * v[i]
            bottom = p_home + r * u[i] + sgn * w / 2 * v[i]
            axis = (bottom - top) / np.linalg.norm(bottom - top)
            lines += [f'    <body name="rod_{i + 1}_{s}" pos="{_v((top + bottom) / 2)}" quat="{_v(quat_x_to(axis))}">',
                      '      <freejoint/>',
                      f'      <inertial pos="0 0 0" mass="{rod_mass:.17g}" diaginertia="{_v(rod)}"/>',
                      f'      <site name="rod_{i + 1}_{s}_top" pos="{-b / 2:.17g} 0 0"/>',
                      f'      <site name="rod_{i + 1}_{s}_bottom" pos="{b / 2:.17g} 0 0"/>',
                      '    </body>']
    lines += [f'    <body name="platform" pos="{_v(p_home)}">',
              '      <freejoint/>',
              f'      <inertial pos="0 0 0" mass="{robot.platform_mass + payload:.17g}" '
              f'diaginertia="{_v(robot.platform_inertia_com)}"/>']
    for i in range(3):
        for s, sgn in enumerate(SIDES):
            lines.append(f'      <site name="platform_{i + 1}_{s}" pos="{_v(r * u[i] + sgn * w / 2 * v[i])}"/>')
    lines += ['    </body>', '  </worldbody>', '  <equality>']
    for i in range(3):
        for s in range(2):
            lines.append(f'    <connect site1="elbow_{i + 1}_{s}" site2="rod_{i + 1}_{s}_top" {eq}/>')
            lines.append(f'    <connect site1="platform_{i + 1}_{s}" site2="rod_{i + 1}_{s}_bottom" {eq}/>')
    lines += ['  </equality>', '</mujoco>', '']
    return '\n'.join(lines)
