"""Caputo operators against analytic fractional derivatives, each other and differint."""
import math

import numpy as np
import pytest

from delta_control.fractional import GrunwaldLetnikov, Oustaloup, gl_weights, make_operator

H = 1e-3


def run(op, f):
    out = np.array([op.update(np.atleast_1d(v))[0] for v in f])
    return out[:, 0]


@pytest.mark.parametrize('alpha', [0.1, 0.2327, 0.5, 0.8])
@pytest.mark.parametrize('power', [1, 2])
def test_against_power_functions(alpha, power):
    # Caputo D^alpha t^p = Gamma(p+1)/Gamma(p+1-alpha) t^(p-alpha)
    t = np.arange(0, 2.0 + H / 2, H)
    exact = math.gamma(power + 1) / math.gamma(power + 1 - alpha) * t ** (power - alpha)
    for kind, tol in [('gl', 3e-3), ('oustaloup', 5e-3)]:  # GL is O(h): ~2e-3 at h = 1 ms
        got = run(make_operator(kind, alpha, H, 1), t ** power)
        rel = np.max(np.abs(got[200:] - exact[200:]) / exact[200:])
        assert rel < tol, (kind, rel)


def test_caputo_initial_value_correction():
    # a constant has zero Caputo derivative (Riemann-Liouville would not)
    for kind in ('gl', 'oustaloup'):
        got = run(make_operator(kind, 0.4, H, 1), np.full(500, 3.7))
        assert np.max(np.abs(got)) < 1e-12


def test_gl_first_order_convergence():
    alpha, T = 0.3, 1.0
    exact = T ** (1 - alpha) / math.gamma(2 - alpha)
    errs = []
    for h in (4e-3, 2e-3, 1e-3):
        t = np.arange(0, T + h / 2, h)
        errs.append(abs(run(GrunwaldLetnikov(alpha, h, 1), t)[-1] - exact))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2))        # O(h)


def test_against_differint_caputo_l1_and_each_other():
    """differint's Caputo L1 scheme is an independent discretisation of the same operator."""
    differint = pytest.importorskip('differint.differint')
    alpha = 0.2327
    f = lambda x: 0.003 + 0.01 * np.sin(2 * x)        # non-zero start: the Caputo correction matters
    t = np.arange(0, 5.0 + H / 2, H)
    gl = run(GrunwaldLetnikov(alpha, H, 1), f(t))
    ous = run(Oustaloup(alpha, H, 1), f(t))
    assert np.max(np.abs(ous - gl)[500:]) < 5e-5      # O(1) filter vs full-memory reference
    for k in (1000, 2500, 5000):
        ref = differint.CaputoL1point(alpha, f, 0.0, t[k], k + 1)
        assert abs(gl[k] - ref) < 2e-5 and abs(ous[k] - ref) < 5e-5


def test_second_term_is_derivative_of_first():
    alpha = 0.5
    t = np.arange(0, 1.0 + H / 2, H)
    op = make_operator('oustaloup', alpha, H, 1)
    pairs = [op.update([v ** 2]) for v in t]
    y = np.array([p[0][0] for p in pairs])
    dy = np.array([p[1][0] for p in pairs])
    # D^(alpha+1) t^2 = d/dt [2/Gamma(3-alpha) t^(2-alpha)] = 2(2-alpha)/Gamma(3-alpha) t^(1-alpha)
    exact = 2 * (2 - alpha) / math.gamma(3 - alpha) * t ** (1 - alpha)
    assert np.max(np.abs(dy[100:] - exact[100:]) / exact[100:]) < 1e-2
    assert np.allclose(dy[1:], np.diff(y) / H)


def test_gl_alpha_change_replays_history():
    f = np.sin(np.arange(300) * H)
    a = GrunwaldLetnikov(0.3, H, 1)
    run(a, f)
    b = a.with_alpha(0.6)
    fresh = GrunwaldLetnikov(0.6, H, 1)
    run(fresh, f)
    assert np.allclose(b.update([0.5])[0], fresh.update([0.5])[0], atol=1e-14)


def test_gl_weights_recursion():
    w = gl_weights(0.5, 5)
    binom = [(-1) ** j * math.gamma(1.5) / (math.gamma(j + 1) * math.gamma(1.5 - j)) for j in range(5)]
    assert np.allclose(w, binom, atol=1e-15)


@pytest.mark.parametrize('alpha', [0.0, 1.0, -0.1, 1.5, float('nan')])
def test_alpha_outside_open_interval_is_refused(alpha):
    for kind in ('gl', 'oustaloup'):
        with pytest.raises(ValueError, match='alpha'):
            make_operator(kind, alpha, H, 3)


def test_unknown_operator_lists_valid_ones():
    with pytest.raises(ValueError, match='oustaloup'):
        make_operator('fancy', 0.5, H)


@pytest.mark.parametrize('alpha', [0.05, 0.2327, 0.5, 0.95])
def test_oustaloup_modal_form_equals_the_cascade_of_its_sections(alpha):
    """The filter runs as a sum of first-order modes; scipy's sosfilt runs the same Tustin
    sections one after the other (a second method, independent code)."""
    from scipy.signal import sosfilt
    op = Oustaloup(alpha, H, 2)
    rng = np.random.default_rng(7)
    e = np.cumsum(rng.normal(size=(4000, 2)), axis=0) * 1e-3 + 0.01
    y = np.array([op.update(row)[0] for row in e])
    zeros = np.zeros_like(op._b0)
    sos = np.column_stack([op._b0, op._b1, zeros, np.ones_like(zeros), op._a1, zeros])
    ref = op._gain * sosfilt(sos, e - e[0], axis=0)
    assert np.max(np.abs(y - ref)) < 1e-10 * max(1.0, np.max(np.abs(ref)))
