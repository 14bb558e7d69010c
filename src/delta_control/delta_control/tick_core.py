"""Each control law and the Oustaloup filter, written once, in the form numba compiles.

Plain loops over floats and float arrays, no numpy calls but ``np.empty``: the same source runs
as Python (the laws' reference path, :meth:`laws.ComputedTorqueLaw.step_reference`, and the
tests) and compiled (:mod:`delta_control.kernel`, whose ``tick`` fuses model, filter and law),
as ``delta_description.dynamics.terms_core`` does for the model. test_kernel.py checks the
compiled tick against this source run as Python.

The law (module docstring of :mod:`delta_control.laws` for the derivation), per joint i:

    PD:          a = qdd_d - Kd edot - Kp e,          v = qd,             s = edot + (Kp/Kd) e
    SMC/FOSMC:   a = qdd_d - D^(a+1)e - K edot,       v = qd_d - D^a e - K e,   s = edot + D^a e + K e
    tau_raw = M a + C v + G + F  (- Ks s - eta sw(s) for SMC/FOSMC),  tau = clip(tau_raw, +-limit)

with K = lambda (SMC) or Kp (FOSMC) and D^a e = 0 for SMC.
"""
from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

LAW_IDS = {'pd': 0, 'smc': 1, 'fosmc': 2}
SWITCH_IDS = {'sign': 0, 'sat': 1, 'tanh': 2}

# rows of the (9, 3) output array
TAU, TAU_RAW, SATURATED, E, EDOT, S, FRAC, MEM_FRAC, MEM_DFRAC = range(9)
OUT_ROWS = 9


@register_jitable       # a plain Python function, which compiled callers may call too
def switch(s, kind, boundary):
    """sw(s): sign, sat(s / phi) or tanh(s / phi)."""
    if kind == 0:
        return math.copysign(1.0, s) if s != 0.0 else 0.0
    if kind == 1:
        return min(max(s / boundary, -1.0), 1.0)
    return math.tanh(s / boundary)


def oustaloup_step(e, x, e0, last, steps, pole, residue, c0, gain, period, frac, dfrac):
    """One step of the Oustaloup filter (fractional.Oustaloup) on the error e (width,), in modal form:
    per channel, u = K (e - e(0)), x_k = p_k x_k + u, y = c0 u + sum_k r_k x_k; D^(a+1) e as the
    difference of successive outputs (0 at the first step). Writes frac, dfrac; updates the
    states x (n, 3), e(0), the last output and the step count in place."""
    first = steps[0] == 0
    width = e.shape[0]
    if first:
        for i in range(width):
            e0[i] = e[i]
    n = x.shape[0]
    for i in range(width):
        u = gain * (e[i] - e0[i])
        acc = c0 * u
        for k in range(n):
            xk = pole[k] * x[k, i] + u
            x[k, i] = xk
            acc += residue[k] * xk
        dfrac[i] = 0.0 if first else (acc - last[i]) / period
        frac[i] = acc
        last[i] = acc
    steps[0] += 1


def law_output(law, gains, switching, boundary, effort_limit, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac, dfrac,
               out):
    """The torque of one law at one sample; writes the rows TAU..FRAC of ``out`` (9, 3).

    law: LAW_IDS; gains (3, 3): PD rows Kp, Kd; SMC/FOSMC rows K, Ks, eta; switching: SWITCH_IDS;
    M, C: 9 floats by rows; GF: G + F, 3 floats; frac, dfrac: D^a e, D^(a+1) e (used by FOSMC only).
    """
    for i in range(3):
        out[E, i] = q[i] - q_d[i]
        out[EDOT, i] = qd[i] - qd_d[i]
    a = np.empty(3)
    v = np.empty(3)
    for i in range(3):
        if law == 0:                                    # computed-torque PD
            a[i] = qdd_d[i] - gains[1, i] * out[EDOT, i] - gains[0, i] * out[E, i]
            v[i] = qd[i]
            out[S, i] = out[EDOT, i] + gains[0, i] / gains[1, i] * out[E, i]
            out[FRAC, i] = 0.0
        else:                                           # SMC, or FOSMC with the fractional terms
            fr = frac[i] if law == 2 else 0.0
            dfr = dfrac[i] if law == 2 else 0.0
            out[S, i] = out[EDOT, i] + fr + gains[0, i] * out[E, i]
            v[i] = qd_d[i] - fr - gains[0, i] * out[E, i]
            a[i] = qdd_d[i] - dfr - gains[0, i] * out[EDOT, i]
            out[FRAC, i] = fr
    for i in range(3):
        acc = GF[i]
        for j in range(3):
            acc += M[3 * i + j] * a[j] + C[3 * i + j] * v[j]
        if law != 0:
            si = out[S, i]
            acc -= gains[1, i] * si + gains[2, i] * switch(si, switching, boundary)
        out[TAU_RAW, i] = acc
    for i in range(3):
        t = out[TAU_RAW, i]
        out[TAU, i] = min(max(t, -effort_limit), effort_limit)
        out[SATURATED, i] = 1.0 if abs(t) > effort_limit else 0.0
