#!/usr/bin/env python3
"""Accuracy of the online Caputo operators (the table in docs/control.md).

Errors of D^alpha f at h = 1 ms against: the analytic derivative of f = t
(Gamma(2)/Gamma(2-alpha) t^(1-alpha)) over 0.2..5 s, the full-memory GL
reference, and differint's Caputo L1 scheme (at t = 1, 2.5, 5 s) on
f = 0.003 + 0.01 sin 2t.
"""
import math
import time

import numpy as np
import differint.differint as differint

from delta_control.fractional import make_operator

H, T_END = 1e-3, 5.0


def run(kind, alpha, f):
    op = make_operator(kind, alpha, H, 1)
    t0 = time.perf_counter()
    out = np.array([op.update([v])[0][0] for v in f])
    return out, (time.perf_counter() - t0) / len(f)


def main():
    t = np.arange(0, T_END + H / 2, H)
    sine = lambda x: 0.003 + 0.01 * np.sin(2 * x)
    print('| alpha | operator | max rel. error vs analytic (f = t) | max abs. error vs full GL (sine) '
          '| max abs. error vs differint L1 (sine) | mean cost per step (1 channel) |')
    print('|---|---|---|---|---|---|')
    for alpha in (0.2327, 0.5, 0.8):
        exact = t ** (1 - alpha) / math.gamma(2 - alpha)
        gl_sine, _ = run('gl', alpha, sine(t))
        l1 = {k: differint.CaputoL1point(alpha, sine, 0.0, t[k], k + 1) for k in (1000, 2500, 5000)}
        for kind in ('gl', 'gl_short', 'oustaloup'):
            ramp, cost = run(kind, alpha, t)
            rel = np.max(np.abs(ramp[200:] - exact[200:]) / exact[200:])
            sine_out, _ = run(kind, alpha, sine(t))
            vs_gl = np.max(np.abs(sine_out[200:] - gl_sine[200:]))
            vs_l1 = max(abs(sine_out[k] - v) for k, v in l1.items())
            print(f'| {alpha} | {kind} | {rel:.2e} | {vs_gl:.2e} | {vs_l1:.2e} | {cost * 1e6:.1f} us |')


if __name__ == '__main__':
    main()
