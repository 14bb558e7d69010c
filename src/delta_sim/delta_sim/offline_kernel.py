"""The offline runner's control period compiled: measurement, the fused controller tick, the record.

Why: in the offline loop everything but the physics engine is per-period Python (the sensor, five
input checks, the tick's wrapper, the record's row writes): about as much time as a pybullet step.
Here those run in one compiled call per period; the plant's own :meth:`advance` (torque path,
substeps, divergence check) and the engine stay what they are.

What it compiles is written once elsewhere: the controller tick is :func:`delta_control.kernel.tick`
(model, Oustaloup memory, law); the measurement is the true angle plus the sensor's own noise draw
(:meth:`delta_sim.scenarios.Sensor.noise_draws`). test_offline.py checks the fused loop against
the per-object loop (``run_offline(fused=False)``) for every law and scenario: bitwise equal.
"""
from __future__ import annotations

import math

import numba

from delta_control.kernel import tick
from delta_control.tick_core import MEM_DFRAC, MEM_FRAC, OUT_ROWS, S, SATURATED, TAU  # noqa: F401

# rows of the record (ROWS, N, 3)
Q, QD, Q_MEASURED, P, PD, TAU_ROW, S_ROW, SATURATED_ROW = range(8)
ROWS = 8

# status of a period: 0 = a torque; else the tick did not run (input) or gave none (the caller
# raises the per-object path's error); positive codes are kernel.tick's TERMS_* statuses
BAD_INPUT = -1
NON_FINITE_TORQUE = -2


@numba.njit(cache=True)
def _finite3(v):
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


@numba.njit(cache=True)
def control_period(k, q0, q1, q2, w0, w1, w2, p0, p1, p2, v0, v1, v2, noise, ref_q, ref_qd, ref_qdd, record,
                   geometry, params, law, gains, switching, boundary, effort_limit,
                   fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, qm, qdm, out):
    """Period k: record the true state (q, qd, platform p, pd), measure (q + noise[k], qd), tick,
    record the measurement, torque, surface and saturation. Returns (status, tau0, tau1, tau2).

    ``qm``, ``qdm`` (3,) and ``out`` (OUT_ROWS, 3) are scratch arrays the caller reads on an error.
    """
    r = record
    r[Q, k, 0], r[Q, k, 1], r[Q, k, 2] = q0, q1, q2
    r[QD, k, 0], r[QD, k, 1], r[QD, k, 2] = w0, w1, w2
    r[P, k, 0], r[P, k, 1], r[P, k, 2] = p0, p1, p2
    r[PD, k, 0], r[PD, k, 1], r[PD, k, 2] = v0, v1, v2
    qm[0], qm[1], qm[2] = q0 + noise[k, 0], q1 + noise[k, 1], q2 + noise[k, 2]
    qdm[0], qdm[1], qdm[2] = w0, w1, w2
    if not (_finite3(qm) and _finite3(qdm) and _finite3(ref_q[k]) and _finite3(ref_qd[k]) and _finite3(ref_qdd[k])):
        return BAD_INPUT, 0.0, 0.0, 0.0
    status = tick(geometry, params, law, gains, switching, boundary, effort_limit, qm, qdm, ref_q[k], ref_qd[k],
                  ref_qdd[k], fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, out)
    if status != 0:
        return status, 0.0, 0.0, 0.0
    if not _finite3(out[TAU]):
        return NON_FINITE_TORQUE, 0.0, 0.0, 0.0
    for i in range(3):
        r[Q_MEASURED, k, i] = qm[i]
        r[TAU_ROW, k, i] = out[TAU, i]
        r[S_ROW, k, i] = out[S, i]
        r[SATURATED_ROW, k, i] = out[SATURATED, i]
    return 0, out[TAU, 0], out[TAU, 1], out[TAU, 2]
