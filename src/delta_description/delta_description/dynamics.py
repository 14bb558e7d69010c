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

from .kinematics import (SINGULAR_TOL, SingularityError, WorkspaceError, _unbatch, as_batch, one_pose, pose_floats,
                         scalar_constants,
                         chain_frames, differential_kinematics, jacob)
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

    # -- one pose: the scalar path (kinematics.one_pose) ------------------
    def _one(self, q, qd=None, payload: float = 0.0):
        """terms_core at one pose: (p, pd, J, Jdot, M, C, G, F) as flat tuples; raises like the batch path."""
        q0, q1, q2 = pose_floats(q, 'q')
        w0, w1, w2 = (0.0, 0.0, 0.0) if qd is None else pose_floats(qd, 'qd')
        P = self.params
        mt = P.platform_mass + payload
        status, chain, *out = terms_core(*scalar_constants(self.robot), P.arm_inertia, mt, P.gravity_moment,
                                         mt * P.gravity, P.viscous, P.coulomb, q0, q1, q2, w0, w1, w2)
        if status:
            raise_terms_error(status, chain, (q0, q1, q2))
        return out

    def _rne_one(self, q, qd, qdd, payload, f_ext, terms=None) -> np.ndarray:
        _, _, J, Jd, _, _, G, F = self._one(q, qd, payload) if terms is None else terms
        a0, a1, a2 = pose_floats(qdd, 'qdd')
        w0, w1, w2 = pose_floats(qd, 'qd')
        mt = self.params.platform_mass + payload
        # platform force m_t (J qdd + Jdot qd) (the gravity part is in G) - f_ext
        f = [mt * (J[3 * r] * a0 + J[3 * r + 1] * a1 + J[3 * r + 2] * a2
                   + Jd[3 * r] * w0 + Jd[3 * r + 1] * w1 + Jd[3 * r + 2] * w2) for r in range(3)]
        if f_ext is not None:
            e = pose_floats(f_ext, 'f_ext')
            f = [f[r] - e[r] for r in range(3)]
        Ia = self.params.arm_inertia
        return [Ia * a + G[i] + F[i] + J[i] * f[0] + J[3 + i] * f[1] + J[6 + i] * f[2]
                for i, a in enumerate((a0, a1, a2))]

    def _accel_one(self, q, qd, tau, payload, f_ext) -> np.ndarray:
        terms = self._one(q, qd, payload)
        bias = self._rne_one(q, qd, (0.0, 0.0, 0.0), payload, f_ext, terms)
        t = pose_floats(tau, 'tau')
        r = [t[i] - bias[i] for i in range(3)]
        (m00, m01, m02, m10, m11, m12, m20, m21, m22) = terms[4]
        # M is symmetric positive definite: Cramer's rule on 3x3 is exact enough and cheap
        c00, c01, c02 = m11 * m22 - m12 * m21, m02 * m21 - m01 * m22, m01 * m12 - m02 * m11
        c10, c11, c12 = m12 * m20 - m10 * m22, m00 * m22 - m02 * m20, m02 * m10 - m00 * m12
        c20, c21, c22 = m10 * m21 - m11 * m20, m01 * m20 - m00 * m21, m00 * m11 - m01 * m10
        det = m00 * c00 + m01 * c10 + m02 * c20
        return np.array([(c00 * r[0] + c01 * r[1] + c02 * r[2]) / det, (c10 * r[0] + c11 * r[1] + c12 * r[2]) / det,
                         (c20 * r[0] + c21 * r[1] + c22 * r[2]) / det])

    # -- batch (numpy) ---------------------------------------------------
    def inertia(self, q) -> np.ndarray:
        """M(theta), kg m^2: (3, 3) or (N, 3, 3)."""
        if one_pose(q):
            return np.array(self._one(q)[4]).reshape(3, 3)
        qb, single = as_batch(q, 'q')
        J = jacob(self.robot, qb)
        M = self.params.platform_mass * np.einsum('nki,nkj->nij', J, J)
        M += self.params.arm_inertia * np.eye(3)[None]
        return _unbatch(M, single)

    def coriolis(self, q, qd) -> np.ndarray:
        """C(theta, theta_dot) = m_t J^T dJ/dt, kg m^2/s: (3, 3) or (N, 3, 3)."""
        if one_pose(q) and one_pose(qd):
            return np.array(self._one(q, qd)[5]).reshape(3, 3)
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        _, J, Jd, _, _ = differential_kinematics(self.robot, qb, qdb)
        return _unbatch(self.params.platform_mass * np.einsum('nki,nkj->nij', J, Jd), single)

    def gravload(self, q) -> np.ndarray:
        """G(theta), N m: (3,) or (N, 3)."""
        if one_pose(q):
            return np.array(self._one(q)[6])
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
        if one_pose(q) and one_pose(qd) and one_pose(qdd) and (f_ext is None or one_pose(f_ext)):
            return np.array(self._rne_one(q, qd, qdd, payload, f_ext))
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        qddb, _ = as_batch(qdd, 'qdd')
        P = self.params
        mt = P.platform_mass + payload
        _, J, Jd, _, _ = differential_kinematics(self.robot, qb, qdb)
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
        if one_pose(q) and one_pose(qd) and one_pose(tau) and (f_ext is None or one_pose(f_ext)):
            return self._accel_one(q, qd, tau, payload, f_ext)
        qb, single = as_batch(q, 'q')
        qdb, _ = as_batch(qd, 'qd')
        taub, _ = as_batch(tau, 'tau')
        P = self.params
        mt = P.platform_mass + payload
        _, J, Jd, _, _ = differential_kinematics(self.robot, qb, qdb)
        # bias: rne at qdd = 0, with the Jacobians computed once
        force = mt * np.einsum('nij,nj->ni', Jd, qdb)
        force[:, 2] += mt * P.gravity
        if f_ext is not None:
            force -= as_batch(f_ext, 'f_ext')[0]
        bias = -P.gravity_moment * np.cos(qb) + np.einsum('nki,nk->ni', J, force) + self.friction(qdb)
        M = P.arm_inertia * np.eye(3)[None] + mt * np.einsum('nki,nkj->nij', J, J)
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
        _, J, Jd, d, _ = differential_kinematics(self.robot, qb, qdb)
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
        _, _, _, _, Bdiag = differential_kinematics(self.robot, qb)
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


def _terms(model: DeltaDynamics, q, qd) -> ModelTerms:
    robot, P = model.robot, model.params
    q0, q1, q2 = float(q[0]), float(q[1]), float(q[2])
    w0, w1, w2 = float(qd[0]), float(qd[1]), float(qd[2])
    if not math.isfinite(q0 + q1 + q2 + w0 + w1 + w2):
        raise ValueError(f'q and qd must be finite, got q={list(q)}, qd={list(qd)}')
    (u0x, u0y, _), (u1x, u1y, _), (u2x, u2y, _) = model._u
    status, chain, p, pd, J, Jd, M, C, G, F = terms_core(
        robot.upper_arm_length, robot.lower_arm_length, robot.c, u0x, u0y, u1x, u1y, u2x, u2y,
        P.arm_inertia, P.platform_mass, P.gravity_moment, P.platform_mass * P.gravity,
        P.viscous, P.coulomb, q0, q1, q2, w0, w1, w2)
    if status:
        raise_terms_error(status, chain, (q0, q1, q2))
    return ModelTerms(p, pd, (J[0:3], J[3:6], J[6:9]), (Jd[0:3], Jd[3:6], Jd[6:9]),
                      (M[0:3], M[3:6], M[6:9]), (C[0:3], C[3:6], C[6:9]), G, F)


TERMS_OK, TERMS_ELBOWS_ON_A_LINE, TERMS_NO_CLOSURE, TERMS_SERIAL_SINGULAR, TERMS_PARALLEL_SINGULAR = range(5)


def raise_terms_error(status: int, detail: float, q) -> None:
    """The exception of a :func:`terms_core` status (detail: the chain for a serial singularity)."""
    q = [float(v) for v in q]
    if status == TERMS_ELBOWS_ON_A_LINE:
        raise SingularityError(f'joint angles {q} rad put the three elbows on a line', point=tuple(q))
    if status == TERMS_NO_CLOSURE:
        raise WorkspaceError(f'joint angles {q} rad cannot close the loops', point=tuple(q))
    if status == TERMS_SERIAL_SINGULAR:
        chain = int(detail)
        raise SingularityError(f'joint angles {q} rad: chain {chain} is at a serial singularity',
                               point=tuple(q), chain=chain)
    raise SingularityError(f'joint angles {q} rad: parallel singularity', point=tuple(q))


def terms_core(a, b, c, u0x, u0y, u1x, u1y, u2x, u2y, Ia, mt, gm, mg, fv, fc, q0, q1, q2, w0, w1, w2):
    """:meth:`DeltaDynamics.terms` in plain floats and nothing else, so that numba can compile the
    same source (delta_control.kernel). Returns (status, chain, p, pd, J, Jdot, M, C, G, F):
    status 0 = ok, else a TERMS_* code (chain: 1-3 for a serial singularity); p, pd, G, F
    tuples of 3 floats; J, Jdot, M, C tuples of 9 (by rows). On an error the tuples are zeros.

    Written out by hand: for one sample this is ~5x faster than numpy on 3x3 arrays
    (see scripts/bench.py). Same construction as kinematics.fkine / jacob / jacob_dot,
    tested against them.
    """
    sin, cos, sqrt = math.sin, math.cos, math.sqrt
    Z3 = (0.0, 0.0, 0.0)
    Z9 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    s0, s1, s2 = sin(q0), sin(q1), sin(q2)
    k0, k1, k2 = cos(q0), cos(q1), cos(q2)
    r0, r1, r2 = c + a * k0, c + a * k1, c + a * k2
    # folded elbows C_i
    c0x, c0y, c0z = r0 * u0x, r0 * u0y, -a * s0
    c1x, c1y, c1z = r1 * u1x, r1 * u1y, -a * s1
    c2x, c2y, c2z = r2 * u2x, r2 * u2y, -a * s2
    # trilateration
    ex, ey_, ez_ = c1x - c0x, c1y - c0y, c1z - c0z
    dd = sqrt(ex * ex + ey_ * ey_ + ez_ * ez_)
    ex, ey_, ez_ = ex / dd, ey_ / dd, ez_ / dd
    tx, ty, tz = c2x - c0x, c2y - c0y, c2z - c0z
    ii = ex * tx + ey_ * ty + ez_ * tz
    fx, fy, fz = tx - ii * ex, ty - ii * ey_, tz - ii * ez_
    jj = sqrt(fx * fx + fy * fy + fz * fz)
    if jj < 1e-9:
        return TERMS_ELBOWS_ON_A_LINE, 0.0, Z3, Z3, Z9, Z9, Z9, Z9, Z3, Z3
    fx, fy, fz = fx / jj, fy / jj, fz / jj
    gx, gy, gz = ey_ * fz - ez_ * fy, ez_ * fx - ex * fz, ex * fy - ey_ * fx
    xs = 0.5 * dd
    ys = (ii * ii + jj * jj - 2.0 * ii * xs) / (2.0 * jj)
    h2 = b * b - xs * xs - ys * ys
    if h2 <= 0.0:
        return TERMS_NO_CLOSURE, 0.0, Z3, Z3, Z9, Z9, Z9, Z9, Z3, Z3
    h = -sqrt(h2) if gz > 0.0 else sqrt(h2)
    px = c0x + xs * ex + ys * fx + h * gx
    py = c0y + xs * ey_ + ys * fy + h * gy
    pz = c0z + xs * ez_ + ys * fz + h * gz
    # rows d_i = p - C_i; C_i' and C_i''
    d0x, d0y, d0z = px - c0x, py - c0y, pz - c0z
    d1x, d1y, d1z = px - c1x, py - c1y, pz - c1z
    d2x, d2y, d2z = px - c2x, py - c2y, pz - c2z
    e0x, e0y, e0z = -a * s0 * u0x, -a * s0 * u0y, -a * k0
    e1x, e1y, e1z = -a * s1 * u1x, -a * s1 * u1y, -a * k1
    e2x, e2y, e2z = -a * s2 * u2x, -a * s2 * u2y, -a * k2
    B0 = d0x * e0x + d0y * e0y + d0z * e0z
    B1 = d1x * e1x + d1y * e1y + d1z * e1z
    B2 = d2x * e2x + d2y * e2y + d2z * e2z
    # A^-1 by cofactors (A rows d_i)
    A00, A01, A02 = d1y * d2z - d1z * d2y, d0z * d2y - d0y * d2z, d0y * d1z - d0z * d1y
    A10, A11, A12 = d1z * d2x - d1x * d2z, d0x * d2z - d0z * d2x, d0z * d1x - d0x * d1z
    A20, A21, A22 = d1x * d2y - d1y * d2x, d0y * d2x - d0x * d2y, d0x * d1y - d0y * d1x
    det = d0x * A00 + d0y * A10 + d0z * A20
    ab = a * b
    tol = SINGULAR_TOL * ab
    if abs(B0) < tol or abs(B1) < tol or abs(B2) < tol:
        m = min(abs(B0), abs(B1), abs(B2))
        chain = 1.0 if abs(B0) == m else (2.0 if abs(B1) == m else 3.0)
        return TERMS_SERIAL_SINGULAR, chain, Z3, Z3, Z9, Z9, Z9, Z9, Z3, Z3
    if abs(det) < SINGULAR_TOL * b ** 3:
        return TERMS_PARALLEL_SINGULAR, 0.0, Z3, Z3, Z9, Z9, Z9, Z9, Z3, Z3
    inv = 1.0 / det
    A00, A01, A02, A10, A11, A12, A20, A21, A22 = (A00 * inv, A01 * inv, A02 * inv, A10 * inv, A11 * inv,
                                                   A12 * inv, A20 * inv, A21 * inv, A22 * inv)
    J00, J01, J02 = A00 * B0, A01 * B1, A02 * B2
    J10, J11, J12 = A10 * B0, A11 * B1, A12 * B2
    J20, J21, J22 = A20 * B0, A21 * B1, A22 * B2
    vx = J00 * w0 + J01 * w1 + J02 * w2
    vy = J10 * w0 + J11 * w1 + J12 * w2
    vz = J20 * w0 + J21 * w1 + J22 * w2
    # d_i dot = p dot - C_i' w_i ; B_i dot = d_i dot . C_i' + d_i . C_i'' w_i
    g0x, g0y, g0z = vx - e0x * w0, vy - e0y * w0, vz - e0z * w0
    g1x, g1y, g1z = vx - e1x * w1, vy - e1y * w1, vz - e1z * w1
    g2x, g2y, g2z = vx - e2x * w2, vy - e2y * w2, vz - e2z * w2
    Bd0 = g0x * e0x + g0y * e0y + g0z * e0z + (-d0x * k0 * u0x - d0y * k0 * u0y + d0z * s0) * a * w0
    Bd1 = g1x * e1x + g1y * e1y + g1z * e1z + (-d1x * k1 * u1x - d1y * k1 * u1y + d1z * s1) * a * w1
    Bd2 = g2x * e2x + g2y * e2y + g2z * e2z + (-d2x * k2 * u2x - d2y * k2 * u2y + d2z * s2) * a * w2
    # rhs = diag(Bd) - Adot J (Adot rows g_i); Jdot = A^-1 rhs
    R00 = Bd0 - (g0x * J00 + g0y * J10 + g0z * J20)
    R01 = -(g0x * J01 + g0y * J11 + g0z * J21)
    R02 = -(g0x * J02 + g0y * J12 + g0z * J22)
    R10 = -(g1x * J00 + g1y * J10 + g1z * J20)
    R11 = Bd1 - (g1x * J01 + g1y * J11 + g1z * J21)
    R12 = -(g1x * J02 + g1y * J12 + g1z * J22)
    R20 = -(g2x * J00 + g2y * J10 + g2z * J20)
    R21 = -(g2x * J01 + g2y * J11 + g2z * J21)
    R22 = Bd2 - (g2x * J02 + g2y * J12 + g2z * J22)
    D00, D01, D02 = A00 * R00 + A01 * R10 + A02 * R20, A00 * R01 + A01 * R11 + A02 * R21, A00 * R02 + A01 * R12 + A02 * R22
    D10, D11, D12 = A10 * R00 + A11 * R10 + A12 * R20, A10 * R01 + A11 * R11 + A12 * R21, A10 * R02 + A11 * R12 + A12 * R22
    D20, D21, D22 = A20 * R00 + A21 * R10 + A22 * R20, A20 * R01 + A21 * R11 + A22 * R21, A20 * R02 + A21 * R12 + A22 * R22
    M01 = mt * (J00 * J01 + J10 * J11 + J20 * J21)
    M02 = mt * (J00 * J02 + J10 * J12 + J20 * J22)
    M12 = mt * (J01 * J02 + J11 * J12 + J21 * J22)
    M00 = Ia + mt * (J00 * J00 + J10 * J10 + J20 * J20)
    M11 = Ia + mt * (J01 * J01 + J11 * J11 + J21 * J21)
    M22 = Ia + mt * (J02 * J02 + J12 * J12 + J22 * J22)
    C00 = mt * (J00 * D00 + J10 * D10 + J20 * D20)
    C01 = mt * (J00 * D01 + J10 * D11 + J20 * D21)
    C02 = mt * (J00 * D02 + J10 * D12 + J20 * D22)
    C10 = mt * (J01 * D00 + J11 * D10 + J21 * D20)
    C11 = mt * (J01 * D01 + J11 * D11 + J21 * D21)
    C12 = mt * (J01 * D02 + J11 * D12 + J21 * D22)
    C20 = mt * (J02 * D00 + J12 * D10 + J22 * D20)
    C21 = mt * (J02 * D01 + J12 * D11 + J22 * D21)
    C22 = mt * (J02 * D02 + J12 * D12 + J22 * D22)
    F0 = fv * w0 + (math.copysign(fc, w0) if w0 else 0.0)
    F1 = fv * w1 + (math.copysign(fc, w1) if w1 else 0.0)
    F2 = fv * w2 + (math.copysign(fc, w2) if w2 else 0.0)
    return (TERMS_OK, 0.0, (px, py, pz), (vx, vy, vz),
            (J00, J01, J02, J10, J11, J12, J20, J21, J22),
            (D00, D01, D02, D10, D11, D12, D20, D21, D22),
            (M00, M01, M02, M01, M11, M12, M02, M12, M22),
            (C00, C01, C02, C10, C11, C12, C20, C21, C22),
            (-gm * k0 + mg * J20, -gm * k1 + mg * J21, -gm * k2 + mg * J22), (F0, F1, F2))
