r"""Online Caputo fractional derivatives of order alpha in (0, 1), one update per step.

Definition (the paper's Eq. 21):

.. math::  {}^C D^\alpha e(t) = \frac{1}{\Gamma(1-\alpha)}\int_0^t (t-s)^{-\alpha}\,\dot e(s)\,ds

Caputo equals Riemann-Liouville applied to :math:`e(t) - e(0)`, which is how
both operators here impose the initial-value correction: they differentiate
the deviation from the first sample.

* :class:`GrunwaldLetnikov`: the reference. Full memory (or a fixed short
  memory), :math:`D^\alpha f(t_k) \approx h^{-\alpha}\sum_{j=0}^{k} w_j f(t_{k-j})`
  with :math:`w_0 = 1`, :math:`w_j = w_{j-1}(1 - (\alpha+1)/j)`. First-order
  accurate, O(k) work per step.
* :class:`Oustaloup`: O(1) per step. Oustaloup's recursive approximation of
  :math:`s^\alpha` on :math:`[\omega_b, \omega_h]` with 2N+1 zero/pole pairs,
  each first-order section discretised by the bilinear (Tustin) transform and
  run as a cascade (no state-space realisation: a single high-order transfer
  function of such a filter is numerically useless, and ``zpk2ss`` overflows).

Both return the pair :math:`(D^\alpha e, D^{\alpha+1} e)`, where
:math:`D^{\alpha+1}e := \frac{d}{dt}D^\alpha e` is the term that the time
derivative of the sliding surface contains; it is the backward difference of
the fractional term itself, so that the discrete :math:`\dot s` is consistent
with the discrete s. Inputs and outputs are arrays of shape (n,) (one value
per joint). The state lives in the object; its ``reset`` clears it.
"""
from __future__ import annotations

import math

import numpy as np


def _check_alpha(alpha: float) -> float:
    alpha = float(alpha)
    if not (0.0 < alpha < 1.0):
        raise ValueError(f'fractional order alpha must be in (0, 1), got {alpha}')
    return alpha


def gl_weights(alpha: float, n: int) -> np.ndarray:
    """Grünwald-Letnikov weights w_0..w_{n-1} of order alpha."""
    w = np.empty(n)
    w[0] = 1.0
    j = np.arange(1, n)
    w[1:] = np.cumprod(1.0 - (alpha + 1.0) / j)
    return w


class GrunwaldLetnikov:
    """Caputo D^alpha by Grünwald-Letnikov with full or short memory.

    alpha: order in (0, 1); period: sample time h (s); width: signal width n;
    memory: number of past samples kept (None: all, up to ``capacity``).
    Cost per step O(min(k, memory)) multiply-adds per channel.
    """

    def __init__(self, alpha: float, period: float, width: int = 3, memory: int | None = None,
                 capacity: int = 200_000):
        self.alpha = _check_alpha(alpha)
        if not period > 0:
            raise ValueError(f'period must be > 0 s, got {period}')
        self.period = float(period)
        self.width = int(width)
        self.memory = None if memory is None else int(memory)
        if self.memory is not None and self.memory < 1:
            raise ValueError('memory must be >= 1 sample')
        self.capacity = int(capacity if self.memory is None else self.memory)
        self._w = gl_weights(self.alpha, self.capacity + 1)
        self._scale = self.period ** -self.alpha
        self.reset()

    def reset(self) -> None:
        self._hist = np.zeros((self.capacity + 1, self.width))  # newest first via index arithmetic
        self._k = 0
        self._e0 = None
        self._last = np.zeros(self.width)

    @property
    def history(self) -> np.ndarray:
        """The samples e(t_0..t_k) kept (oldest first), shape (k+1, n)."""
        n = min(self._k, self.capacity + 1)
        idx = (self._k - 1 - np.arange(n)[::-1]) % (self.capacity + 1)
        return self._hist[idx] + (0.0 if self._e0 is None else self._e0)

    def update(self, e) -> tuple[np.ndarray, np.ndarray]:
        e = np.asarray(e, dtype=float)
        if self._e0 is None:
            self._e0 = e.copy()
        slot = self._k % (self.capacity + 1)
        self._hist[slot] = e - self._e0
        self._k += 1
        n = min(self._k, self.capacity + 1)
        idx = (self._k - 1 - np.arange(n)) % (self.capacity + 1)   # newest first
        y = self._scale * (self._w[:n] @ self._hist[idx])
        dy = (y - self._last) / self.period if self._k > 1 else np.zeros(self.width)
        self._last = y
        return y, dy

    def with_alpha(self, alpha: float) -> 'GrunwaldLetnikov':
        """A new operator of another order that has seen the same history (for run-time changes)."""
        other = GrunwaldLetnikov(alpha, self.period, self.width, self.memory, self.capacity)
        for e in self.history:
            other.update(e)
        return other


def oustaloup_zpk(alpha: float, wb: float, wh: float, order: int):
    """Zeros, poles (rad/s, as positive corner frequencies) and gain of Oustaloup's s^alpha."""
    k = np.arange(-order, order + 1)
    n = 2 * order + 1
    zeros = wb * (wh / wb) ** ((k + order + 0.5 * (1 - alpha)) / n)
    poles = wb * (wh / wb) ** ((k + order + 0.5 * (1 + alpha)) / n)
    return zeros, poles, wh ** alpha


class Oustaloup:
    """Caputo D^alpha by a discretised Oustaloup filter: O(1) work per step.

    s^alpha ~ K prod_k (s + w_z,k)/(s + w_p,k) on [wb, wh] rad/s (defaults
    1e-4..2e3 rad/s at 1 kHz, wh below 0.65 x Nyquist at slower rates; order
    N = 9, i.e. 19 sections). Each section is
    discretised by Tustin with prewarping at its own corner frequency; the
    cascade runs in modal form (one first-order state per pole) on e - e(0).
    """

    def __init__(self, alpha: float, period: float, width: int = 3, wb: float = 1e-4,
                 wh: float | None = None, order: int = 9):
        self.alpha = _check_alpha(alpha)
        self.period = float(period)
        if not period > 0:
            raise ValueError(f'period must be > 0 s, got {period}')
        if wh is None:   # 2e3 rad/s at 1 kHz; kept below 0.65 of Nyquist at slower rates
            wh = min(2e3, 0.65 * math.pi / period)
        if not (0 < wb < wh < math.pi / period):
            raise ValueError(f'need 0 < wb < wh < pi/period = {math.pi / period:.1f} rad/s')
        self.width = int(width)
        self.wb, self.wh, self.order = float(wb), float(wh), int(order)
        zeros, poles, gain = oustaloup_zpk(self.alpha, wb, wh, order)
        h = self.period
        # section (s + z)/(s + p) -> (b0 + b1 q^-1)/(1 + a1 q^-1) with s = c (1 - q^-1)/(1 + q^-1)
        c = 2.0 / h
        self._b0 = (c + zeros) / (c + poles)
        self._b1 = (zeros - c) / (c + poles)
        self._a1 = (poles - c) / (c + poles)
        self._gain = gain

        # The cascade in modal (partial-fraction) form: with distinct poles p_k = -a1_k,
        #   H(q) = prod_k (b0_k + b1_k q^-1)/(1 + a1_k q^-1) = c0 + sum_k r_k / (1 - p_k q^-1),
        #   c0 = prod_k b1_k/a1_k (q^-1 -> inf),  r_k = prod_j (b0_j + b1_j/p_k) / prod_{j!=k} (1 + a1_j/p_k),
        # so a step is x = p x + u, y = c0 u + r.x: two array operations and a dot product
        # instead of a section-by-section pass (Oustaloup's poles and zeros interlace, so the
        # residues share a sign and nothing cancels; tested against scipy's sosfilt of the sections).
        p = -self._a1
        num = self._b0[None, :] + self._b1[None, :] / p[:, None]        # (k, j): b0_j + b1_j / p_k
        den = 1.0 + self._a1[None, :] / p[:, None]
        np.fill_diagonal(den, 1.0)
        self._r = np.prod(num, axis=1) / np.prod(den, axis=1)
        self._c0 = float(np.prod(self._b1 / self._a1))
        self._p_flat = p
        self.reset()

    def reset(self) -> None:
        # all state in arrays, updated in place: delta_control.kernel runs the same update compiled
        self._x = np.zeros((self._b0.shape[0], self.width))   # one state per pole and channel
        self._e0 = np.zeros(self.width)                       # e at the first update (Caputo)
        self._last = np.zeros(self.width)                     # the previous output
        self._steps = np.zeros(1, dtype=np.int64)             # updates so far

    def modal_state(self) -> tuple:
        """The arrays and constants :func:`delta_control.kernel.fosmc_tick` (every law's compiled tick) updates in place:
        (states, e(0), last output, steps, poles, residues, c0, gain, period)."""
        return (self._x, self._e0, self._last, self._steps, self._p_flat, self._r, self._c0, self._gain,
                self.period)

    def update(self, e) -> tuple[np.ndarray, np.ndarray]:
        """(D^alpha e, D^(alpha+1) e) after this step of e (width,): the filter's one source,
        ``tick_core.oustaloup_step``, compiled (``kernel.oustaloup_step``)."""
        from .kernel import oustaloup_step
        e = np.ascontiguousarray(e, dtype=float)
        if e.shape != (self.width,):
            raise ValueError(f'e must have shape ({self.width},), got {e.shape}')
        frac, dfrac = np.empty(self.width), np.empty(self.width)
        oustaloup_step(e, *self.modal_state(), frac, dfrac)
        return frac, dfrac


OPERATORS = {'gl': GrunwaldLetnikov, 'oustaloup': Oustaloup}


def make_operator(kind: str, alpha: float, period: float, width: int = 3, **options):
    """'gl' (full-memory reference), 'gl_short' (memory=1000) or 'oustaloup'."""
    if kind == 'gl_short':
        return GrunwaldLetnikov(alpha, period, width, memory=options.pop('memory', 1000), **options)
    if kind not in OPERATORS:
        raise ValueError(f'unknown fractional operator {kind!r}; valid: gl, gl_short, oustaloup')
    return OPERATORS[kind](alpha, period, width, **options)
