r"""Kinematics of the 3-DOF Delta robot: ``ikine``, ``fkine``, ``jacob``, ``jacob_dot``.

Conventions (see ``config/delta_robot.yaml``): base frame at the base centre,
z up; chain i has the radial unit vector :math:`u_i = (\cos\phi_i, \sin\phi_i, 0)`;
:math:`\theta_i > 0` lowers upper arm i below the horizontal. With
:math:`c = R - r` (the platform joints folded onto the platform centre), the
elbow seen from the platform centre is

.. math::  C_i(\theta_i) = (c + a\cos\theta_i)\,u_i - a\sin\theta_i\,\hat z

and the lower arm closes the loop:
:math:`f_i(p, \theta_i) = \lVert p - C_i(\theta_i)\rVert^2 - b^2 = 0`.

Inverse kinematics (replaces the paper's garbled Eq. 3-4). In chain i's frame,
:math:`x_i = p\cdot u_i`, :math:`y_i = p\cdot(\hat z\times u_i)`, and
:math:`A_i = x_i - c`; the constraint becomes
:math:`E\cos\theta + F\sin\theta = K` with :math:`E = -2aA_i`,
:math:`F = 2az`, :math:`K = b^2 - a^2 - A_i^2 - y_i^2 - z^2`, solved in closed form by

.. math::  \theta_i = \operatorname{atan2}(F, E) + \arccos\!\big(K/\sqrt{E^2+F^2}\big)

which is the elbow-out branch (the other sign folds the arm up and inward).
``|K| -> sqrt(E^2+F^2)`` is the workspace boundary, where the upper arm and the
lower arm's projection line up (a serial singularity).

Forward kinematics: intersection of the three spheres of radius b around
:math:`C_i`, lower branch (platform below the elbows).

Jacobian: differentiating :math:`f_i` gives :math:`A\dot p = B\dot\theta` with
rows :math:`A_i = d_i^T`, :math:`d_i = p - C_i`, and
:math:`B = \operatorname{diag}(d_i^T C_i'(\theta_i))`, so
:math:`J = A^{-1}B` and :math:`\dot p = J\dot\theta`. :math:`\det A = 0` is a
parallel (platform) singularity, :math:`B_{ii} = 0` a serial one. Differentiating
again: :math:`\dot J = A^{-1}(\dot B - \dot A J)`.

Every function takes one sample (shape (3,)) or a batch (shape (N, 3)) and
returns the matching shape. Points outside the workspace, singular poses, NaN
and wrong shapes raise; nothing returns NaN silently.
"""
from __future__ import annotations

import math

import numpy as np

from .robot import DeltaRobot
from .terms import (SINGULAR_TOL, TERMS_ELBOWS_ON_A_LINE, TERMS_NO_CLOSURE, TERMS_OK, SingularityError,  # noqa: F401
                    WorkspaceError, raise_terms_error, terms_core)

def as_batch(x, name: str = 'x', width: int = 3) -> tuple[np.ndarray, bool]:
    """Return ``(array of shape (N, width), was_single)``; raise on bad shape or NaN."""
    arr = np.asarray(x, dtype=float)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f'{name} must have shape ({width},) or (N, {width}), got {np.shape(x)}')
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise ValueError(f'{name} holds NaN or inf (sample {bad}: {arr[bad]})')
    return arr, single


def _unbatch(arr: np.ndarray, single: bool) -> np.ndarray:
    return arr[0] if single else arr


# -- one pose: the scalar path ------------------------------------------------
# A single pose (shape (3,)) goes through plain-float code (terms.terms_core, the source the
# controller's compiled tick runs) instead of the numpy batch machinery, which costs ~100x more
# for one sample. Same results to 1e-12 (tests), same exceptions.

def one_pose(x) -> bool:
    """True when ``x`` is a single 3-vector (the scalar path), False for a batch."""
    if isinstance(x, np.ndarray):
        return x.ndim == 1
    return isinstance(x, (list, tuple)) and len(x) == 3 and not isinstance(x[0], (list, tuple, np.ndarray))


def pose_floats(x, name: str) -> tuple[float, float, float]:
    """Three finite floats from a single pose; ValueError like :func:`as_batch` otherwise."""
    if len(x) != 3:
        raise ValueError(f'{name} must have shape (3,) or (N, 3), got {np.shape(x)}')
    x0, x1, x2 = float(x[0]), float(x[1]), float(x[2])
    if not math.isfinite(x0 + x1 + x2):
        raise ValueError(f'{name} holds NaN or inf (sample 0: {[x0, x1, x2]})')
    return x0, x1, x2


_SCALAR_CONSTANTS: dict[int, tuple] = {}


def scalar_constants(robot: DeltaRobot) -> tuple:
    """(a, b, c, u0x, u0y, u1x, u1y, u2x, u2y) of ``robot`` as floats, cached per robot object."""
    entry = _SCALAR_CONSTANTS.get(id(robot))
    if entry is None or entry[0] is not robot:
        u, _ = chain_frames(robot)
        consts = (float(robot.upper_arm_length), float(robot.lower_arm_length), float(robot.c),
                  *(float(v) for row in u for v in row[:2]))
        entry = _SCALAR_CONSTANTS[id(robot)] = (robot, consts)
    return entry[1]


def _pose_terms(robot: DeltaRobot, q, qd=None):
    """terms_core for one pose with the kinematic outputs only: (status, chain, p, pd, J, Jdot)."""
    q0, q1, q2 = pose_floats(q, 'q')
    w0, w1, w2 = (0.0, 0.0, 0.0) if qd is None else pose_floats(qd, 'qd')
    out = terms_core(*scalar_constants(robot), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, q0, q1, q2, w0, w1, w2)
    return out[:6], (q0, q1, q2)


def _raise_terms(status, chain, q):
    raise_terms_error(status, chain, q)


def _ikine_one(robot: DeltaRobot, p) -> np.ndarray:
    """:func:`ikine` of one point in plain floats (the same closed form, chain by chain)."""
    px, py, pz = pose_floats(p, 'p')
    a, b, c, *uv = scalar_constants(robot)
    theta = []
    for chain in range(3):
        ux, uy = uv[2 * chain], uv[2 * chain + 1]
        A = px * ux + py * uy - c                    # p . u_i - c
        y = -px * uy + py * ux                       # p . v_i, v_i = z x u_i
        E, F = -2.0 * a * A, 2.0 * a * pz
        K = b * b - a * a - A * A - y * y - pz * pz
        rho = math.hypot(E, F)
        ratio = K / rho if rho > 0 else math.inf
        if not abs(ratio) <= 1.0 - SINGULAR_TOL:
            raise WorkspaceError(
                f'point p = {[px, py, pz]} m is out of reach of chain {chain + 1} '
                f'(|K|/rho = {abs(ratio):.6f}, must stay below {1 - SINGULAR_TOL})',
                point=(px, py, pz), chain=chain + 1)
        t = math.atan2(F, E) + math.acos(ratio)
        t = (t + math.pi) % (2.0 * math.pi) - math.pi
        if t < robot.joint_lower or t > robot.joint_upper:
            raise WorkspaceError(
                f'point p = {[px, py, pz]} m needs theta_{chain + 1} = {t:.4f} rad, '
                f'outside the joint limits [{robot.joint_lower}, {robot.joint_upper}]',
                point=(px, py, pz), chain=chain + 1)
        theta.append(t)
    return np.array(theta)


def chain_frames(robot: DeltaRobot) -> tuple[np.ndarray, np.ndarray]:
    """Radial unit vectors u_i and motor axes v_i = z x u_i, each shape (3, 3), row i."""
    phi = np.asarray(robot.chain_angles)
    u = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
    v = np.stack([-np.sin(phi), np.cos(phi), np.zeros(3)], axis=1)
    return u, v


def elbow_centres(robot: DeltaRobot, q: np.ndarray) -> np.ndarray:
    """C_i(theta_i) for a batch q (N, 3): shape (N, 3 chains, 3 coords), m."""
    u, _ = chain_frames(robot)
    a, c = robot.upper_arm_length, robot.c
    radial = c + a * np.cos(q)                          # (N, 3)
    out = radial[:, :, None] * u[None, :, :]
    out[:, :, 2] -= a * np.sin(q)
    return out


def elbow_positions(robot: DeltaRobot, q) -> np.ndarray:
    """World positions of the three elbows, shape (3, 3) or (N, 3, 3), m."""
    qb, single = as_batch(q, 'q')
    u, _ = chain_frames(robot)
    centres = elbow_centres(robot, qb) + robot.platform_radius * u[None]
    return centres[0] if single else centres


def _dC(robot: DeltaRobot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dC_i/dtheta_i and d2C_i/dtheta_i^2, each (N, 3, 3)."""
    u, _ = chain_frames(robot)
    a = robot.upper_arm_length
    s, co = np.sin(q), np.cos(q)
    d1 = -a * s[:, :, None] * u[None]
    d1[:, :, 2] -= a * co
    d2 = -a * co[:, :, None] * u[None]
    d2[:, :, 2] += a * s
    return d1, d2


def ikine(robot: DeltaRobot, p) -> np.ndarray:
    """Joint angles theta (rad) that put the platform centre at p (m), elbow-out branch.

    p: shape (3,) or (N, 3). Returns the same shape. Raises
    :class:`~delta_description.terms.WorkspaceError` (naming the point and the chain) when p is out of
    reach of a chain or too close to its boundary, and when the solution leaves
    the joint limits.
    """
    if one_pose(p):
        return _ikine_one(robot, p)
    pb, single = as_batch(p, 'p')
    u, v = chain_frames(robot)
    a, b, c = robot.upper_arm_length, robot.lower_arm_length, robot.c
    x_i = pb @ u.T                   # (N, 3): p . u_i
    y_i = pb @ v.T
    z = pb[:, 2:3]
    A = x_i - c
    E = -2.0 * a * A
    F = 2.0 * a * np.broadcast_to(z, A.shape)
    K = b * b - a * a - A * A - y_i * y_i - z * z
    rho = np.hypot(E, F)
    ratio = np.divide(K, rho, out=np.full_like(K, np.inf), where=rho > 0)
    bad = ~(np.abs(ratio) <= 1.0 - SINGULAR_TOL)
    if np.any(bad):
        n, chain = map(int, np.argwhere(bad)[0])
        raise WorkspaceError(
            f'point p = {pb[n].tolist()} m is out of reach of chain {chain + 1} '
            f'(|K|/rho = {abs(ratio[n, chain]):.6f}, must stay below {1 - SINGULAR_TOL})',
            point=pb[n], chain=chain + 1)
    theta = np.arctan2(F, E) + np.arccos(ratio)
    theta = (theta + np.pi) % (2.0 * np.pi) - np.pi
    out = (theta < robot.joint_lower) | (theta > robot.joint_upper)
    if np.any(out):
        n, chain = map(int, np.argwhere(out)[0])
        raise WorkspaceError(
            f'point p = {pb[n].tolist()} m needs theta_{chain + 1} = {theta[n, chain]:.4f} rad, '
            f'outside the joint limits [{robot.joint_lower}, {robot.joint_upper}]',
            point=pb[n], chain=chain + 1)
    return _unbatch(theta, single)


def fkine(robot: DeltaRobot, q) -> np.ndarray:
    """Platform centre position p (m) for joint angles theta (rad), lower branch.

    Intersection of the three spheres of radius b around the folded elbows
    C_i. q: shape (3,) or (N, 3). Raises :class:`~delta_description.terms.WorkspaceError` when the
    spheres do not meet (the arms cannot close) or the centres are collinear.
    """
    if one_pose(q):
        (status, chain, p, *_), qf = _pose_terms(robot, q)
        if status in (TERMS_ELBOWS_ON_A_LINE, TERMS_NO_CLOSURE):     # as the batch path below
            _raise_terms(status, chain, qf)
        if status == TERMS_OK:
            return np.array(p)
        # at a singularity terms_core stops before p, which fkine still defines: the batch path
    qb, single = as_batch(q, 'q')
    b = robot.lower_arm_length
    C = elbow_centres(robot, qb)
    c1, c2, c3 = C[:, 0], C[:, 1], C[:, 2]
    d12 = c2 - c1
    d = np.linalg.norm(d12, axis=1)
    ex = d12 / d[:, None]
    d13 = c3 - c1
    i = np.einsum('nk,nk->n', ex, d13)
    ey_raw = d13 - i[:, None] * ex
    j = np.linalg.norm(ey_raw, axis=1)
    if np.any(j < 1e-9):
        n = int(np.argmin(j))
        raise SingularityError(f'joint angles {qb[n].tolist()} rad put the three elbows on a line',
                               point=qb[n])
    ey = ey_raw / j[:, None]
    ez = np.cross(ex, ey)
    xs = 0.5 * d                                     # equal radii
    ys = (i * i + j * j - 2.0 * i * xs) / (2.0 * j)
    h2 = b * b - xs * xs - ys * ys
    if np.any(h2 <= 0.0):
        n = int(np.argmin(h2))
        raise WorkspaceError(f'joint angles {qb[n].tolist()} rad cannot close the loops '
                             f'(the lower arms are too short for these elbows)', point=qb[n])
    h = np.sqrt(h2)
    # lower branch: choose the sign of ez that moves the platform down
    sign = np.where(ez[:, 2] > 0.0, -1.0, 1.0)
    p = c1 + xs[:, None] * ex + ys[:, None] * ey + (sign * h)[:, None] * ez
    return _unbatch(p, single)


def _A_B(robot: DeltaRobot, qb: np.ndarray, pb: np.ndarray):
    C = elbow_centres(robot, qb)
    d = pb[:, None, :] - C                           # (N, 3, 3): rows d_i
    dC1, dC2 = _dC(robot, qb)
    Bdiag = np.einsum('nik,nik->ni', d, dC1)         # (N, 3)
    return d, Bdiag, dC1, dC2


def _check_singular(robot: DeltaRobot, qb: np.ndarray, d: np.ndarray, Bdiag: np.ndarray) -> None:
    a, b = robot.upper_arm_length, robot.lower_arm_length
    serial = np.abs(Bdiag) / (a * b)
    if np.any(serial < SINGULAR_TOL):
        n, chain = map(int, np.argwhere(serial < SINGULAR_TOL)[0])
        raise SingularityError(f'joint angles {qb[n].tolist()} rad: chain {chain + 1} is at a serial '
                               f'singularity (upper arm and lower arm aligned)', point=qb[n], chain=chain + 1)
    det = np.linalg.det(d) / b ** 3
    if np.any(np.abs(det) < SINGULAR_TOL):
        n = int(np.argmin(np.abs(det)))
        raise SingularityError(f'joint angles {qb[n].tolist()} rad: parallel singularity '
                               f'(lower arms coplanar, det = {det[n]:.2e})', point=qb[n])


def _inv_rows(d: np.ndarray) -> np.ndarray:
    """Inverse of a batch of 3x3 matrices (N, 3, 3) by cofactors: faster than solve for 3x3."""
    r0, r1, r2 = d[:, 0], d[:, 1], d[:, 2]
    cof = np.stack([np.cross(r1, r2), np.cross(r2, r0), np.cross(r0, r1)], axis=2)  # columns
    det = np.einsum('nk,nk->n', r0, cof[:, :, 0])
    return cof / det[:, None, None]


def differential_kinematics(robot: DeltaRobot, qb: np.ndarray, qdb: np.ndarray | None = None,
                            pb: np.ndarray | None = None):
    """p, J and (when qd is given) dJ/dt for a batch, sharing the work; checks singularity.

    Returns ``(p, J, Jdot_or_None, d, Bdiag)`` with shapes (N,3), (N,3,3), (N,3,3).
    """
    if pb is None:
        pb = fkine(robot, qb)
    d, Bdiag, dC1, dC2 = _A_B(robot, qb, pb)
    _check_singular(robot, qb, d, Bdiag)
    Ainv = _inv_rows(d)
    J = Ainv * Bdiag[:, None, :]
    if qdb is None:
        return pb, J, None, d, Bdiag
    pd = np.einsum('nij,nj->ni', J, qdb)
    dd = pd[:, None, :] - dC1 * qdb[:, :, None]                        # d_i dot
    Bdot = np.einsum('nik,nik->ni', dd, dC1) + np.einsum('nik,nik->ni', d, dC2) * qdb
    rhs = -np.einsum('nik,nkj->nij', dd, J)
    rhs[:, [0, 1, 2], [0, 1, 2]] += Bdot
    Jd = np.einsum('nik,nkj->nij', Ainv, rhs)
    return pb, J, Jd, d, Bdiag


def jacob(robot: DeltaRobot, q, p=None) -> np.ndarray:
    """Jacobian J (m/rad) with p_dot = J theta_dot; shape (3, 3) or (N, 3, 3).

    p may be given (the fkine of q) to save the forward kinematics.
    Raises :class:`~delta_description.terms.SingularityError` at serial or parallel singularities.
    """
    if one_pose(q):
        (status, chain, _, _, J, _), qf = _pose_terms(robot, q)
        if status:
            _raise_terms(status, chain, qf)
        return np.array(J).reshape(3, 3)
    qb, single = as_batch(q, 'q')
    pb = None if p is None else as_batch(p, 'p')[0]
    J = differential_kinematics(robot, qb, None, pb)[1]
    return _unbatch(J, single)


def jacob_dot(robot: DeltaRobot, q, qd, p=None) -> np.ndarray:
    """Time derivative of the Jacobian, dJ/dt (m/(rad s)); shape (3, 3) or (N, 3, 3).

    dJ/dt = A^-1 (dB/dt - dA/dt J), linear in qd (rad/s). The J-dot-theta-dot
    term of p_ddot = J theta_ddot + Jdot theta_dot is ``jacob_dot(q, qd) @ qd``.
    """
    if one_pose(q) and one_pose(qd):
        (status, chain, _, _, _, Jd), qf = _pose_terms(robot, q, qd)
        if status:
            _raise_terms(status, chain, qf)
        return np.array(Jd).reshape(3, 3)
    qb, single = as_batch(q, 'q')
    qdb, _ = as_batch(qd, 'qd')
    if qdb.shape != qb.shape:
        raise ValueError(f'q and qd must have the same shape, got {qb.shape} and {qdb.shape}')
    pb = None if p is None else as_batch(p, 'p')[0]
    Jd = differential_kinematics(robot, qb, qdb, pb)[2]
    return _unbatch(Jd, single)


def jacob_dot_qd(robot: DeltaRobot, q, qd, p=None) -> np.ndarray:
    """The term dJ/dt theta_dot (m/s^2) of the platform acceleration; (3,) or (N, 3)."""
    qb, single = as_batch(q, 'q')
    qdb, _ = as_batch(qd, 'qd')
    Jd = jacob_dot(robot, qb, qdb, p)
    return _unbatch(np.einsum('nij,nj->ni', Jd, qdb), single)


def condition_number(robot: DeltaRobot, q) -> np.ndarray:
    """2-norm condition number of J at q; scalar or shape (N,)."""
    J = jacob(robot, q)
    return np.linalg.cond(J)
