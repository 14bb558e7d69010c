"""The robot as line segments for a viewer, from the same kinematics as everything else (no ROS).

For joint angles q (rad) and, optionally, the platform position p (m; default
``fkine(q)``), in the base frame (REP-103, z up):

- ``base``: the triangle through the three motor axes' centres R u_i (z = 0);
- ``upper_arms``: motor centre -> elbow (``kinematics.elbow_positions``);
- ``rods``: the two rods of each parallelogram, offset by +-w/2 along the motor
  axis v_i, from the elbow to the platform attachment p + r u_i;
- ``platform``: the triangle through the attachments p + r u_i.

Each entry is an array (K, 2, 3) of segment end points, m.
"""
from __future__ import annotations

import numpy as np

from .kinematics import chain_frames, elbow_positions, fkine
from .robot import DeltaRobot

PARTS = ('base', 'upper_arms', 'rods', 'platform')
# how every viewer draws each part and path: colour (r, g, b in [0, 1]) and line width (m)
STYLE = {'base': ((0.4, 0.4, 0.45), 0.008), 'upper_arms': ((0.85, 0.45, 0.1), 0.008),
         'rods': ((0.6, 0.6, 0.65), 0.003), 'platform': ((0.2, 0.45, 0.85), 0.006),
         'reference': ((0.1, 0.7, 0.2), 0.002), 'travelled': ((0.85, 0.1, 0.1), 0.002)}


def _triangle(points: np.ndarray) -> np.ndarray:
    return np.stack([points, np.roll(points, -1, axis=0)], axis=1)


def robot_segments(robot: DeltaRobot, q, p=None) -> dict[str, np.ndarray]:
    """{part: (K, 2, 3) segment end points, m} for one pose q (3,), at platform position p."""
    q = np.asarray(q, dtype=float)
    p = fkine(robot, q) if p is None else np.asarray(p, dtype=float)
    u, v = chain_frames(robot)
    motors = robot.base_radius * u
    elbows = elbow_positions(robot, q)
    attach = p + robot.platform_radius * u
    half = 0.5 * robot.parallelogram_width * v
    rods = np.concatenate([np.stack([elbows + half, attach + half], axis=1),
                           np.stack([elbows - half, attach - half], axis=1)])
    return {'base': _triangle(motors), 'upper_arms': np.stack([motors, elbows], axis=1), 'rods': rods,
            'platform': _triangle(attach)}
