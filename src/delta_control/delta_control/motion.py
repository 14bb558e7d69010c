r"""Motions a user sends: interpolation, splicing onto the motion under way, and feasibility (no ROS).

A *motion* is a piecewise polynomial of time through waypoints, in joint space (rad) or in task
space (the platform position in ``delta_base``, m), interpolated as ros2_controllers'
joint_trajectory_controller does:

=======================================  ==================================================
waypoints give                            segments
=======================================  ==================================================
positions, velocities and accelerations   quintic Hermite (continuous acceleration)
positions and velocities                  cubic Hermite (continuous velocity)
positions only                            a C2 cubic spline, ending at rest
=======================================  ==================================================

The first segment starts from the reference's own state at the motion's start time (position,
velocity and, for quintics, acceleration), so a motion is continuous with what it replaces:
:class:`Timeline` keeps the motion under way up to the new one's start and the new one from there
(replace-from-start-time), and holds the last point after the end (velocity and acceleration
zero: the last waypoint must be at rest, as joint_trajectory_controller requires by default).

:func:`check` refuses a motion before anything moves, naming the first thing wrong
(:class:`MotionRefused` ``kind``): non-finite numbers, times that do not increase, a point outside
the workspace or near a singularity (the kinematics' own errors), the joint limits, the actuators'
velocity and acceleration limits, and the effort the dynamic model says the motion needs.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from delta_description.dynamics import DeltaDynamics
from delta_description.kinematics import SingularityError, WorkspaceError, fkine, ikine, jacob, jacob_dot
from delta_description.robot import DeltaRobot

if TYPE_CHECKING:
    from scipy.interpolate import PPoly
from delta_description.trajectories import Reference

JOINT, TASK = 'joint', 'task'
# refusal kinds, in the order check() looks for them (the status topic's ``kind``)
REFUSALS = ('inactive', 'empty', 'joint_names', 'size', 'non_finite', 'times', 'start', 'end_velocity', 'workspace',
            'singularity', 'joint_limit', 'velocity_limit', 'acceleration_limit', 'effort_limit')
START_TOLERANCE = 1e-3     # rad or m: a first point at time 0 must be this close to the reference
MAX_DURATION_S = 60.0      # s: the longest motion in one message (checked on the control grid: 60,000 samples)


class MotionRefused(ValueError):
    """A motion that cannot be followed; ``kind`` is one of ``REFUSALS``."""

    def __init__(self, kind: str, message: str):
        assert kind in REFUSALS, kind
        super().__init__(message)
        self.kind = kind


@dataclasses.dataclass(frozen=True)
class Waypoints:
    """What a message asks for: times from the motion's start (s, (n,)), positions (n, 3) and,
    optionally, velocities and accelerations (n, 3); ``space`` is JOINT or TASK."""
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    space: str = JOINT

    @property
    def timed(self) -> bool:
        """Whether the points carry times (not all zero); untimed paths are timed by the planner (delta_control.timing)."""
        return bool(np.any(self.times != 0.0))


def waypoints(times, positions, velocities=None, accelerations=None, space: str = JOINT) -> Waypoints:
    """Waypoints from plain sequences, shapes and numbers checked (MotionRefused)."""
    t = np.asarray(times, dtype=float).reshape(-1)
    if t.size == 0:
        raise MotionRefused('empty', 'the motion has no points')
    arrays = []
    for name, values in (('positions', positions), ('velocities', velocities), ('accelerations', accelerations)):
        if values is None or len(values) == 0:
            arrays.append(None)
            continue
        a = np.asarray(values, dtype=float)
        if a.shape != (t.size, 3):
            raise MotionRefused('size', f'{name}: expected {t.size} points of 3 values, got shape {a.shape}')
        arrays.append(a)
    if arrays[0] is None:
        raise MotionRefused('size', 'positions: every point needs 3 positions')
    if arrays[2] is not None and arrays[1] is None:
        raise MotionRefused('size', 'accelerations without velocities: give both or neither')
    for name, a in zip(('time_from_start', 'positions', 'velocities', 'accelerations'), (t, *arrays)):
        if a is not None and not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero(~np.isfinite(a).reshape(t.size, -1).all(axis=1))[0])
            raise MotionRefused('non_finite', f'point {bad}: {name} is not finite')
    if np.any(t < 0):
        raise MotionRefused('times', 'time_from_start must not be negative')
    if t[-1] > MAX_DURATION_S:
        raise MotionRefused('times', f'the motion lasts {t[-1]:g} s: at most {MAX_DURATION_S:g} s in one message '
                                     '(send a longer one in parts, each starting where the last ends)')
    timed = np.any(t != 0.0)
    if timed and np.any(np.diff(t) <= 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise MotionRefused('times', f'point {i}: time_from_start {t[i]:g} s does not increase '
                                     f'(point {i - 1}: {t[i - 1]:g} s)')
    return Waypoints(t, arrays[0], arrays[1], arrays[2], space)


def _quintic(t, p, v, a) -> PPoly:
    """The quintic Hermite through (p, v, a) at knots t: PPoly, coefficients (6, m, 3)."""
    from scipy.interpolate import PPoly     # here: scipy.interpolate is 0.4 s of a node's start
    h = np.diff(t)[:, None]
    p0, p1, v0, v1, a0, a1 = p[:-1], p[1:], v[:-1], v[1:], a[:-1], a[1:]
    c0, c1, c2 = p0, v0, a0 / 2
    c3 = (20 * (p1 - p0) - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h ** 2) / (2 * h ** 3)
    c4 = (30 * (p0 - p1) + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h ** 2) / (2 * h ** 4)
    c5 = (12 * (p1 - p0) - 6 * (v1 + v0) * h - (a0 - a1) * h ** 2) / (2 * h ** 5)
    return PPoly(np.stack([c5, c4, c3, c2, c1, c0]), t)


class Motion:
    """A piecewise polynomial from ``t0`` to ``t_end`` (s, absolute), in ``space``; the last point held."""

    def __init__(self, poly: PPoly | None, t0: float, space: str, hold=None):
        self.poly, self.t0, self.space = poly, float(t0), space
        self.t_end = float(poly.x[-1]) if poly is not None else self.t0
        self._d1 = poly.derivative(1) if poly is not None else None
        self._d2 = poly.derivative(2) if poly is not None else None
        self.hold = np.asarray(hold if hold is not None else poly(self.t_end), dtype=float)

    @classmethod
    def at_rest(cls, position, t0: float = 0.0, space: str = JOINT) -> 'Motion':
        return cls(None, t0, space, hold=position)

    @property
    def duration(self) -> float:
        return self.t_end - self.t0

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times t (s): three (N, 3) arrays."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x = np.broadcast_to(self.hold, (t.size, 3)).copy()
        xd, xdd = np.zeros((t.size, 3)), np.zeros((t.size, 3))
        if self.poly is not None:
            inside = t < self.t_end
            ti = np.maximum(t[inside], self.t0)
            x[inside], xd[inside], xdd[inside] = self.poly(ti), self._d1(ti), self._d2(ti)
        return x, xd, xdd


def interpolate(points: Waypoints, t0: float, start) -> Motion:
    """The motion through ``points`` starting at absolute time ``t0`` (s) from ``start`` =
    (x, xd, xdd) of the reference at t0; MotionRefused('start' | 'end_velocity') when it cannot."""
    x0, xd0, xdd0 = (np.asarray(s, dtype=float) for s in start)
    t, p, v, a = points.times, points.positions, points.velocities, points.accelerations
    if t[0] == 0.0:
        # a first point at time 0 is the start itself: it must be where the reference is
        gap = float(np.max(np.abs(p[0] - x0)))
        if gap > START_TOLERANCE:
            unit = 'rad' if points.space == JOINT else 'm'
            raise MotionRefused('start', f'the first point is at time 0 but {gap:.4g} {unit} from where the '
                                         'reference is: give it a time_from_start > 0')
        t, p = t[1:], p[1:]
        v, a = (None if v is None else v[1:]), (None if a is None else a[1:])
    if v is not None and np.max(np.abs(v[-1])) > 1e-9:
        raise MotionRefused('end_velocity', 'the last point must be at rest (velocity 0): it is held')
    if t.size == 0:
        return Motion.at_rest(x0, t0, points.space)
    knots = t0 + np.concatenate([[0.0], t])
    pos = np.vstack([x0, p])
    from scipy.interpolate import CubicHermiteSpline, CubicSpline     # only where motions come (0.4 s to import)
    if v is not None and a is not None:
        poly = _quintic(knots, pos, np.vstack([xd0, v]), np.vstack([xdd0, a]))
    elif v is not None:
        poly = CubicHermiteSpline(knots, pos, np.vstack([xd0, v]), axis=0)
    else:
        poly = CubicSpline(knots, pos, axis=0, bc_type=((1, xd0), (1, np.zeros(3))))
    return Motion(poly, t0, points.space)


class Timeline:
    """The reference as motions spliced in time: each one holds from its start until the next
    one's start (replace-from-start-time). Starts at rest at ``hold`` from time 0."""

    def __init__(self, robot: DeltaRobot, hold_q, space: str = JOINT):
        self.robot = robot
        hold = np.asarray(hold_q, dtype=float)
        self.motions: list[Motion] = [Motion.at_rest(hold if space == JOINT else fkine(robot, hold), 0.0, space)]

    def state(self, t: float, space: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of the reference at time t (s) in ``space``."""
        ref = self.sample(np.array([t]))
        if space == JOINT:
            return ref.q[0], ref.qd[0], ref.qdd[0]
        return ref.p[0], ref.pd[0], ref.pdd[0]

    def splice(self, motion: Motion) -> None:
        """``motion`` from its start on; what was planned after it is dropped."""
        self.motions = [m for m in self.motions if m.t0 < motion.t0] + [motion]

    def forget_before(self, t: float) -> None:
        """Drop the motions that are over by time ``t`` (s): the one under way at ``t`` and the later
        ones stay, so that a node taking motions for days keeps a few."""
        under_way = max(int(np.searchsorted([m.t0 for m in self.motions], t, side='right')) - 1, 0)
        del self.motions[:under_way]

    @property
    def end(self) -> float:
        return self.motions[-1].t_end

    def sample(self, t) -> Reference:
        """The reference (joint and task space) at times t (s, increasing)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = {k: np.zeros((t.size, 3)) for k in ('q', 'qd', 'qdd', 'p', 'pd', 'pdd')}
        starts = np.array([m.t0 for m in self.motions])
        which = np.maximum(np.searchsorted(starts, t, side='right') - 1, 0)
        for i in np.unique(which):
            sel = which == i
            ref = to_reference(self.robot, self.motions[i], t[sel])
            for k in out:
                out[k][sel] = getattr(ref, k)
        return Reference('external', t, out['p'], out['pd'], out['pdd'], out['q'], out['qd'], out['qdd'])


def to_reference(robot: DeltaRobot, motion: Motion, t) -> Reference:
    """``motion`` at times t in both spaces; the kinematics' WorkspaceError where a task-space
    motion leaves the workspace."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    x, xd, xdd = motion.evaluate(t)
    if motion.space == JOINT:
        return joint_reference(robot, 'external', t, x, xd, xdd)
    p, pd, pdd = x, xd, xdd
    q = ikine(robot, p)
    J = jacob(robot, q, p)
    qd = np.linalg.solve(J, pd[:, :, None])[:, :, 0]
    qdd = np.linalg.solve(J, (pdd - np.einsum('nij,nj->ni', jacob_dot(robot, q, qd, p), qd))[:, :, None])[:, :, 0]
    return Reference('external', t, p, pd, pdd, q, qd, qdd)


def joint_reference(robot: DeltaRobot, name: str, t, q, qd, qdd) -> Reference:
    """A joint-space motion sampled at t with its task-space side: p = fkine(q), p_dot = J q_dot,
    p_ddot = J q_ddot + J_dot q_dot."""
    p = fkine(robot, q)
    J = jacob(robot, q, p)
    pd = np.einsum('nij,nj->ni', J, qd)
    pdd = np.einsum('nij,nj->ni', J, qdd) + np.einsum('nij,nj->ni', jacob_dot(robot, q, qd, p), qd)
    return Reference(name, np.atleast_1d(np.asarray(t, dtype=float)), p, pd, pdd, q, qd, qdd)


@dataclasses.dataclass(frozen=True)
class Limits:
    """What a motion may ask of the actuators (robot file, ``actuators``); SI units."""
    joint_lower: float
    joint_upper: float
    velocity: float
    acceleration: float
    effort: float

    @classmethod
    def of(cls, robot: DeltaRobot, effort_fraction: float = 1.0) -> 'Limits':
        return cls(robot.joint_lower, robot.joint_upper, robot.velocity_limit, robot.acceleration_limit,
                   robot.effort_limit * effort_fraction)


def check_points(robot: DeltaRobot, points: Waypoints) -> None:
    """The checks that need no interpolation (well under a control period): the waypoints'
    workspace and joint limits (for task-space points ``ikine`` refuses both). MotionRefused
    naming the point."""
    if points.space == TASK:
        for i, p in enumerate(points.positions):
            try:
                ikine(robot, p)
            except SingularityError as exc:
                raise MotionRefused('singularity', f'point {i} at {_mm(p)}: {exc}') from None
            except WorkspaceError as exc:
                raise MotionRefused('workspace', f'point {i} at {_mm(p)}: {exc}') from None
    else:
        check_joint_limits(robot, points.positions, 'point')


def _mm(p) -> str:
    return '(' + ', '.join(f'{v * 1e3:.1f}' for v in p) + ') mm'


def check_joint_limits(robot: DeltaRobot, q: np.ndarray, where: str, t=None) -> None:
    """MotionRefused('joint_limit') naming the first sample of q (N, 3) outside the joint limits."""
    bad = (q < robot.joint_lower) | (q > robot.joint_upper)
    if bad.any():
        n, j = map(int, np.argwhere(bad)[0])
        at = f'{where} {n}' if t is None else f'{where} at t = {t[n]:.3f} s'
        raise MotionRefused('joint_limit', f'{at}: {robot.joint_names[j]} = {q[n, j]:.4f} rad is outside '
                                           f'[{robot.joint_lower}, {robot.joint_upper}] rad')


def check(robot: DeltaRobot, dynamics: DeltaDynamics, motion: Motion, period: float,
          limits: Limits | None = None, payload: float = 0.0) -> tuple[Reference, np.ndarray]:
    """Sample ``motion`` on the control grid and refuse it (MotionRefused) where it leaves the
    workspace, passes near a singularity, or asks more than ``limits`` of a joint (position,
    velocity, acceleration, or the effort of the inverse dynamics ``dynamics.rne``); the sampled
    reference and that effort (N m, (N, 3)) when it is feasible."""
    limits = limits or Limits.of(robot)
    if motion.duration > MAX_DURATION_S:      # e.g. a planned path through many points
        raise MotionRefused('times', f'the motion lasts {motion.duration:g} s: at most {MAX_DURATION_S:g} s '
                                     'in one message (send a longer one in parts)')
    n = max(int(np.ceil(motion.duration / period)), 0)
    t = motion.t0 + np.arange(n + 1) * period
    try:
        ref = to_reference(robot, motion, t)
    except SingularityError as exc:
        raise MotionRefused('singularity', f'the path between the points: {exc}') from None
    except WorkspaceError as exc:
        raise MotionRefused('workspace', f'the path between the points leaves the workspace: {exc}') from None
    check_joint_limits(robot, ref.q, 'the motion', t)
    effort = dynamics.rne(ref.q, ref.qd, ref.qdd, payload)
    for kind, values, limit, unit in (('velocity_limit', ref.qd, limits.velocity, 'rad/s'),
                                      ('acceleration_limit', ref.qdd, limits.acceleration, 'rad/s^2'),
                                      ('effort_limit', effort, limits.effort, 'N m')):
        over = np.abs(values) > limit * (1 + 1e-9)
        if over.any():
            k, j = map(int, np.argwhere(over)[0])
            peak = float(np.max(np.abs(values)))
            raise MotionRefused(kind, f'the motion needs {peak:.4g} {unit} on {robot.joint_names[j]} (first at '
                                      f't = {t[k] - motion.t0:.3f} s into it); the limit is {limit:.4g} {unit}')
    return ref, effort


__all__ = ['JOINT', 'TASK', 'REFUSALS', 'MotionRefused', 'Waypoints', 'waypoints', 'Motion', 'interpolate',
           'Timeline', 'to_reference', 'joint_reference', 'Limits', 'check', 'check_points', 'check_joint_limits']
