r"""Reference trajectories: the paper's three spirals (Section III-A) and a registry.

The paper gives them in mm and s; here they are in m:

==============  ==========================================================
``spiral1``     x = -0.070 + 0.070 cos t,  y = 0.075 sin t,   z = -0.285
``spiral2``     x = -0.050 + 0.050 cos t,  y = 0.050 sin t,   z = -0.290 + 0.0025 t
``spiral3``     x = -0.027 + 0.030 cos 3t, y = 0.030 sin 2t,  z = -0.280
==============  ==========================================================

Velocities and accelerations are analytic. The joint-space reference follows
from the kinematics: theta_d = ikine(p_d), theta_dot_d = J^-1 p_dot_d,
theta_ddot_d = J^-1 (p_ddot_d - Jdot theta_dot_d).

How a run starts: the robot is at rest at the reference's start pose
theta_d(0) at t = 0, while the reference already moves (e.g. spiral1 starts at
0.075 m/s along y): the initial velocity error is the transient every
controller must absorb, as in the paper's figures.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from .kinematics import fkine, ikine, jacob, jacob_dot
from .robot import DeltaRobot

DEFAULT_DURATION = 10.0  # s; contains the paper's 5-6 s disturbance window

# p(t), p_dot(t), p_ddot(t) for t of shape (N,) -> three (N, 3) arrays, m, m/s, m/s^2
TaskSpaceFunction = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _spiral1(t):
    z0 = np.zeros_like(t)
    p = np.stack([-0.070 + 0.070 * np.cos(t), 0.075 * np.sin(t), z0 - 0.285], axis=1)
    v = np.stack([-0.070 * np.sin(t), 0.075 * np.cos(t), z0], axis=1)
    a = np.stack([-0.070 * np.cos(t), -0.075 * np.sin(t), z0], axis=1)
    return p, v, a


def _spiral2(t):
    z0 = np.zeros_like(t)
    p = np.stack([-0.050 + 0.050 * np.cos(t), 0.050 * np.sin(t), -0.290 + 0.0025 * t], axis=1)
    v = np.stack([-0.050 * np.sin(t), 0.050 * np.cos(t), z0 + 0.0025], axis=1)
    a = np.stack([-0.050 * np.cos(t), -0.050 * np.sin(t), z0], axis=1)
    return p, v, a


def _spiral3(t):
    z0 = np.zeros_like(t)
    p = np.stack([-0.027 + 0.030 * np.cos(3 * t), 0.030 * np.sin(2 * t), z0 - 0.280], axis=1)
    v = np.stack([-0.090 * np.sin(3 * t), 0.060 * np.cos(2 * t), z0], axis=1)
    a = np.stack([-0.270 * np.cos(3 * t), -0.120 * np.sin(2 * t), z0], axis=1)
    return p, v, a


TRAJECTORIES: dict[str, TaskSpaceFunction] = {
    'spiral1': _spiral1,
    'spiral2': _spiral2,
    'spiral3': _spiral3,
}
# The paper numbers them 1, 2, 3.
ALIASES = {'1': 'spiral1', '2': 'spiral2', '3': 'spiral3'}
TRAJECTORY_CHOICES = tuple(sorted(TRAJECTORIES)) + tuple(ALIASES)   # every name resolve_name accepts
# What delta_trajectory streams besides these: the pick-and-place cycle (delta_control.timing) and
# motions sent from outside (delta_control.motion)
PICK_PLACE, EXTERNAL = 'pick_place', 'external'
MOTION_SOURCES = (PICK_PLACE, EXTERNAL)


def register_trajectory(name: str, func: TaskSpaceFunction) -> None:
    """Add a task-space trajectory p(t), p_dot(t), p_ddot(t) under ``name``."""
    if not name or name in TRAJECTORIES or name in ALIASES:
        raise ValueError(f'trajectory name {name!r} is empty or already taken')
    TRAJECTORIES[name] = func


def trajectory_names() -> list[str]:
    return sorted(TRAJECTORIES)


def resolve_name(name: str | int) -> str:
    """'1' / 1 / 'spiral1' -> 'spiral1'; unknown names raise listing the valid ones."""
    key = ALIASES.get(str(name), str(name))
    if key not in TRAJECTORIES:
        valid = ', '.join(sorted(ALIASES) + trajectory_names())
        raise ValueError(f'unknown trajectory {name!r}; valid: {valid}')
    return key


@dataclasses.dataclass(frozen=True)
class Reference:
    """A sampled reference, all arrays (N, 3) except t (N,). SI units."""

    name: str
    t: np.ndarray        # s
    p: np.ndarray        # m
    pd: np.ndarray       # m/s
    pdd: np.ndarray      # m/s^2
    q: np.ndarray        # rad
    qd: np.ndarray       # rad/s
    qdd: np.ndarray      # rad/s^2

    def __len__(self) -> int:
        return self.t.shape[0]

    def chunk_fields(self, start: int = 0, stop: int | None = None) -> dict:
        """Samples start..stop-1 under the field names of a reference chunk (chunks.REFERENCE_LAYOUT)."""
        sl = slice(start, stop)
        return {'joint_position': self.q[sl], 'joint_velocity': self.qd[sl], 'joint_acceleration': self.qdd[sl],
                'ee_position': self.p[sl], 'ee_velocity': self.pd[sl], 'ee_acceleration': self.pdd[sl]}


def sample(robot: DeltaRobot, name: str | int, t) -> Reference:
    """Task- and joint-space reference of trajectory ``name`` at times t (s)."""
    key = resolve_name(name)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise ValueError('t must be a finite 1-D array of times (s)')
    p, pd, pdd = TRAJECTORIES[key](t)
    q = ikine(robot, p)
    J = jacob(robot, q, p)
    qd = np.linalg.solve(J, pd[:, :, None])[:, :, 0]
    Jd = jacob_dot(robot, q, qd, p)
    qdd = np.linalg.solve(J, (pdd - np.einsum('nij,nj->ni', Jd, qd))[:, :, None])[:, :, 0]
    return Reference(key, t, p, pd, pdd, q, qd, qdd)


def sample_grid(robot: DeltaRobot, name: str | int, duration: float = DEFAULT_DURATION,
                period: float = 1e-3) -> Reference:
    """The reference on the control grid t = 0, period, ..., duration (inclusive)."""
    if not (duration > 0 and period > 0):
        raise ValueError('duration and period must be > 0 s')
    n = int(round(duration / period))
    return sample(robot, name, np.arange(n + 1) * period)


__all__ = ['TRAJECTORIES', 'Reference', 'sample', 'sample_grid', 'register_trajectory',
           'resolve_name', 'trajectory_names', 'TRAJECTORY_CHOICES', 'PICK_PLACE', 'EXTERNAL', 'MOTION_SOURCES', 'DEFAULT_DURATION', 'fkine']
