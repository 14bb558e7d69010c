"""One controller tick compiled with numba: lumped model, Oustaloup memory and law in one call.

Why: in plain Python a FOSMC tick costs ~30 us (model terms, the fractional
filter, the law, a dozen small numpy calls), as much as a pybullet step; the
offline runner, gain tuning and the 1 kHz controller node spend most of their
time there. Compiled, the tick costs a few microseconds.

What: the readable reference stays where it is (laws.py,
fractional.Oustaloup, delta_description.dynamics). This module compiles the
*same* model source (``dynamics.terms_core``) and repeats the laws' and the
filter's arithmetic, and test_kernel.py checks it against the reference to
1e-12 for every law, switching function, saturation and error case. Laws use
it when their model is the lumped model and the memory an Oustaloup filter
(the defaults); other combinations run the reference.

Compiled code is cached next to this file (``__pycache__``), so only the
first process after a change pays the compilation (a few seconds).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from delta_description.dynamics import terms_core

LAW_IDS = {'pd': 0, 'smc': 1, 'fosmc': 2}
SWITCH_IDS = {'sign': 0, 'sat': 1, 'tanh': 2}

# output rows of tick()
TAU, TAU_RAW, SATURATED, E, EDOT, S, FRAC, MEM_FRAC, MEM_DFRAC = range(9)
OUT_ROWS = 9

_terms = numba.njit(cache=True)(terms_core)


@numba.njit(cache=True)
def _switch(s, kind, boundary):
    if kind == 0:
        return math.copysign(1.0, s) if s != 0.0 else 0.0
    if kind == 1:
        return min(max(s / boundary, -1.0), 1.0)
    return math.tanh(s / boundary)


@numba.njit(cache=True)
def tick(geometry, params, law, gains, switching, boundary, effort_limit,
         q, qd, q_d, qd_d, qdd_d, fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, out):
    """One tick; writes the rows TAU..MEM_DFRAC of ``out`` (9, 3); returns 0 or a TERMS_* status.

    geometry: a, b, c, u0x, u0y, u1x, u1y, u2x, u2y; params: I_a, m_t, g_m, m_t g, f_v, f_c;
    law: LAW_IDS; gains (3, 3): pd rows kp, kd; smc/fosmc rows lambda (or kp), ks, eta;
    switching: SWITCH_IDS. f*: the Oustaloup filter's arrays (updated in place).
    """
    g = geometry
    status, chain, _p, _pd, _J, _Jd, Mf, Cf, G, F = _terms(
        g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8],
        params[0], params[1], params[2], params[3], params[4], params[5], q[0], q[1], q[2], qd[0], qd[1], qd[2])
    if status != 0:
        out[0, 0] = chain           # the chain of a serial singularity
        return status
    Gf = (G[0] + F[0], G[1] + F[1], G[2] + F[2])
    # the fractional memory, updated every tick whatever the law (bumpless switching)
    first = fsteps[0] == 0
    if first:
        for i in range(3):
            fe0[i] = q[i] - q_d[i]
    n = fx.shape[0]
    for i in range(3):
        e = q[i] - q_d[i]
        u = fgain * (e - fe0[i])
        acc = fc0 * u
        for k in range(n):
            x = fp[k] * fx[k, i] + u
            fx[k, i] = x
            acc += fr[k] * x
        out[MEM_DFRAC, i] = 0.0 if first else (acc - flast[i]) / period
        out[MEM_FRAC, i] = acc
        flast[i] = acc
    fsteps[0] += 1
    for i in range(3):
        out[E, i] = q[i] - q_d[i]
        out[EDOT, i] = qd[i] - qd_d[i]
    # the law: tau = M a + C v + G + F - Ks s - eta sw(s), with (a, v) and the surface per law
    a = np.empty(3)
    v = np.empty(3)
    for i in range(3):
        if law == 0:                                    # computed-torque PD
            a[i] = qdd_d[i] - gains[1, i] * out[EDOT, i] - gains[0, i] * out[E, i]
            v[i] = qd[i]
            out[S, i] = out[EDOT, i] + gains[0, i] / gains[1, i] * out[E, i]
            out[FRAC, i] = 0.0
        else:                                           # SMC, or FOSMC with the fractional terms
            frac = out[MEM_FRAC, i] if law == 2 else 0.0
            dfrac = out[MEM_DFRAC, i] if law == 2 else 0.0
            out[S, i] = out[EDOT, i] + frac + gains[0, i] * out[E, i]
            v[i] = qd_d[i] - frac - gains[0, i] * out[E, i]
            a[i] = qdd_d[i] - dfrac - gains[0, i] * out[EDOT, i]
            out[FRAC, i] = frac
    for i in range(3):
        acc = Gf[i]
        for j in range(3):
            acc += Mf[3 * i + j] * a[j] + Cf[3 * i + j] * v[j]
        if law != 0:
            si = out[S, i]
            acc -= gains[1, i] * si + gains[2, i] * _switch(si, switching, boundary)
        out[TAU_RAW, i] = acc
    for i in range(3):
        t = out[TAU_RAW, i]
        out[TAU, i] = min(max(t, -effort_limit), effort_limit)
        out[SATURATED, i] = 1.0 if abs(t) > effort_limit else 0.0
    return 0


def model_arrays(dynamics) -> tuple[np.ndarray, np.ndarray]:
    """(geometry, params) of a DeltaDynamics for :func:`tick`."""
    robot, P = dynamics.robot, dynamics.params
    (u0x, u0y, _), (u1x, u1y, _), (u2x, u2y, _) = dynamics._u
    geometry = np.array([robot.upper_arm_length, robot.lower_arm_length, robot.c, u0x, u0y, u1x, u1y, u2x, u2y])
    params = np.array([P.arm_inertia, P.platform_mass, P.gravity_moment, P.platform_mass * P.gravity,
                       P.viscous, P.coulomb])
    return geometry, params


_warm = False


def warm_up() -> None:
    """Load (or, after a change, compile) the compiled tick now, not in a first control period
    (a controller node would otherwise miss its first deadlines by the compilation time)."""
    global _warm
    if _warm:
        return
    from delta_description import DeltaDynamics, load_robot
    from .fractional import Oustaloup
    geometry, params = model_arrays(DeltaDynamics(load_robot()))
    op = Oustaloup(0.5, 1e-3, 3)
    q = np.array([0.3, 0.3, 0.3])
    z = np.zeros(3)
    tick(geometry, params, 2, np.ones((3, 3)), 1, 0.02, 10.0, q, z, q, z, z, *op.modal_state(),
         np.empty((OUT_ROWS, 3)))
    _warm = True
