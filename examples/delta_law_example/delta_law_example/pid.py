r"""Computed-torque PID: the PD law of the stack with an integral of the joint error.

.. math:: \tau = M(\ddot\theta_d - K_d\dot e - K_p e - K_i \textstyle\int e\,dt) + C\dot\theta + G,
          \qquad e = \theta - \theta_d

With exact M, C, G the error obeys :math:`\dddot e + K_d\ddot e + K_p\dot e + K_i e = \dot d`
per joint (d: the matched disturbance as an acceleration), so a constant disturbance leaves no
steady-state error (PD keeps :math:`d/K_p`); stable for :math:`K_d K_p > K_i` (Routh-Hurwitz).
The integral is the law's own state (one row of 3, rad s), integrated with the control period
and reset when the law becomes active. Plain Python: no compiled tick (the stack runs it through
``step_reference``; the offline runner through its per-object loop).
"""
from __future__ import annotations

import numpy as np

from delta_control.gains import Gain
from delta_control.laws import ComputedTorqueLaw
from delta_control.tick_core import E, EDOT, FRAC, SATURATED, TAU, TAU_RAW, S


def pid_output(gains, switching, boundary, effort_limit, period, M, C, GF, q, qd, q_d, qd_d, qdd_d, frac, dfrac,
               state, out):
    """The law function (delta_control.law_api.LAW_SIGNATURE). gains rows: Kp, Kd, Ki; state row 0: int e dt."""
    e = np.asarray(q) - np.asarray(q_d)
    edot = np.asarray(qd) - np.asarray(qd_d)
    state[0] += period * e                                  # the integral includes this sample
    a = np.asarray(qdd_d) - gains[1] * edot - gains[0] * e - gains[2] * state[0]
    tau = np.asarray(M).reshape(3, 3) @ a + np.asarray(C).reshape(3, 3) @ np.asarray(qd) + np.asarray(GF)
    out[E], out[EDOT] = e, edot
    out[S] = edot + gains[0] / gains[1] * e                 # a surface to report, as PD's
    out[FRAC] = 0.0
    out[TAU_RAW] = tau
    out[TAU] = np.clip(tau, -effort_limit, effort_limit)
    out[SATURATED] = np.abs(tau) > effort_limit


class PIDLaw(ComputedTorqueLaw):
    """Computed-torque PID (module docstring). kp (1/s^2), kd (1/s), ki (1/s^3)."""

    name = 'pid'
    gains = (Gain('kp', 81.6718, '1/s^2', 'position gain K_p', search=(1.0, 400.0)),
             Gain('kd', 27.2603, '1/s', 'velocity gain K_d', open_low=True, search=(1.0, 60.0)),
             Gain('ki', 100.0, '1/s^3', 'integral gain K_i (stable for K_d K_p > K_i)', search=(0.0, 1000.0)))
    state_rows = 1
    colour = 'tab:orange'
    law_output = staticmethod(pid_output)
