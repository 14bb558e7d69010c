"""Each control law and the Oustaloup filter, written once, in the form numba compiles.

Plain loops over floats and float arrays, no numpy calls but ``np.empty``: the same source runs
as Python (the laws' reference path, :meth:`delta_control.laws.ComputedTorqueLaw.step_reference`, and the
tests) and compiled (:mod:`delta_control.kernel`, whose ``tick`` fuses model, filter and law),
as ``delta_description.terms.terms_core`` does for the model. test_kernel.py checks the
compiled tick against this source run as Python.

The built-in laws (module docstring of :mod:`delta_control.laws` for the derivations), per joint i::

    PD:          a = qdd_d - Kd edot - Kp e,          v = qd,             s = edot + (Kp/Kd) e
    SMC/FOSMC:   a = qdd_d - D^(a+1)e - K edot,       v = qd_d - D^a e - K e,   s = edot + D^a e + K e
    STA:         a = qdd_d - lambda edot - k1 |s|^(1/2) sign(s) + z,   v = qd,   s = edot + lambda e
    tau_raw = M a + C v + G + F  (- Ks s - eta sw(s) for SMC/FOSMC),  tau = clip(tau_raw, +-limit)

with K = lambda (SMC) or Kp (FOSMC) and D^a e = 0 for SMC. Each is a *law function* with one
signature (``law_api.LAW_SIGNATURE``): (gains, switching, boundary, effort_limit, period, M, C, GF,
q, qd, q_d, qd_d, qdd_d, frac, dfrac, state, out), writing the rows TAU..FRAC of ``out`` and
updating the law's own ``state`` (rows, 3) in place.
"""
from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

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


@register_jitable
def _errors(q, qd, q_d, qd_d, out):
    for i in range(3):
        out[E, i] = q[i] - q_d[i]
        out[EDOT, i] = qd[i] - qd_d[i]


@register_jitable
def _torque(M, C, GF, a, v, out):
    """tau_raw = M a + C v + G + F into the TAU_RAW row."""
    for i in range(3):
        acc = GF[i]
        for j in range(3):
            acc += M[3 * i + j] * a[j] + C[3 * i + j] * v[j]
        out[TAU_RAW, i] = acc


@register_jitable
def _saturate(effort_limit, out):
    for i in range(3):
        t = out[TAU_RAW, i]
        out[TAU, i] = min(max(t, -effort_limit), effort_limit)
        out[SATURATED, i] = 1.0 if abs(t) > effort_limit else 0.0


def pd_output(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac, dfrac, state,
              out):
    """Computed-torque PD (a law function: the signature every law's compiled torque has, LAW_SIGNATURE
    in delta_control.law_api). gains rows: Kp, Kd."""
    _errors(q, qd, q_d, qd_d, out)
    a = np.empty(3)
    v = np.empty(3)
    for i in range(3):
        a[i] = qdd_d[i] - gains[1, i] * out[EDOT, i] - gains[0, i] * out[E, i]
        v[i] = qd[i]
        out[S, i] = out[EDOT, i] + gains[0, i] / gains[1, i] * out[E, i]
        out[FRAC, i] = 0.0
    _torque(M, C, GF, a, v, out)
    _saturate(effort_limit, out)


@register_jitable
def _sliding_output(fractional, gains, switching, boundary, effort_limit, M, C, GF, q, qd, q_d, qd_d, qdd_d,
                    frac, dfrac, out):
    """SMC (fractional False) or FOSMC (True): gains rows K, Ks, eta."""
    _errors(q, qd, q_d, qd_d, out)
    a = np.empty(3)
    v = np.empty(3)
    for i in range(3):
        fr = frac[i] if fractional else 0.0
        dfr = dfrac[i] if fractional else 0.0
        out[S, i] = out[EDOT, i] + fr + gains[0, i] * out[E, i]
        v[i] = qd_d[i] - fr - gains[0, i] * out[E, i]
        a[i] = qdd_d[i] - dfr - gains[0, i] * out[EDOT, i]
        out[FRAC, i] = fr
    _torque(M, C, GF, a, v, out)
    for i in range(3):
        si = out[S, i]
        out[TAU_RAW, i] -= gains[1, i] * si + gains[2, i] * switch(si, switching, boundary)
    _saturate(effort_limit, out)


def smc_output(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac, dfrac, state,
               out):
    """Computed-torque SMC (a law function). gains rows: lambda, Ks, eta."""
    _sliding_output(False, gains, switching, boundary, effort_limit, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac,
                    dfrac, out)


def fosmc_output(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac, dfrac, state,
                 out):
    """Fractional-order SMC (a law function). gains rows: Kp, Ks, eta; frac, dfrac: D^a e, D^(a+1) e."""
    _sliding_output(True, gains, switching, boundary, effort_limit, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac,
                    dfrac, out)


def sta_output(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac, dfrac, state,
               out):
    """Super-twisting SMC (a law function; derivation in delta_control.laws.STALaw). gains rows:
    lambda, k1, k2; state row 0: the integral z (rad/s^2). ``s = edot + lambda e;
    u = -k1 |s|^(1/2) sign(s) + z; z <- z - period k2 sign(s); tau = M (qdd_d - lambda edot + u) + C qd + G + F``."""
    _errors(q, qd, q_d, qd_d, out)
    h = period
    a = np.empty(3)
    v = np.empty(3)
    for i in range(3):
        si = out[EDOT, i] + gains[0, i] * out[E, i]
        out[S, i] = si
        sg = math.copysign(1.0, si) if si != 0.0 else 0.0
        u = -gains[1, i] * math.sqrt(abs(si)) * sg + state[0, i]
        a[i] = qdd_d[i] - gains[0, i] * out[EDOT, i] + u
        v[i] = qd[i]
        out[FRAC, i] = 0.0
        state[0, i] -= h * gains[2, i] * sg
    _torque(M, C, GF, a, v, out)
    _saturate(effort_limit, out)
