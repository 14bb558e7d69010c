r"""Bumpless re-activation: the reference re-synced to the robot, then blended back to the plan.

When a controller is re-activated mid-run the plan has moved on while the robot was held (the
plant's brakes), so the tracking error is whatever distance the reference travelled: a law
would answer it with a torque step up to its saturation. Instead, at the first tick after
re-activation (time :math:`t_a`, state :math:`q_a, \dot q_a`, reference
:math:`q_r, \dot q_r, \ddot q_r`) the law tracks

.. math::

    q_d(t) = q_r(t) + \delta(t), \qquad
    \delta(t) = \delta_0 H_0(s) + \dot\delta_0 T H_1(s), \qquad s = (t - t_a) / T \in [0, 1],

with :math:`\delta_0 = q_a - q_r(t_a)`, :math:`\dot\delta_0 = \dot q_a - \dot q_r(t_a)` and the
quintic Hermite basis :math:`H_0 = 1 - 10 s^3 + 15 s^4 - 6 s^5`,
:math:`H_1 = s - 6 s^3 + 8 s^4 - 3 s^5` (:math:`H_0(0) = 1`, :math:`H_1'(0) = 1`, every other
value and first and second derivative zero at both ends). So at :math:`t_a` the error and its
rate are exactly zero and :math:`\ddot q_d = \ddot q_r`; with the law's memory restarted at zero
error, every sliding surface and PD term is zero and the first torque is the model's
computed torque :math:`M(q_a)\ddot q_r + C(q_a, \dot q_a)\dot q_a + G(q_a)`. After :math:`T`
(``resync_time``) the offset is gone, with continuous velocity and acceleration, and the law
tracks the plan itself.
"""
from __future__ import annotations

import numpy as np


def hermite(s: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(H0, H0', H0'') and (H1, H1', H1'') at s in [0, 1] (derivatives with respect to s)."""
    s2, s3 = s * s, s * s * s
    h0 = (1 - 10 * s3 + 15 * s3 * s - 6 * s3 * s2, -30 * s2 + 60 * s3 - 30 * s2 * s2, -60 * s + 180 * s2 - 120 * s3)
    h1 = (s - 6 * s3 + 8 * s3 * s - 3 * s3 * s2, 1 - 18 * s2 + 32 * s3 - 15 * s2 * s2, -36 * s + 96 * s2 - 60 * s3)
    return h0, h1


class ReferenceResync:
    """The offset of the module docstring: :meth:`ReferenceResync.start` at the first tick after re-activation,
    :meth:`ReferenceResync.apply` at every tick (a no-op when no blend is under way). Times in ns, angles in rad."""

    def __init__(self, duration_s: float = 0.5):
        self.duration_s = float(duration_s)
        self.start_ns: int | None = None
        self.d0 = self.dd0 = np.zeros(3)

    @property
    def active(self) -> bool:
        return self.start_ns is not None

    def start(self, t_ns: int, q, qd, q_r, qd_r) -> None:
        self.start_ns = t_ns
        self.d0 = np.asarray(q, float) - np.asarray(q_r, float)
        self.dd0 = np.asarray(qd, float) - np.asarray(qd_r, float)

    def apply(self, t_ns: int, q_r, qd_r, qdd_r):
        """The reference to track at ``t_ns``: (q_d, qd_d, qdd_d)."""
        if self.start_ns is None:
            return q_r, qd_r, qdd_r
        T = self.duration_s
        s = (t_ns - self.start_ns) * 1e-9 / T if T > 0 else 1.0
        if s >= 1.0:
            self.start_ns = None
            return q_r, qd_r, qdd_r
        s = max(s, 0.0)
        (h0, h0d, h0dd), (h1, h1d, h1dd) = hermite(s)
        d0, dd0 = self.d0, self.dd0
        return (q_r + d0 * h0 + dd0 * (T * h1), qd_r + d0 * (h0d / T) + dd0 * h1d,
                qdd_r + d0 * (h0dd / (T * T)) + dd0 * (h1dd / T))
