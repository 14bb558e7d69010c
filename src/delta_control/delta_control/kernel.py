"""One controller tick compiled with numba: lumped model, Oustaloup memory and law in one call.

Why: in plain Python a FOSMC tick costs ~30 us (model terms, the fractional
filter, the law, a dozen small numpy calls), as much as a pybullet step; the
offline runner, gain tuning and the 1 kHz controller node spend most of their
time there. Compiled, the tick costs a few microseconds.

What: this module compiles sources written once elsewhere: the model
(``delta_description.terms.terms_core``), the Oustaloup filter and the laws
(``delta_control.tick_core``), and fuses them into one call; test_kernel.py
checks it against the same sources run as Python to 1e-12 for every law,
switching function, saturation and error case. Laws use the fused tick when
their model is the lumped model and the memory an Oustaloup filter (the
defaults); other combinations run the law source as Python on their model's
M, C, G (``ComputedTorqueLaw.step_reference``).

Compiled code is cached next to this file (``__pycache__``), so only the
first process after a change pays the compilation (a few seconds).
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba.extending import register_jitable

from delta_description.terms import terms_core

from . import tick_core
from .tick_core import MEM_DFRAC, MEM_FRAC, OUT_ROWS, S, SATURATED, SWITCH_IDS, TAU  # noqa: F401 - used by the laws

_terms = numba.njit(cache=True)(terms_core)
oustaloup_step = numba.njit(cache=True)(tick_core.oustaloup_step)


@register_jitable
def model_and_memory(geometry, params, q, qd, q_d, fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, out):
    """The first half of every law's compiled tick: the lumped model's terms at (q, qd) and the
    Oustaloup memory's step on e = q - q_d (updated every tick whatever the law: bumpless
    switching), written to the rows MEM_FRAC, MEM_DFRAC of ``out``. Returns (status, M, C, G + F):
    status 0, or a TERMS_* status (then ``out[0, 0]`` holds the chain of a serial singularity).

    geometry: a, b, c, u0x, u0y, u1x, u1y, u2x, u2y; params: I_a, m_t, g_m, m_t g, f_v, f_c;
    f*: the Oustaloup filter's arrays (Oustaloup.modal_state(), updated in place).
    """
    g = geometry
    status, chain, _p, _pd, _J, _Jd, Mf, Cf, G, F = _terms(
        g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8],
        params[0], params[1], params[2], params[3], params[4], params[5], q[0], q[1], q[2], qd[0], qd[1], qd[2])
    GF = (G[0] + F[0], G[1] + F[1], G[2] + F[2])
    if status != 0:
        out[0, 0] = chain
        return status, Mf, Cf, GF
    e = np.empty(3)
    for i in range(3):
        e[i] = q[i] - q_d[i]
    oustaloup_step(e, fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, out[MEM_FRAC], out[MEM_DFRAC])
    return 0, Mf, Cf, GF


# rows of the offline runner's record (ROWS, N, 3), written by every law's compiled period
Q, QD, Q_MEASURED, P, PD, TAU_ROW, S_ROW, SATURATED_ROW = range(8)
ROWS = 8
# status of a period: 0 = a torque; else the tick did not run (input) or gave none (the caller
# raises the per-object path's error); positive codes are the tick's TERMS_* statuses
BAD_INPUT = -1
NON_FINITE_TORQUE = -2


@register_jitable
def _finite3(v):
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


@register_jitable
def period_begin(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record, qm, qdm):
    """The first part of every law's compiled offline period k: record the true state (q, qd,
    platform p, pd), measure (q + noise[k], qd) into qm, qdm; BAD_INPUT if a measurement or the
    reference sample is not finite, else 0."""
    r = record
    r[Q, k, 0], r[Q, k, 1], r[Q, k, 2] = q0, q1, q2
    r[QD, k, 0], r[QD, k, 1], r[QD, k, 2] = w0, w1, w2
    r[P, k, 0], r[P, k, 1], r[P, k, 2] = p0, p1, p2
    r[PD, k, 0], r[PD, k, 1], r[PD, k, 2] = v0, v1, v2
    qm[0], qm[1], qm[2] = q0 + noise[k, 0], q1 + noise[k, 1], q2 + noise[k, 2]
    qdm[0], qdm[1], qdm[2] = w0, w1, w2
    if not (_finite3(qm) and _finite3(qdm) and _finite3(ref_q[k]) and _finite3(ref_qd[k]) and _finite3(ref_qdd[k])):
        return BAD_INPUT
    return 0


@register_jitable
def period_end(status, k, record, qm, out):
    """The last part: (status, tau0, tau1, tau2) of the period, and the record of the measurement,
    torque, surface and saturation when the tick gave a finite torque."""
    if status != 0:
        return status, 0.0, 0.0, 0.0
    if not _finite3(out[TAU]):
        return NON_FINITE_TORQUE, 0.0, 0.0, 0.0
    r = record
    for i in range(3):
        r[Q_MEASURED, k, i] = qm[i]
        r[TAU_ROW, k, i] = out[TAU, i]
        r[S_ROW, k, i] = out[S, i]
        r[SATURATED_ROW, k, i] = out[SATURATED, i]
    return 0, out[TAU, 0], out[TAU, 1], out[TAU, 2]


# -- the built-in laws' compiled tick and period ------------------------------------------------
# Each law compiles its law function and these two small functions, module-level and cached (numba
# caches a function that calls other compiled functions by name; a law function passed as an
# argument would not be): a law from outside writes the same lines with its own law function.
_pd = numba.njit(cache=True)(tick_core.pd_output)
_smc = numba.njit(cache=True)(tick_core.smc_output)
_fosmc = numba.njit(cache=True)(tick_core.fosmc_output)
_sta = numba.njit(cache=True)(tick_core.sta_output)


@numba.njit(cache=True)
def pd_tick(geometry, params, gains, switching, boundary, effort_limit, q, qd, q_d, qd_d, qdd_d,
            fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out):
    """One compiled pd tick: model, memory, law; the rows TAU..MEM_DFRAC of out; 0 or a TERMS_* status."""
    status, M, C, GF = model_and_memory(geometry, params, q, qd, q_d, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
                                        period, out)
    if status == 0:
        _pd(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, out[MEM_FRAC],
             out[MEM_DFRAC], state, out)
    return status


@numba.njit(cache=True)
def pd_period(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
              geometry, params, gains, switching, boundary, effort_limit, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
              period, state, qm, qdm, out):
    """The offline runner's period k with the pd tick: (status, tau0, tau1, tau2)."""
    status = period_begin(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
                          qm, qdm)
    if status == 0:
        status = pd_tick(geometry, params, gains, switching, boundary, effort_limit, qm, qdm, ref_q[k], ref_qd[k],
                        ref_qdd[k], fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out)
    return period_end(status, k, record, qm, out)


@numba.njit(cache=True)
def smc_tick(geometry, params, gains, switching, boundary, effort_limit, q, qd, q_d, qd_d, qdd_d,
             fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out):
    """One compiled smc tick: model, memory, law; the rows TAU..MEM_DFRAC of out; 0 or a TERMS_* status."""
    status, M, C, GF = model_and_memory(geometry, params, q, qd, q_d, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
                                        period, out)
    if status == 0:
        _smc(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, out[MEM_FRAC],
             out[MEM_DFRAC], state, out)
    return status


@numba.njit(cache=True)
def smc_period(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
               geometry, params, gains, switching, boundary, effort_limit, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
               period, state, qm, qdm, out):
    """The offline runner's period k with the smc tick: (status, tau0, tau1, tau2)."""
    status = period_begin(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
                          qm, qdm)
    if status == 0:
        status = smc_tick(geometry, params, gains, switching, boundary, effort_limit, qm, qdm, ref_q[k], ref_qd[k],
                         ref_qdd[k], fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out)
    return period_end(status, k, record, qm, out)


@numba.njit(cache=True)
def fosmc_tick(geometry, params, gains, switching, boundary, effort_limit, q, qd, q_d, qd_d, qdd_d,
               fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out):
    """One compiled fosmc tick: model, memory, law; the rows TAU..MEM_DFRAC of out; 0 or a TERMS_* status."""
    status, M, C, GF = model_and_memory(geometry, params, q, qd, q_d, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
                                        period, out)
    if status == 0:
        _fosmc(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, out[MEM_FRAC],
             out[MEM_DFRAC], state, out)
    return status


@numba.njit(cache=True)
def fosmc_period(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
                 geometry, params, gains, switching, boundary, effort_limit, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
                 period, state, qm, qdm, out):
    """The offline runner's period k with the fosmc tick: (status, tau0, tau1, tau2)."""
    status = period_begin(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
                          qm, qdm)
    if status == 0:
        status = fosmc_tick(geometry, params, gains, switching, boundary, effort_limit, qm, qdm, ref_q[k], ref_qd[k],
                           ref_qdd[k], fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out)
    return period_end(status, k, record, qm, out)


@numba.njit(cache=True)
def sta_tick(geometry, params, gains, switching, boundary, effort_limit, q, qd, q_d, qd_d, qdd_d,
             fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out):
    """One compiled sta tick: model, memory, law; the rows TAU..MEM_DFRAC of out; 0 or a TERMS_* status."""
    status, M, C, GF = model_and_memory(geometry, params, q, qd, q_d, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
                                        period, out)
    if status == 0:
        _sta(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, out[MEM_FRAC],
             out[MEM_DFRAC], state, out)
    return status


@numba.njit(cache=True)
def sta_period(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
               geometry, params, gains, switching, boundary, effort_limit, fx, fe0, flast, fsteps, fp, fr, fc0, fgain,
               period, state, qm, qdm, out):
    """The offline runner's period k with the sta tick: (status, tau0, tau1, tau2)."""
    status = period_begin(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
                          qm, qdm)
    if status == 0:
        status = sta_tick(geometry, params, gains, switching, boundary, effort_limit, qm, qdm, ref_q[k], ref_qd[k],
                         ref_qdd[k], fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, state, out)
    return period_end(status, k, record, qm, out)


def model_arrays(dynamics) -> tuple[np.ndarray, np.ndarray]:
    """(geometry, params) of a DeltaDynamics for the compiled ticks (:func:`fosmc_tick` and the others)."""
    robot, P = dynamics.robot, dynamics.params
    (u0x, u0y, _), (u1x, u1y, _), (u2x, u2y, _) = dynamics._u
    geometry = np.array([robot.upper_arm_length, robot.lower_arm_length, robot.c, u0x, u0y, u1x, u1y, u2x, u2y])
    params = np.array([P.arm_inertia, P.platform_mass, P.gravity_moment, P.platform_mass * P.gravity,
                       P.viscous, P.coulomb])
    return geometry, params
