r"""Joint-space dynamics of the Delta robot: a lumped rigid-body model.

.. math::  M(\theta)\ddot\theta + C(\theta,\dot\theta)\dot\theta + G(\theta) + F(\dot\theta)
           = \tau + J^T f_{ext}

Assumptions (measured against the full pybullet plant in docs/model.md):

* each upper arm (with the motor's reflected inertia) rotates about its motor
  axis: inertia :math:`I_m + I_{com} + m_a l_c^2`;
* each lower arm (the rod pair, mass :math:`m_b`) is split into two point
  masses, a fraction ``elbow_fraction`` (default 1/2) at the elbow and the rest
  at the platform; the rods' own rotational inertia is neglected;
* the platform (plus payload and the lower-arm share) translates without
  rotating (the parallelograms keep its orientation): mass :math:`m_t`.

Then the kinetic energy is :math:`\tfrac12\dot\theta^T(I_a + m_t J^TJ)\dot\theta`
with :math:`I_a = (I_m + I_{com} + m_a l_c^2 + f m_b a^2)\,\mathbb 1`, and

* :math:`M = I_a + m_t J^T J` (symmetric positive definite),
* :math:`C = m_t J^T \dot J`, so that :math:`\dot M - 2C = m_t(\dot J^TJ - J^T\dot J)`
  is skew-symmetric (the property the paper's Lyapunov proof, Eq. 25-26, uses),
* :math:`G_i = -g_m\cos\theta_i + m_t g\,J_{zi}` with the gravity moment
  :math:`g_m = (m_a l_c + f m_b a)\,g` (theta > 0 lowers the arm, so gravity
  pulls theta up and the holding torque is negative),
* :math:`F_i = f_v\dot\theta_i + f_c\,\mathrm{sign}(\dot\theta_i)`.

The paper's Eq. 13-14 compute the same torques through Lagrange multipliers
of the six-coordinate system (p, theta); :func:`lagrange_multipliers` and
:func:`rne_multipliers` do that correctly (the multipliers vary with pose and
motion; the paper's regression treats them as constants).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .kinematics import (_A_B, _check_singular, _unbatch, as_batch, chain_frames,
                         elbow_centres, fkine, jacob, jacob_dot)
from .robot import DeltaRobot


@dataclasses.dataclass(frozen=True)
class LumpedParameters:
    """The base parameters of the lumped model (all that the dynamics depend on).

    arm_inertia: I_a, kg m^2, per joint about its axis (motor included);
    platform_mass: m_t, kg, everything that translates with the platform;
    gravity_moment: g_m, N m, gravity moment of an arm at theta = 0;
    viscous: f_v, N m s/rad; coulomb: f_c, N m; gravity: g, m/s^2.
    """

    arm_inertia: float
    platform_mass: float
    gravity_moment: float
    viscous: float = 0.0
    coulomb: float = 0.0
    gravity: float = 9.81

    def as_vector(self) -> np.ndarray:
        """[I_a, m_t, g_m, f_v, f_c]: the parameter vector of :func:`physical_regressor`."""
        return np.array([self.arm_inertia, self.platform_mass, self.gravity_moment,
                         self.viscous, self.coulomb])

    @classmethod
    def from_vector(cls, pi, gravity: float = 9.81) -> 'LumpedParameters':
        pi = np.asarray(pi, dtype=float)
        if pi.shape != (5,) or not np.all(np.isfinite(pi)):
            raise ValueError(f'parameter vector must be 5 finite numbers, got {pi!r}')
        return cls(*map(float, pi), gravity=gravity)


def lumped_parameters(robot: DeltaRobot, payload: float = 0.0,
                      elbow_fraction: float = 0.5) -> LumpedParameters:
    """Map the robot file's physical data to the lumped base parameters.

    payload: extra mass on the platform, kg. elbow_fraction: share of each
    lower arm's mass placed at the elbow (0..1).
    """
    if not 0.0 <= elbow_fraction <= 1.0:
        raise ValueError(f'elbow_fraction must be in [0, 1], got {elbow_fraction}')
    if not (math.isfinite(payload) and payload >= 0.0):
        raise ValueError(f'payload must be a finite mass >= 0 kg, got {payload}')
    a, mb = robot.upper_arm_length, robot.lower_arm_mass
    arm_inertia = (robot.motor_inertia + robot.upper_arm_inertia_com
                   + robot.upper_arm_mass * robot.upper_arm_com ** 2 + elbow_fraction * mb * a * a)
    platform_mass = robot.platform_mass + payload + 3.0 * (1.0 - elbow_fraction) * mb
    gravity_moment = (robot.upper_arm_mass * robot.upper_arm_com + elbow_fraction * mb * a) * robot.gravity
    return LumpedParameters(arm_inertia, platform_mass, gravity_moment,
                            robot.viscous_friction, robot.coulomb_friction, robot.gravity)


class DeltaDynamics:
    """The lumped joint-space model of one robot with one parameter set.

    Batch methods take q, qd, qdd of shape (3,) or (N, 3) (rad, rad/s, rad/s^2)
    and return torques (N m) of the same shape, matrices of shape (3, 3) or
    (N, 3, 3). :meth:`terms` is the scalar fast path for a 1 kHz controller.
    """

    def __init__(self, robot: DeltaRobot, params: LumpedParameters | None = None):
        self.robot = robot
        self.params = lumped_parameters(robot) if params is None else params
        u, _ = chain_frames(robot)
        self._u = [tuple(map(float, row)) for row in u]

    def with_payload(self, payload: float) -> 'DeltaDynamics':
        """The same model carrying an extra platform mass (kg)."""
        p = dataclasses.replace(self.params, platform_mass=self.params.platform_mass + payload)
        return DeltaDynamics(self.robot, p)

    # -- batch (numpy) ---------------------------------------------------
    def inertia(self, q) -> np.ndarray:
        """M(theta), kg m^2: (3, 3) or (N, 3, 3)."""
        qb, single = as_batch(q, 'q')
        J = jacob(self.robot, qb)
        M = self.params.platform_mass * np.einsum('nki,nkj->nij', J, J)
        M += self.params.arm_inertia * np.eye(3)[None]
        return _unbatch(M, single)

    def coriolis(self, q, qd) -> np.ndarray:
        """C(theta, theta_dot) = m_t J^T dJ/dt, kg m^2/s: (3, 3) or (N, 3, 3)."""
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        J = jacob(self.robot, qb)
        Jd = jacob_dot(self.robot, qb, qdb)
        return _unbatch(self.params.platform_mass * np.einsum('nki,nkj->nij', J, Jd), single)

    def gravload(self, q) -> np.ndarray:
        """G(theta), N m: (3,) or (N, 3)."""
        qb, single = as_batch(q, 'q')
        J = jacob(self.robot, qb)
        P = self.params
        G = -P.gravity_moment * np.cos(qb) + P.platform_mass * P.gravity * J[:, 2, :]
        return _unbatch(G, single)

    def friction(self, qd) -> np.ndarray:
        """F(theta_dot) = f_v theta_dot + f_c sign(theta_dot), N m."""
        qd = np.asarray(qd, dtype=float)
        return self.params.viscous * qd + self.params.coulomb * np.sign(qd)

    def rne(self, q, qd, qdd, payload: float = 0.0, f_ext=None) -> np.ndarray:
        """Inverse dynamics: the joint torque tau (N m) that produces qdd.

        tau = M qdd + C qd + G + F - J^T f_ext, with ``payload`` (kg) added to
        the platform mass and f_ext (N, base frame, on the platform) an
        external force: shape (3,) or (N, 3).
        """
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        qddb, _ = as_batch(qdd, 'qdd')
        P = self.params
        mt = P.platform_mass + payload
        J = jacob(self.robot, qb)
        Jd = jacob_dot(self.robot, qb, qdb)
        pdd = np.einsum('nij,nj->ni', J, qddb) + np.einsum('nij,nj->ni', Jd, qdb)
        force = mt * pdd
        force[:, 2] += mt * P.gravity
        if f_ext is not None:
            force -= as_batch(f_ext, 'f_ext')[0]
        tau = (P.arm_inertia * qddb - P.gravity_moment * np.cos(qb)
               + np.einsum('nki,nk->ni', J, force) + self.friction(qdb))
        return _unbatch(tau, single)

    def accel(self, q, qd, tau, payload: float = 0.0, f_ext=None) -> np.ndarray:
        """Forward dynamics: theta_ddot (rad/s^2) = M^-1 (tau - C qd - G - F + J^T f_ext)."""
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        taub, _ = as_batch(tau, 'tau')
        bias = self.rne(qb, qdb, np.zeros_like(qb), payload, f_ext)
        J = jacob(self.robot, qb)
        mt = self.params.platform_mass + payload
        M = self.params.arm_inertia * np.eye(3)[None] + mt * np.einsum('nki,nkj->nij', J, J)
        qdd = np.linalg.solve(M, (taub - bias)[:, :, None])[:, :, 0]
        return _unbatch(qdd, single)

    # -- the paper's multiplier formulation, done right -------------------
    def lagrange_multipliers(self, q, qd, qdd, payload: float = 0.0, f_ext=None) -> np.ndarray:
        r"""Multipliers lambda_i (N/m) of the loop constraints f_i = |p - C_i|^2 - b^2.

        Six coordinates (p, theta) with the constraints adjoined: the platform
        equation :math:`m_t(\ddot p + g\hat z) - f_{ext} = -2\sum_i\lambda_i d_i`
        gives :math:`\lambda = -\tfrac12 A^{-T}(m_t(\ddot p + g\hat z) - f_{ext})`.
        These vary along any motion; the paper's Eq. 15 treats them as constants.
        """
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        qddb, _ = as_batch(qdd, 'qdd')
        p = fkine(self.robot, qb)
        d, Bdiag, _, _ = _A_B(self.robot, qb, p)
        _check_singular(self.robot, qb, d, Bdiag)
        J = np.linalg.solve(d, Bdiag[:, :, None] * np.eye(3)[None])
        Jd = jacob_dot(self.robot, qb, qdb, p)
        mt = self.params.platform_mass + payload
        w = mt * (np.einsum('nij,nj->ni', J, qddb) + np.einsum('nij,nj->ni', Jd, qdb))
        w[:, 2] += mt * self.params.gravity
        if f_ext is not None:
            w -= as_batch(f_ext, 'f_ext')[0]
        lam = -0.5 * np.linalg.solve(np.transpose(d, (0, 2, 1)), w[:, :, None])[:, :, 0]
        return _unbatch(lam, single)

    def rne_multipliers(self, q, qd, qdd, payload: float = 0.0, f_ext=None) -> np.ndarray:
        r"""Inverse dynamics through the multipliers (a second, independent route).

        Joint equation: :math:`I_a\ddot\theta_i - g_m\cos\theta_i + F_i - \tau_i
        = 2\lambda_i\, d_i^T C_i'(\theta_i)`.
        """
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        qddb, _ = as_batch(qdd, 'qdd')
        lam = self.lagrange_multipliers(qb, qdb, qddb, payload, f_ext)
        p = fkine(self.robot, qb)
        _, Bdiag, _, _ = _A_B(self.robot, qb, p)
        P = self.params
        tau = (P.arm_inertia * qddb - P.gravity_moment * np.cos(qb) + self.friction(qdb)
               - 2.0 * lam * Bdiag)
        return _unbatch(tau, single)

    # -- scalar fast path --------------------------------------------------
    def terms(self, q, qd):
        """Everything a computed-torque controller needs at one sample, in plain floats.

        q, qd: sequences of 3 floats (rad, rad/s). Returns ``ModelTerms`` with
        p (m), J, Jdot, M, C as 3x3 nested tuples, G (N m) and F(qd) (N m).
        About 10x faster than the numpy batch path for a single sample; tested
        against it. Raises :class:`WorkspaceError` like the batch functions.
        """
        return _terms(self, q, qd)


@dataclasses.dataclass(frozen=True)
class ModelTerms:
    p: tuple            # platform position, m
    pd: tuple           # platform velocity, m/s
    J: tuple            # 3x3, m/rad
    Jdot: tuple         # 3x3, m/(rad s)
    M: tuple            # 3x3, kg m^2
    C: tuple            # 3x3, kg m^2/s
    G: tuple            # 3, N m
    F: tuple            # 3, N m (friction at qd)


def _inv3(m):
    (a, b, c), (d, e, f), (g, h, i) = m
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    inv = 1.0 / det
    return ((A * inv, (c * h - b * i) * inv, (b * f - c * e) * inv),
            (B * inv, (a * i - c * g) * inv, (c * d - a * f) * inv),
            (C * inv, (b * g - a * h) * inv, (a * e - b * d) * inv)), det


def _terms(model: DeltaDynamics, q, qd) -> ModelTerms:
    from .kinematics import SINGULAR_TOL, SingularityError, WorkspaceError
    robot = model.robot
    P = model.params
    a, b, c = robot.upper_arm_length, robot.lower_arm_length, robot.c
    sin, cos, sqrt = math.sin, math.cos, math.sqrt
    q0, q1, q2 = float(q[0]), float(q[1]), float(q[2])
    w0, w1, w2 = float(qd[0]), float(qd[1]), float(qd[2])
    if not all(map(math.isfinite, (q0, q1, q2, w0, w1, w2))):
        raise ValueError(f'q and qd must be finite, got q={list(q)}, qd={list(qd)}')
    s = (sin(q0), sin(q1), sin(q2))
    co = (cos(q0), cos(q1), cos(q2))
    u = model._u
    Cc = [((c + a * co[k]) * u[k][0], (c + a * co[k]) * u[k][1], -a * s[k]) for k in range(3)]
    # trilateration (same construction as kinematics.fkine)
    c1, c2, c3 = Cc
    ex = (c2[0] - c1[0], c2[1] - c1[1], c2[2] - c1[2])
    dd = sqrt(ex[0] ** 2 + ex[1] ** 2 + ex[2] ** 2)
    ex = (ex[0] / dd, ex[1] / dd, ex[2] / dd)
    t = (c3[0] - c1[0], c3[1] - c1[1], c3[2] - c1[2])
    ii = ex[0] * t[0] + ex[1] * t[1] + ex[2] * t[2]
    ey = (t[0] - ii * ex[0], t[1] - ii * ex[1], t[2] - ii * ex[2])
    jj = sqrt(ey[0] ** 2 + ey[1] ** 2 + ey[2] ** 2)
    if jj < 1e-9:
        raise SingularityError(f'joint angles {[q0, q1, q2]} rad put the three elbows on a line',
                               point=(q0, q1, q2))
    ey = (ey[0] / jj, ey[1] / jj, ey[2] / jj)
    ez = (ex[1] * ey[2] - ex[2] * ey[1], ex[2] * ey[0] - ex[0] * ey[2], ex[0] * ey[1] - ex[1] * ey[0])
    xs = 0.5 * dd
    ys = (ii * ii + jj * jj - 2.0 * ii * xs) / (2.0 * jj)
    h2 = b * b - xs * xs - ys * ys
    if h2 <= 0.0:
        raise WorkspaceError(f'joint angles {[q0, q1, q2]} rad cannot close the loops', point=(q0, q1, q2))
    h = sqrt(h2) * (-1.0 if ez[2] > 0.0 else 1.0)
    p = tuple(c1[k] + xs * ex[k] + ys * ey[k] + h * ez[k] for k in range(3))
    # Jacobian J = A^-1 diag(B)
    d = [(p[0] - Cc[k][0], p[1] - Cc[k][1], p[2] - Cc[k][2]) for k in range(3)]
    dC1 = [(-a * s[k] * u[k][0], -a * s[k] * u[k][1], -a * co[k]) for k in range(3)]
    dC2 = [(-a * co[k] * u[k][0], -a * co[k] * u[k][1], a * s[k]) for k in range(3)]
    B = [d[k][0] * dC1[k][0] + d[k][1] * dC1[k][1] + d[k][2] * dC1[k][2] for k in range(3)]
    Ai, det = _inv3(d)
    for k in range(3):
        if abs(B[k]) / (a * b) < SINGULAR_TOL:
            raise SingularityError(f'joint angles {[q0, q1, q2]} rad: chain {k + 1} is at a serial singularity',
                                   point=(q0, q1, q2), chain=k + 1)
    if abs(det) / b ** 3 < SINGULAR_TOL:
        raise SingularityError(f'joint angles {[q0, q1, q2]} rad: parallel singularity', point=(q0, q1, q2))
    J = tuple(tuple(Ai[r][k] * B[k] for k in range(3)) for r in range(3))
    w = (w0, w1, w2)
    pd = tuple(J[r][0] * w0 + J[r][1] * w1 + J[r][2] * w2 for r in range(3))
    ddot = [(pd[0] - dC1[k][0] * w[k], pd[1] - dC1[k][1] * w[k], pd[2] - dC1[k][2] * w[k]) for k in range(3)]
    Bd = [ddot[k][0] * dC1[k][0] + ddot[k][1] * dC1[k][1] + ddot[k][2] * dC1[k][2]
          + (d[k][0] * dC2[k][0] + d[k][1] * dC2[k][1] + d[k][2] * dC2[k][2]) * w[k] for k in range(3)]
    # rhs = diag(Bd) - Adot J, with Adot rows ddot_k
    rhs = [[(Bd[k] if k == j else 0.0) - (ddot[k][0] * J[0][j] + ddot[k][1] * J[1][j] + ddot[k][2] * J[2][j])
            for j in range(3)] for k in range(3)]
    Jd = tuple(tuple(Ai[r][0] * rhs[0][j] + Ai[r][1] * rhs[1][j] + Ai[r][2] * rhs[2][j] for j in range(3))
               for r in range(3))
    mt, Ia = P.platform_mass, P.arm_inertia
    M = tuple(tuple(mt * (J[0][i] * J[0][j] + J[1][i] * J[1][j] + J[2][i] * J[2][j]) + (Ia if i == j else 0.0)
                    for j in range(3)) for i in range(3))
    C = tuple(tuple(mt * (J[0][i] * Jd[0][j] + J[1][i] * Jd[1][j] + J[2][i] * Jd[2][j]) for j in range(3))
              for i in range(3))
    gm, g = P.gravity_moment, P.gravity
    G = tuple(-gm * co[i] + mt * g * J[2][i] for i in range(3))
    fv, fc = P.viscous, P.coulomb
    F = tuple(fv * wi + (fc * math.copysign(1.0, wi) if wi != 0.0 else 0.0) for wi in w)
    return ModelTerms(p, pd, J, Jd, M, C, G, F)
