r"""Time-optimal timing of a path under the actuators' limits, and the pick-and-place cycle (no ROS).

A geometric path :math:`q(s)` is timed by TOPP-RA (the ``toppra`` package: reachability analysis
on a grid of the path, Pham & Pham 2018) under three constraints at every grid point: the joint
velocity limit :math:`|q'(s)\dot s| \le \dot q_{max}`, the acceleration limit
:math:`|q'\ddot s + q''\dot s^2| \le \ddot q_{max}` and the effort limit through the project's own
model. With :math:`\tau = M(q)\ddot q + C(q,\dot q)\dot q + G(q)` and
:math:`\dot q = q'\dot s`, :math:`\ddot q = q'\ddot s + q''\dot s^2`, the torque is linear in
:math:`u = \ddot s` and :math:`x = \dot s^2`:

.. math::  \tau(s) = \underbrace{M q'}_{a(s)}\,u + \underbrace{(M q'' + C(q, q')\,q')}_{b(s)}\,x
           + \underbrace{G(q)}_{c(s)}

(:math:`C(q, \dot q)\dot q` is quadratic in :math:`\dot q`), and all three come from one batch of
``DeltaDynamics.rne`` calls: :math:`c = \mathrm{rne}(q, 0, 0)`,
:math:`a = \mathrm{rne}(q, 0, q') - c`, :math:`b = \mathrm{rne}(q, q', q'') - c`. Friction breaks
that form (Coulomb is not a function of :math:`x`); the reference robot has none, and a plan is
checked afterwards with the full ``rne`` along the sampled motion anyway
(delta_control.motion.check). ``effort_fraction`` keeps a margin for the feedback (0.8: plan
with 80 % of the effort limit).

Why TOPP-RA and not Ruckig: the effort limit of a Delta robot depends on the pose and the
motion (the arm inertia seen by a motor changes with the pose, gravity with the height), so
it must be a constraint along the path with the dynamic model; Ruckig bounds velocity,
acceleration and jerk per joint and times point-to-point motions, not a given path, and knows
nothing of torque. Jerk is not limited here: the const-acceleration parametrization has
piecewise-constant path acceleration.

The pick-and-place cycle is the industry's standard 25/305/25 mm cycle (ABB IRB 360: up 25 mm,
across 305 mm, down 25 mm and back, on a 1130 mm working diameter), scaled by this robot's
working diameter at the home height over 1130 mm (:func:`standard_cycle`), with the two
corners blended by curvature-continuous quintic Bézier arcs (:func:`blended_path`). The way back is the way there
reversed in time: without friction, :math:`\tau(t)` of a motion and of its time reversal are
equal (:math:`\ddot q` is unchanged, :math:`C(q,\dot q)\dot q` is quadratic in :math:`\dot q`),
so the reversal is time-optimal too.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from delta_description.dynamics import DeltaDynamics
from delta_description.kinematics import SingularityError, WorkspaceError, ikine
from delta_description.robot import DeltaRobot
from delta_description.trajectories import Reference

from .leg_shapes import PATHS, LegShape
from .motion import JOINT, Limits, Motion, MotionRefused, joint_reference

STANDARD_ACROSS, STANDARD_LIFT, STANDARD_DIAMETER = 0.305, 0.025, 1.130   # m, ABB IRB 360-1/1130
# plan with this fraction of the effort limit, the rest for the feedback: with 0.9 FOSMC's
# switching term saturates the motors on the standard cycle at full speed (scripts/pick_place_study.py)
EFFORT_FRACTION = 0.8
PATH_STEP = 5e-4            # m between the task-space samples of a path
GRID_POINTS = 400           # TOPP-RA's grid along one path
# the smooth legs searched: this grid of (ratio, inner), then REFINE rounds of its best point's
# 8 neighbours at half the spacing (the durations vary by a few percent over the family). The
# ratio stays >= its first value: below it the fastest curves barely leave vertically (they would
# go to 0.02 for a 0.3 % shorter leg) and TOPP-RA failed on some of them
SHAPE_RATIOS, SHAPE_INNERS, SHAPE_REFINE = (0.05, 0.2, 1.0), (0.25, 0.5), 2


def blended_path(corners, blend: float, step: float = PATH_STEP) -> tuple[np.ndarray, np.ndarray]:
    """A polyline through ``corners`` (n, 3) whose inner corners are replaced by quintic Bézier
    arcs (curvature continuous) starting ``blend`` m before and ending ``blend`` m after the corner (at most half of
    either segment); sampled about every ``step`` m: (s (M,), p (M, 3)), s the sample's
    cumulative chord length."""
    c = np.asarray(corners, dtype=float)
    if c.ndim != 2 or c.shape[1] != 3 or len(c) < 2:
        raise ValueError('a path needs at least 2 points of 3 coordinates')
    if not np.all(np.isfinite(c)):
        raise ValueError('path points must be finite')
    seg = np.diff(c, axis=0)
    length = np.linalg.norm(seg, axis=1)
    if np.any(length <= 0):
        raise ValueError('two consecutive path points coincide')
    pieces = []
    start = c[0]
    for i in range(1, len(c) - 1):
        r = min(blend, length[i - 1] / 2, length[i] / 2)
        a = c[i] - seg[i - 1] / length[i - 1] * r
        b = c[i] + seg[i] / length[i] * r
        pieces.append(_line(start, a, step))
        if r > 0:
            # a quintic Bezier with three control points on each line: zero curvature where it
            # meets them, so that the path's curvature (and the torque) has no jump there
            u1, u2 = seg[i - 1] / length[i - 1], seg[i] / length[i]
            control = [c[i] - u1 * r, c[i] - u1 * r * 2 / 3, c[i] - u1 * r / 3,
                       c[i] + u2 * r / 3, c[i] + u2 * r * 2 / 3, c[i] + u2 * r]
            w = np.linspace(0, 1, max(int(np.ceil(2 * r / step)) * 2, 4))[:, None]
            pieces.append(sum(math.comb(5, k) * w ** k * (1 - w) ** (5 - k) * control[k] for k in range(6)))
        start = b
    pieces += [_line(start, c[-1], step), c[-1:]]
    p = np.vstack(pieces)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-12])
    p = p[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return s, p


def _line(a, b, step):
    n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
    return a + np.linspace(0, 1, n + 1)[:-1, None] * (b - a)


def model_torque_constraint(dynamics: DeltaDynamics, tau_max: float, payload: float = 0.0):
    """TOPP-RA's canonical linear constraint :math:`|a u + b x + c| \\le \\tau_{max}` with a, b, c
    from ``dynamics.rne`` (module docstring), vectorized over the grid. (A class made here: toppra
    is imported only when something is timed.)"""
    from toppra.constraint import DiscretizationType, LinearConstraint
    from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

    class ModelTorqueConstraint(LinearConstraint):
        def __init__(self):
            super().__init__()
            # interpolation: each interval's constant path acceleration is held to the limit at
            # both of its ends, not only at its start (collocation overshoots in between)
            self.set_discretization_type(DiscretizationType.Interpolation)
            self.identical = True
            self.dof = 3

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            a, b, c = path_torque_terms(dynamics, path, gridpoints, payload)
            F = np.vstack([np.eye(3), -np.eye(3)])
            g = np.full(6, tau_max)
            return canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, gridpoints, identical=True)

    return ModelTorqueConstraint()


def path_torque_terms(dynamics: DeltaDynamics, path, s, payload: float = 0.0):
    """(a, b, c), each (len(s), 3): the torque along ``path`` is a u + b x + c."""
    q, q1, q2 = path(s), path(s, 1), path(s, 2)
    zero = np.zeros_like(q)
    c = dynamics.rne(q, zero, zero, payload)
    a = dynamics.rne(q, zero, q1, payload) - c
    b = dynamics.rne(q, q1, q2, payload) - c
    return a, b, c


@dataclasses.dataclass
class TimedPath:
    """A path timed by TOPP-RA: ``trajectory(t, order)`` is q, q_dot or q_ddot at times t
    (0..duration); ``s``, ``sd``, ``sdd`` the solution on the grid; ``predicted_torque`` the
    planner's own a u + b x + c there (N m, (len(s), 3))."""
    duration: float
    trajectory: object
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    t_grid: np.ndarray
    predicted_torque: np.ndarray

    def sample(self, t, speed: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q_dot, q_ddot at times t (s) of the motion slowed to ``speed`` of the optimum
        (t' = speed t: velocities scale by speed, accelerations by speed^2); held at the end."""
        tau = np.clip(np.asarray(t, dtype=float) * speed, 0.0, self.duration)
        q, qd, qdd = (np.asarray(self.trajectory(tau, k)).reshape(-1, 3) for k in (0, 1, 2))
        end = tau >= self.duration
        qd, qdd = qd * speed, qdd * speed ** 2
        qd[end], qdd[end] = 0.0, 0.0
        return q, qd, qdd


def time_optimal(dynamics: DeltaDynamics, s, q, limits: Limits, payload: float = 0.0,
                 grid_points: int = GRID_POINTS) -> TimedPath:
    """The fastest motion along the joint path q(s) (samples (M, 3) at s (M,)), from rest to rest,
    within ``limits``; MotionRefused('effort_limit') when no timing can hold it (e.g. gravity
    alone needs more than the effort limit somewhere on the path)."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    toppra.setup_logging('CRITICAL')
    path = toppra.SplineInterpolator(np.asarray(s, dtype=float), np.asarray(q, dtype=float))
    constraints = [model_torque_constraint(dynamics, limits.effort, payload)]
    if math.isfinite(limits.velocity):
        constraints.append(constraint.JointVelocityConstraint(np.full((3, 2), [-limits.velocity, limits.velocity])))
    if math.isfinite(limits.acceleration):
        constraints.append(constraint.JointAccelerationConstraint(
            np.full((3, 2), [-limits.acceleration, limits.acceleration]),
            discretization_scheme=constraint.DiscretizationType.Interpolation))
    grid = np.linspace(s[0], s[-1], grid_points + 1)
    solver = algo.TOPPRA(constraints, path, gridpoints=grid, parametrizer='ParametrizeConstAccel')
    trajectory = solver.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise MotionRefused('effort_limit', 'no timing of this path stays within the effort limit '
                                            f'{limits.effort:.4g} N m (gravity alone may need more)')
    data = solver.problem_data
    sd = np.asarray(data.sd_vec)
    x = sd ** 2
    u = np.diff(x) / (2 * np.diff(grid))         # the constant path acceleration of each interval
    sdd = np.concatenate([u, [u[-1]]])
    dt = 2 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-300)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    a, b, c = path_torque_terms(dynamics, path, grid, payload)
    predicted = a * sdd[:, None] + b * x[:, None] + c
    return TimedPath(float(trajectory.duration), trajectory, grid, sd, sdd, t_grid, predicted)


def workspace_radius(robot: DeltaRobot, z: float, ring: int = 72, tol: float = 1e-4) -> float:
    """The largest r (m) such that the circle of radius r around the z axis at height z is
    reachable within the joint limits (bisection; the kinematics' own workspace test)."""
    def reachable(r):
        a = np.linspace(0, 2 * np.pi, ring, endpoint=False)
        p = np.stack([r * np.cos(a), r * np.sin(a), np.full(ring, z)], axis=1)
        try:
            q = ikine(robot, p)
        except WorkspaceError:
            return False
        return bool(np.all((q >= robot.joint_lower) & (q <= robot.joint_upper)))
    if not reachable(0.0):
        raise ValueError(f'z = {z} m is outside the workspace')
    lo, hi = 0.0, robot.upper_arm_length + robot.lower_arm_length + robot.c
    while hi - lo > tol:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if reachable(mid) else (lo, mid)
    return lo


@dataclasses.dataclass(frozen=True)
class PickPlace:
    """A pick-and-place cycle: pick and place points (m, ``delta_base``), lift height (m), corner
    blend (m), dwell at each end (s)."""
    pick: tuple[float, float, float]
    place: tuple[float, float, float]
    lift: float
    blend: float
    dwell: float = 0.0

    def corners(self) -> np.ndarray:
        up = np.array([0.0, 0.0, self.lift])
        a, b = np.asarray(self.pick, dtype=float), np.asarray(self.place, dtype=float)
        return np.array([a, a + up, b + up, b])


def standard_cycle(robot: DeltaRobot) -> PickPlace:
    """The 25/305/25 mm cycle scaled to ``robot``: lengths times its working diameter at the home
    height over the IRB 360's 1130 mm, centred on home along x; corners blended by half the lift."""
    home = np.asarray(robot.home_position, dtype=float)
    scale = 2 * workspace_radius(robot, float(home[2])) / STANDARD_DIAMETER
    half = np.array([STANDARD_ACROSS * scale / 2, 0.0, 0.0])
    lift = STANDARD_LIFT * scale
    return PickPlace(tuple(home - half), tuple(home + half), lift, lift / 2)


@dataclasses.dataclass
class CyclePlan:
    """The timed leg pick -> place (its reversal is the way back) and the cycle built from it;
    ``shape`` the smooth leg's (None: the blended leg)."""
    cycle: PickPlace
    leg: TimedPath
    shape: LegShape | None = None

    @property
    def path(self) -> str:
        return 'blended' if self.shape is None else 'smooth'

    @property
    def leg_time(self) -> float:
        return self.leg.duration

    def cycle_time(self, speed: float = 1.0) -> float:
        """Time of one cycle (there, dwell, back, dwell) at ``speed`` of the optimum, s."""
        return 2 * (self.leg.duration / speed + self.cycle.dwell)

    def arrivals(self, cycles: int, speed: float = 1.0) -> list[tuple[float, str]]:
        """(time, 'place' | 'pick') at which the reference arrives at each end, s."""
        out = []
        leg, dwell = self.leg.duration / speed, self.cycle.dwell
        for n in range(cycles):
            t = n * self.cycle_time(speed)
            out += [(t + leg, 'place'), (t + 2 * leg + dwell, 'pick')]
        return out

    def sample(self, t, speed: float = 1.0, cycles: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint q, q_dot, q_ddot at times t (s) of the cycle repeated (pick at t = 0), ``cycles``
        times (None: for ever), then held at the pick point."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        leg, dwell, period = self.leg.duration / speed, self.cycle.dwell, self.cycle_time(speed)
        phase = np.mod(t, period)
        if cycles is not None:
            phase = np.where(t >= cycles * period, period, phase)     # done: at rest at the pick point
        forward = phase < leg
        back = (phase > leg + dwell) & (phase < 2 * leg + dwell)
        # at rest at the pick point, except on the way there and back (the way back is the leg
        # reversed in time: the position of leg - b, the velocity negated, the same acceleration)
        tau = np.where(forward, phase, np.where(back, leg - (phase - leg - dwell), 0.0))
        q, qd, qdd = self.leg.sample(tau, speed)
        at_place = ~forward & ~back & (phase <= leg + dwell)
        q[at_place] = self.leg.sample(np.array([leg]), speed)[0][0]
        rest = ~forward & ~back
        qd[rest], qdd[rest] = 0.0, 0.0
        qd[back] = -qd[back]
        return q, qd, qdd

    def reference(self, robot: DeltaRobot, t, speed: float = 1.0, cycles: int | None = None) -> Reference:
        """:meth:`sample` in joint and task space."""
        return joint_reference(robot, 'pick_place', t, *self.sample(t, speed, cycles))


class TimedPathMotion(Motion):
    """A path timed by :func:`time_optimal`, as a motion starting at ``t0`` (s) in joint space."""

    def __init__(self, timed: TimedPath, t0: float):
        q_end = timed.sample(np.array([timed.duration]))[0][0]
        super().__init__(None, t0, JOINT, hold=q_end)
        self.timed, self.t_end = timed, float(t0) + timed.duration

    def evaluate(self, t):
        return self.timed.sample(np.atleast_1d(np.asarray(t, dtype=float)) - self.t0)


def time_path_through(robot: DeltaRobot, dynamics: DeltaDynamics, points, blend: float,
                      effort_fraction: float = EFFORT_FRACTION, payload: float = 0.0) -> TimedPath:
    """The fastest motion from rest to rest along the straight lines through task-space
    ``points`` (n, 3), corners blended by ``blend`` m; MotionRefused where it cannot be."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    # a point where the path already is adds nothing (a client repeating the start, say)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > PATH_STEP * 1e-3])
    points = points[keep]
    if len(points) < 2:
        raise MotionRefused('empty', 'the path goes nowhere: every point is where the platform already is '
                                     '(a path needs at least 2 points)')
    try:
        s, p = blended_path(points, blend)
    except ValueError as exc:
        raise MotionRefused('empty', f'the path between the points: {exc}') from None
    try:
        q = ikine(robot, p)
    except WorkspaceError as exc:
        kind = 'singularity' if isinstance(exc, SingularityError) else 'workspace'
        raise MotionRefused(kind, f'the path between the points: {exc}') from None
    return time_optimal(dynamics, s, q, Limits.of(robot, effort_fraction), payload)


def time_leg_shape(robot: DeltaRobot, dynamics: DeltaDynamics, shape: LegShape, limits: Limits,
                   payload: float = 0.0) -> TimedPath:
    """The fastest timing of a smooth leg; MotionRefused where the curve leaves the workspace or
    passes a joint limit."""
    s, p = shape.sample(PATH_STEP)
    where = f'the smooth leg (ratio {shape.ratio:g}, inner {shape.inner:g})'
    try:
        q = ikine(robot, p)
    except WorkspaceError as exc:
        kind = 'singularity' if isinstance(exc, SingularityError) else 'workspace'
        raise MotionRefused(kind, f'{where}: {exc}') from None
    if np.any(q < robot.joint_lower) or np.any(q > robot.joint_upper):
        raise MotionRefused('joint_limit', f'{where} passes a joint limit')
    return time_optimal(dynamics, s, q, limits, payload)


def fastest_shape(robot: DeltaRobot, dynamics: DeltaDynamics, cycle: PickPlace,
                  effort_fraction: float = EFFORT_FRACTION, payload: float = 0.0):
    """(shape, its timing, every candidate timed as (ratio, inner, duration s)): the fastest smooth
    leg of ``cycle`` the search finds (module constants SHAPE_*); MotionRefused when none can be
    timed."""
    limits = Limits.of(robot, effort_fraction)
    timed: dict[tuple[float, float], TimedPath | None] = {}

    def duration(ratio, inner):
        key = (round(max(float(ratio), SHAPE_RATIOS[0]), 6), round(float(np.clip(inner, 0.0, 0.5)), 6))
        if key not in timed:
            try:
                timed[key] = time_leg_shape(robot, dynamics, LegShape(cycle.pick, cycle.place, cycle.lift, *key),
                                            limits, payload)
            except MotionRefused:
                timed[key] = None
        return math.inf if timed[key] is None else timed[key].duration, key

    best = min(duration(r, w) for r in SHAPE_RATIOS for w in SHAPE_INNERS)
    # the ratio on a log scale (a factor of 2 around the best, then of 2**0.5), inner on a line
    factor, dw = 2.0, 0.125
    for _ in range(SHAPE_REFINE):
        r0, w0 = best[1]
        best = min([best] + [duration(r0 * factor ** i, w0 + j * dw) for i in (-1, 0, 1) for j in (-1, 0, 1)])
        factor, dw = factor ** 0.5, dw / 2
    if not math.isfinite(best[0]):
        raise MotionRefused('effort_limit', 'no smooth leg of this cycle can be timed within the limits')
    candidates = sorted((k[0], k[1], v.duration) for k, v in timed.items() if v is not None)
    return LegShape(cycle.pick, cycle.place, cycle.lift, *best[1]), timed[best[1]], candidates


def plan_cycle(robot: DeltaRobot, dynamics: DeltaDynamics, cycle: PickPlace,
               effort_fraction: float = EFFORT_FRACTION, payload: float = 0.0, path: str = 'blended') -> CyclePlan:
    """The time-optimal pick -> place leg of ``cycle`` along ``path`` (PATHS: ``fastest`` keeps the
    blended leg when no smooth leg beats it); MotionRefused where the path leaves the workspace or
    no timing holds it."""
    if path not in PATHS:
        raise ValueError(f'path {path!r} is not one of {", ".join(PATHS)}')
    blended = None
    if path != 'smooth':
        blended = CyclePlan(cycle, time_path_through(robot, dynamics, cycle.corners(), cycle.blend,
                                                     effort_fraction, payload))
        if path == 'blended':
            return blended
    try:
        shape, leg, _ = fastest_shape(robot, dynamics, cycle, effort_fraction, payload)
    except MotionRefused:
        if blended is None:
            raise
        return blended
    if blended is not None and blended.leg_time <= leg.duration:
        return blended
    return CyclePlan(cycle, leg, shape)


def cycle_from_options(robot: DeltaRobot, pick=(), place=(), lift: float = 0.0, blend: float = 0.0,
                       dwell: float = 0.0) -> PickPlace:
    """A cycle from the node's and bringup's options; what is empty or 0 comes from
    :func:`standard_cycle` (blend 0: half the lift)."""
    standard = standard_cycle(robot) if not (len(pick) and len(place) and lift > 0) else None
    pick = tuple(float(v) for v in pick) if len(pick) else standard.pick
    place = tuple(float(v) for v in place) if len(place) else standard.place
    for name, point in (('pick', pick), ('place', place)):
        if len(point) != 3 or not all(math.isfinite(v) for v in point):
            raise ValueError(f'{name} must be 3 finite coordinates (m), got {point!r}')
    lift = lift if lift > 0 else standard.lift
    return PickPlace(pick, place, lift, blend if blend > 0 else lift / 2, dwell)


def plan_from_parameters(robot: DeltaRobot, values: dict) -> CyclePlan:
    """The cycle plan of delta_trajectory's ``pick_place.*`` and ``motion.effort_fraction``
    parameters (bringup plans with the same function to know the run's length); ValueError."""
    from delta_node_common.parameters import parse_point
    cycle = cycle_from_options(robot, parse_point(values['pick_place.pick'], 'pick_place.pick'),
                               parse_point(values['pick_place.place'], 'pick_place.place'),
                               values['pick_place.lift'], values['pick_place.blend'], values['pick_place.dwell'])
    return plan_cycle(robot, DeltaDynamics(robot), cycle, values['motion.effort_fraction'],
                      path=values['pick_place.path'])


SETTLE_TOLERANCE = 1e-4     # m: "at the place point" (the study's 0.1 mm)


def cycle_metrics(plan: CyclePlan, t, p, p_ref, tau, speed: float = 1.0, cycles: int = 1,
                  full_effort_bound_s: float | None = None) -> dict:
    """What a pick-and-place run achieved, from the platform's true position ``p`` (m), the
    reference ``p_ref`` and the applied torque ``tau`` (N m) at times ``t`` (s, the control grid):

    * ``pick_errors_mm``, ``place_errors_mm``: distance to the point at the instant the reference
      arrives there (dwell 0: the robot leaves it at once), per arrival;
    * ``closest_place_mm``: the closest the platform comes to the place point in each cycle, and
      ``settle_time_s``: how long after the reference's arrival it first is within
      SETTLE_TOLERANCE of it (NaN: never, in that cycle);
    * ``path``: the leg's shape, ``blended`` or ``smooth`` (:attr:`CyclePlan.path`);
    * ``cycle_time_s``: the mean interval between the platform's closest approaches to the place
      point (the planned cycle when there is one cycle); ``cycles_per_minute``;
      ``cycle_time_bound_s``: the planner's time-optimal cycle of the same path under the same
      limits (``full_effort_bound_s``, if given: with the whole effort limit);
    * ``peak_torque_nm``, ``max_position_error_mm`` (to the reference, whole run)."""
    t, p, p_ref, tau = (np.asarray(a, dtype=float) for a in (t, p, p_ref, tau))
    period = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    points = {'pick': np.asarray(plan.cycle.pick), 'place': np.asarray(plan.cycle.place)}
    errors = {'pick': [], 'place': []}
    closest, closest_t, settle = [], [], []
    cycle, leg = plan.cycle_time(speed), plan.leg_time / speed
    for t_a, which in plan.arrivals(cycles, speed):
        k = int(round((t_a - t[0]) / period))
        if k >= len(t):
            continue
        d = np.linalg.norm(p - points[which], axis=1)
        errors[which].append(float(d[k] * 1e3))
        if which == 'place':
            window = (t >= t_a - leg / 2) & (t <= t_a + plan.cycle.dwell + leg / 2)
            i = np.flatnonzero(window)[np.argmin(d[window])]
            closest.append(float(d[i] * 1e3))
            closest_t.append(float(t[i]))
            inside = np.flatnonzero(window & (t >= t_a) & (d < SETTLE_TOLERANCE))
            settle.append(float(t[inside[0]] - t_a) if inside.size else float('nan'))
    measured = float(np.mean(np.diff(closest_t))) if len(closest_t) > 1 else cycle
    return {'path': plan.path, 'cycle_time_s': measured, 'cycles_per_minute': 60.0 / measured,
            'cycle_time_bound_s': plan.cycle_time(1.0), 'planned_cycle_time_s': cycle,
            **({'full_effort_bound_s': full_effort_bound_s} if full_effort_bound_s else {}),
            'peak_torque_nm': float(np.max(np.abs(tau))),
            'max_position_error_mm': float(np.max(np.linalg.norm(p - p_ref, axis=1)) * 1e3),
            'pick_errors_mm': errors['pick'], 'place_errors_mm': errors['place'],
            'max_place_error_mm': max(errors['place'], default=float('nan')),
            'closest_place_mm': closest, 'settle_time_s': settle}


def format_cycle_metrics(m: dict) -> str:
    """The cycle metrics as the lines bringup prints under the tracking table."""
    return '\n'.join([
        f'  pick and place ({m["path"]} leg): cycle {m["cycle_time_s"]:.4f} s ({m["cycles_per_minute"]:.1f} cycles/min); '
        f'time-optimal bound {m["cycle_time_bound_s"]:.4f} s (planner), planned {m["planned_cycle_time_s"]:.4f} s'
        + (f'; with the whole effort limit {m["full_effort_bound_s"]:.4f} s' if 'full_effort_bound_s' in m else ''),
        f'  peak torque {m["peak_torque_nm"]:.2f} N m; max position error {m["max_position_error_mm"]:.3f} mm',
        '  error on arrival at place (mm): ' + ', '.join(f'{e:.3f}' for e in m['place_errors_mm']),
        '  error on arrival at pick (mm): ' + ', '.join(f'{e:.3f}' for e in m['pick_errors_mm'])])


__all__ = ['plan_from_parameters', 'plan_cycle', 'fastest_shape', 'time_leg_shape', 'cycle_metrics', 'format_cycle_metrics', 'SETTLE_TOLERANCE', 'blended_path', 'time_optimal', 'TimedPath', 'path_torque_terms', 'workspace_radius', 'PickPlace',
           'standard_cycle', 'CyclePlan', 'cycle_from_options', 'TimedPathMotion',
           'time_path_through', 'EFFORT_FRACTION', 'STANDARD_ACROSS', 'STANDARD_LIFT',
           'STANDARD_DIAMETER']
