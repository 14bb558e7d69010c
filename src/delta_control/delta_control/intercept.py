r"""Picking off a moving belt: the intercept of an object and the loaded leg to the place point
(no ROS).

An object on the belt is at rest in a frame that moves with the belt. The approach is a smooth
leg (:class:`delta_control.leg_shapes.LegShape`: it reaches its end vertically) planned in a frame
that *accelerates* from rest to the belt velocity :math:`v` over the leg's duration :math:`D`,

.. math::  p(\tau) = p_{rel}(s(\tau)) + f(\tau), \qquad f(\tau) = v D\, g(\tau / D), \qquad
           g(u) = \tfrac52 u^4 - 3 u^5 + u^6

(:math:`g'` is the quintic smoothstep: :math:`g'(0) = 0`, :math:`g'(1) = 1`, :math:`g''` zero at
both ends, :math:`g(1) = 1/2`). The relative leg :math:`p_{rel}` runs from rest to rest, so the
platform leaves from rest and arrives at the object's pick point with the belt's velocity and no
acceleration of the frame, coming down onto it vertically in the belt's frame. The object is at
:math:`o(t_0) + v\tau` and the frame has moved :math:`v D / 2`, so the relative leg ends at
:math:`o(t_0) + v D / 2`, which depends on the duration: a fixed-point iteration (the duration
changes little with the end point): the leg is aimed at the end for a duration a little longer
than its last timing and slowed to last exactly that long, so it ends exactly there (at most
``FIT_MARGIN`` slower than the optimum of its shape). Then the platform tracks the
object for the gripper's closing time, and the loaded leg leaves in a frame that *decelerates*
from :math:`v` to rest, :math:`f = v D\,h(\tau/D)`, :math:`h(u) = u - g(u)`, and arrives at the place
point at rest (its relative leg ends at the place point less :math:`v D / 2`).

The relative leg is timed by the project's TOPP-RA under the torque limits with the object's mass
on the loaded leg (:func:`delta_control.timing.time_leg_shape`); the frame's motion adds a little
to the joint velocities and torques TOPP-RA did not see, so the whole motion is then checked on the
control grid against the same limits with the full inverse dynamics
(:func:`delta_control.motion.check`) and, where it asks too much, slowed uniformly until it does not.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from delta_description.dynamics import DeltaDynamics
from delta_description.robot import DeltaRobot

from .leg_shapes import LegShape
from .motion import TASK, Limits, Motion, MotionRefused, check
from .timing import EFFORT_FRACTION, PATH_STEP, TimedPath, time_leg_shape

ACCELERATE, DECELERATE = 'accelerate', 'decelerate'
MAX_ITERATIONS = 12
FIT_MARGIN = 0.02               # a leg aimed at a moving end is given this much more than its timing
SLOW_DOWN = 0.95                # each slowing of a leg that asks too much
MAX_SLOWINGS = 30
DEFAULT_SHAPE = (1.0, 0.5)      # (ratio, inner): results/pick_place.md's sweep, accurate and fast


def _g(u):
    """g, g', g'' of the accelerating frame at u in [0, 1]."""
    return 2.5 * u ** 4 - 3 * u ** 5 + u ** 6, 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5, 30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4


def frame_motion(mode: str, velocity, duration: float, tau):
    """The moving frame's displacement, velocity and acceleration (m, m/s, m/s²; (N, 3)) at times
    ``tau`` (s, 0..duration) into a leg: ``accelerate`` from rest to ``velocity``, ``decelerate``
    from it to rest."""
    u = np.clip(np.asarray(tau, dtype=float) / duration, 0.0, 1.0)[:, None]
    g, g1, g2 = _g(u)
    if mode == DECELERATE:
        g, g1, g2 = u - g, 1 - g1, -g2
    elif mode != ACCELERATE:
        raise ValueError(f'frame mode {mode!r}: {ACCELERATE} or {DECELERATE}')
    v = np.asarray(velocity, dtype=float)[None, :]
    return v * duration * g, v * g1, v * g2 / duration


class FrameLeg(Motion):
    """A relative leg (its shape, timed) in a moving frame, from ``t0`` (s), slowed to ``speed`` of
    its timing; task space. ``end``: the platform's position at the end (m)."""

    def __init__(self, shape: LegShape, timed: TimedPath, mode: str, velocity, t0: float, speed: float = 1.0):
        from scipy.interpolate import CubicSpline
        s, p = shape.sample(PATH_STEP)
        self.path = CubicSpline(s, p, axis=0)
        self.shape, self.timed, self.mode, self.speed = shape, timed, mode, float(speed)
        self.velocity = np.asarray(velocity, dtype=float)
        self.leg_duration = timed.duration / self.speed
        self.end = np.asarray(shape.place, dtype=float) + frame_motion(mode, self.velocity, self.leg_duration,
                                                                       [self.leg_duration])[0][0]
        super().__init__(None, t0, TASK, hold=self.end)
        self.t_end = float(t0) + self.leg_duration

    def _path_state(self, tau):
        """s, s_dot, s_ddot of the relative leg at times tau (s) into it (the constant path
        acceleration of each TOPP-RA interval, slowed to ``speed``)."""
        timed, k = self.timed, self.speed
        t = np.clip(np.asarray(tau, dtype=float) * k, 0.0, timed.duration)
        i = np.clip(np.searchsorted(timed.t_grid, t, side='right') - 1, 0, len(timed.t_grid) - 2)
        dt = t - timed.t_grid[i]
        u = timed.sdd[i]
        s = np.minimum(timed.s[i] + timed.sd[i] * dt + 0.5 * u * dt ** 2, timed.s[-1])
        sd = np.maximum(timed.sd[i] + u * dt, 0.0)
        return s, sd * k, u * k ** 2

    def evaluate(self, t):
        tau = np.clip(np.atleast_1d(np.asarray(t, dtype=float)) - self.t0, 0.0, self.leg_duration)
        s, sd, sdd = self._path_state(tau)
        p_s, p_ss = self.path(s, 1), self.path(s, 2)
        f, fd, fdd = frame_motion(self.mode, self.velocity, self.leg_duration, tau)
        p = self.path(s) + f
        pd = p_s * sd[:, None] + fd
        pdd = p_ss * (sd ** 2)[:, None] + p_s * sdd[:, None] + fdd
        done = np.atleast_1d(np.asarray(t, dtype=float)) - self.t0 >= self.leg_duration
        if self.mode == DECELERATE:
            pd[done], pdd[done] = 0.0, 0.0
        else:       # after an approach the platform moves on with the belt
            late = np.atleast_1d(np.asarray(t, dtype=float))[done] - self.t_end
            p[done] = self.end + late[:, None] * self.velocity
            pd[done], pdd[done] = self.velocity, 0.0
        return p, pd, pdd


def plan_frame_leg(robot: DeltaRobot, dynamics: DeltaDynamics, start, end_at, mode: str, velocity, t0: float,
                   lift: float, period: float, effort_fraction: float = EFFORT_FRACTION, payload: float = 0.0,
                   shape=DEFAULT_SHAPE) -> FrameLeg:
    """The fastest leg (module docstring) from ``start`` (m; at rest for ``accelerate``, moving with
    the belt for ``decelerate``) to where ``end_at(duration)`` says it must end (m): the object's
    predicted pick point ``duration`` after ``t0``, or the place point. MotionRefused where it leaves
    the workspace or no timing holds it within the limits."""
    velocity = np.asarray(velocity, dtype=float)
    limits = Limits.of(robot, effort_fraction)
    start = tuple(float(v) for v in start)
    still = not np.any(velocity)

    def fit(duration):
        """The leg that ends exactly where it must, taking at least ``duration`` s: its relative leg
        aimed at the end for a duration D, timed, then slowed to last D (slower stays within the
        limits: each torque moves between gravity's and the optimum's); D grows until the timing fits."""
        for _ in range(MAX_ITERATIONS):
            leg_shape = LegShape(start, tuple(np.asarray(end_at(duration), dtype=float) - 0.5 * velocity * duration),
                                 lift, *shape)
            timed = time_leg_shape(robot, dynamics, leg_shape, limits, payload)
            if still and duration <= timed.duration:
                return FrameLeg(leg_shape, timed, mode, velocity, t0)
            if timed.duration <= duration:
                return FrameLeg(leg_shape, timed, mode, velocity, t0, timed.duration / duration)
            duration = timed.duration * (1 + FIT_MARGIN)
        raise MotionRefused('times', f'the leg from {start} found no duration that reaches its moving end')
    leg = fit(0.0)
    for _ in range(MAX_SLOWINGS):
        try:
            check(robot, dynamics, leg, period, limits, payload)
            return leg
        except MotionRefused as exc:
            if exc.kind not in ('effort_limit', 'velocity_limit', 'acceleration_limit'):
                raise
        leg = fit(leg.leg_duration / SLOW_DOWN)
    raise MotionRefused('effort_limit', f'no speed of the leg from {start} holds the limits')


class Hold(Motion):
    """At rest at ``position`` from t0 to t_end (task space)."""

    def __init__(self, position, t0: float, t_end: float):
        super().__init__(None, t0, TASK, hold=np.asarray(position, dtype=float))
        self.position, self.t_end = np.asarray(position, dtype=float), float(t_end)

    def evaluate(self, t):
        n = np.atleast_1d(np.asarray(t, dtype=float)).shape[0]
        return np.tile(self.position, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))


class Track(Motion):
    """Moving with the belt at ``velocity`` from ``position`` at t0 until t_end (task space)."""

    def __init__(self, position, velocity, t0: float, t_end: float):
        self.position, self.velocity = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
        self.end = self.position + self.velocity * (float(t_end) - float(t0))
        super().__init__(None, t0, TASK, hold=self.end)
        self.t_end = float(t_end)

    def evaluate(self, t):
        tau = np.atleast_1d(np.asarray(t, dtype=float)) - self.t0
        n = tau.shape[0]
        return self.position + tau[:, None] * self.velocity, np.tile(self.velocity, (n, 1)), np.zeros((n, 3))


@dataclasses.dataclass
class Schedule:
    """The cell's motions one after another (each with ``t0`` and ``t_end``), sampled as one
    task-space motion."""
    segments: list = dataclasses.field(default_factory=list)
    space = TASK

    def append(self, motion) -> None:
        if self.segments and abs(motion.t0 - self.segments[-1].t_end) > 1e-9:
            raise ValueError(f'a segment starting at {motion.t0:.6f} s does not follow the one ending at '
                             f'{self.segments[-1].t_end:.6f} s')
        self.segments.append(motion)

    @property
    def t_end(self) -> float:
        return self.segments[-1].t_end if self.segments else 0.0

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ends = np.array([m.t_end for m in self.segments])
        which = np.minimum(np.searchsorted(ends, t, side='left'), len(self.segments) - 1)
        out = [np.empty((len(t), 3)) for _ in range(3)]
        for k in np.unique(which):
            sel = which == k
            for o, v in zip(out, self.segments[k].evaluate(t[sel])):
                o[sel] = v
        return tuple(out)


__all__ = ['ACCELERATE', 'DECELERATE', 'DEFAULT_SHAPE', 'FrameLeg', 'Hold', 'Track', 'Schedule', 'frame_motion',
           'plan_frame_leg']
