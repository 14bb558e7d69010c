"""One pose's kinematics and lumped dynamics in plain floats (:func:`terms_core`, the source numba
compiles for the controller's tick), its status codes, and the errors of the workspace.

The bottom of the package: :mod:`.kinematics` and :mod:`.dynamics` both build on it, and it imports
neither (the batch functions and the scalar path raise the same :class:`WorkspaceError`).
"""
from __future__ import annotations

import math

import numpy as np

# A pose is called singular when a chain's |K|/rho exceeds this (arm and rod
# within ~0.6 deg of collinear) or when |det A| / (b^3) falls below it.
SINGULAR_TOL = 1e-4


class WorkspaceError(ValueError):
    """A point or pose outside the workspace (or singular), naming it.

    ``point`` is the platform position (m) or joint vector (rad) that failed,
    ``chain`` the 1-based chain index (None when no single chain is at fault).
    """

    def __init__(self, message: str, point=None, chain: int | None = None):
        super().__init__(message)
        self.point = None if point is None else np.array(point, dtype=float)
        self.chain = chain


class SingularityError(WorkspaceError):
    """The pose is at (or too near) a serial or parallel singularity."""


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
    """:meth:`~delta_description.dynamics.DeltaDynamics.terms` in plain floats and nothing else, so that numba can compile the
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
