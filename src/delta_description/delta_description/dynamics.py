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
of the six-coordinate system (p, theta); :meth:`DeltaDynamics.lagrange_multipliers` and
:meth:`DeltaDynamics.rne_multipliers` do that correctly (the multipliers vary with pose and
motion; the paper's regression treats them as constants).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .kinematics import (_unbatch, as_batch, chain_frames, differential_kinematics, jacob, one_pose, pose_floats,
                         scalar_constants)
from .robot import DeltaRobot
from .terms import raise_terms_error, terms_core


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
        """[I_a, m_t, g_m, f_v, f_c]: the parameter vector of :func:`~delta_description.regressors.physical_regressor`."""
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
        r"""Multipliers lambda_i (N/m) of the loop constraints :math:`f_i = |p - C_i|^2 - b^2`.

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
        against it. Raises :class:`~delta_description.terms.WorkspaceError` like the batch functions.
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
