r"""Linear-in-parameters regressors of the Delta dynamics, :math:`\tau = Y\,X`.

Two parameterisations:

**The paper's (Eq. 15-16), corrected.** With the loop multipliers lambda_i,
the joint torque is :math:`\tau_i = I_a\ddot\theta_i - g_m\cos\theta_i
- 2\lambda_i\,d_i^TC_i'`, and (the :math:`a^2\sin\theta\cos\theta` terms cancel)

.. math::  -2\lambda_i d_i^TC_i' = 2a\lambda_i\big[\sin\theta_i
           (x\cos\phi_i + y\sin\phi_i - c) + z\cos\theta_i\big].

Keeping the paper's columns :math:`[\ddot\theta_i, -x\sin\theta_i,
-y\sin\theta_i, z\cos\theta_i, \cos\theta_i, \sin\theta_i]` gives, in our sign
convention (theta > 0 below horizontal, z up),

=====  =======================  ========  ==============================
X1     I_a (shared)             X5        -g_m (shared)
X2     -2 a lambda_1 cos phi_1  X6        -2 a lambda_1 c
X3     -2 a lambda_1 sin phi_1  X7..X10   chain 2, as X2, X3, X4, X6
X4     2 a lambda_1             X11..X14  chain 3
=====  =======================  ========  ==============================

Corrections to the paper: its y_28 = -y cos(theta_2) and y_312 = -y cos(theta_3)
must be -y sin(theta_2) and -y sin(theta_3) (the same column as y_13); Eq. 14's
"x cos phi + y cos phi" is "x cos phi + y sin phi"; and the equality
:math:`YX = \tau` holds exactly only with the instantaneous multipliers
(:func:`paper_parameters_from_multipliers`): with constant X it is the paper's
approximation, whose error identification measures. Friction is not in it.

**Physical base parameters.** :math:`\tau = Y_\pi\,\pi` with
:math:`\pi = [I_a, m_t, g_m, f_v, f_c]` (see :class:`~.dynamics.LumpedParameters`)
and columns :math:`\ddot\theta_i`, :math:`[J^T(J\ddot\theta + \dot J\dot\theta + g\hat z)]_i`,
:math:`-\cos\theta_i`, :math:`\dot\theta_i`, :math:`\mathrm{sign}(\dot\theta_i)`:
exact for the lumped model.
"""
from __future__ import annotations

import numpy as np

from .dynamics import DeltaDynamics, LumpedParameters
from .kinematics import as_batch, differential_kinematics
from .robot import DeltaRobot

PAPER_PARAMETER_NAMES = tuple(f'X{k}' for k in range(1, 15))
PHYSICAL_PARAMETER_NAMES = ('arm_inertia', 'platform_mass', 'gravity_moment', 'viscous', 'coulomb')
PHYSICAL_PARAMETER_UNITS = ('kg m^2', 'kg', 'N m', 'N m s/rad', 'N m')

# Columns of chain i's lambda-parameters in X (0-based): [x-term, y-term, z-term, const]
_CHAIN_COLUMNS = ((1, 2, 3, 5), (6, 7, 8, 9), (10, 11, 12, 13))


def paper_regressor(q, qdd, p) -> np.ndarray:
    """Y(theta, theta_ddot, p) of the corrected Eq. 16: shape (3, 14) or (N, 3, 14).

    q (rad), qdd (rad/s^2), p = (x, y, z) platform position (m), each (3,) or (N, 3).
    Row i holds joint i's equation; tau = Y @ X.
    """
    qb, single = as_batch(q, 'q')
    qddb, _ = as_batch(qdd, 'qdd')
    pb, _ = as_batch(p, 'p')
    n = qb.shape[0]
    Y = np.zeros((n, 3, 14))
    s, c = np.sin(qb), np.cos(qb)
    x, y, z = pb[:, 0], pb[:, 1], pb[:, 2]
    for i, (cx, cy, cz, ck) in enumerate(_CHAIN_COLUMNS):
        Y[:, i, 0] = qddb[:, i]
        Y[:, i, cx] = -x * s[:, i]
        Y[:, i, cy] = -y * s[:, i]
        Y[:, i, cz] = z * c[:, i]
        Y[:, i, 4] = c[:, i]
        Y[:, i, ck] = s[:, i]
    return Y[0] if single else Y


def paper_parameters_from_multipliers(robot: DeltaRobot, params: LumpedParameters, lam) -> np.ndarray:
    """X (14,) or (N, 14) from the multipliers lambda (N/m, (3,) or (N, 3)).

    With the instantaneous multipliers of :meth:`~delta_description.dynamics.DeltaDynamics.lagrange_multipliers`,
    ``paper_regressor(q, qdd, p) @ X`` equals the lumped inverse dynamics
    without friction.
    """
    lamb, single = as_batch(lam, 'lambda')
    a, c = robot.upper_arm_length, robot.c
    phi = np.asarray(robot.chain_angles)
    X = np.zeros((lamb.shape[0], 14))
    X[:, 0] = params.arm_inertia
    X[:, 4] = -params.gravity_moment
    for i, (cx, cy, cz, ck) in enumerate(_CHAIN_COLUMNS):
        k = 2.0 * a * lamb[:, i]
        X[:, cx] = -k * np.cos(phi[i])
        X[:, cy] = -k * np.sin(phi[i])
        X[:, cz] = k
        X[:, ck] = -k * c
    return X[0] if single else X


def paper_model_torque(X, q, qdd, p) -> np.ndarray:
    """tau = Y(q, qdd, p) X for a constant parameter vector X (14,): (3,) or (N, 3)."""
    X = np.asarray(X, dtype=float)
    if X.shape != (14,):
        raise ValueError(f'X must have shape (14,), got {X.shape}')
    return paper_regressor(q, qdd, p) @ X


def physical_regressor(robot: DeltaRobot, q, qd, qdd) -> np.ndarray:
    """Y_pi(theta, theta_dot, theta_ddot): shape (3, 5) or (N, 3, 5), tau = Y_pi @ pi.

    pi = [I_a (kg m^2), m_t (kg), g_m (N m), f_v (N m s/rad), f_c (N m)].
    """
    qb, single = as_batch(q, 'q')
    qdb, _ = as_batch(qd, 'qd')
    qddb, _ = as_batch(qdd, 'qdd')
    _, J, Jd, _, _ = differential_kinematics(robot, qb, qdb)
    acc = np.einsum('nij,nj->ni', J, qddb) + np.einsum('nij,nj->ni', Jd, qdb)
    acc[:, 2] += robot.gravity
    Y = np.empty((qb.shape[0], 3, 5))
    Y[:, :, 0] = qddb
    Y[:, :, 1] = np.einsum('nki,nk->ni', J, acc)
    Y[:, :, 2] = -np.cos(qb)
    Y[:, :, 3] = qdb
    Y[:, :, 4] = np.sign(qdb)
    return Y[0] if single else Y


def stack_rows(Y: np.ndarray) -> np.ndarray:
    """(N, 3, P) regressor -> (3N, P) least-squares matrix (joint-major within a sample)."""
    return Y.reshape(-1, Y.shape[-1])


__all__ = ['paper_regressor', 'paper_parameters_from_multipliers', 'paper_model_torque',
           'physical_regressor', 'stack_rows', 'PAPER_PARAMETER_NAMES',
           'PHYSICAL_PARAMETER_NAMES', 'PHYSICAL_PARAMETER_UNITS', 'DeltaDynamics']
