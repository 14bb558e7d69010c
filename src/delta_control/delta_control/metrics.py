r"""Tracking metrics of the paper's Eq. 32-35, defined exactly.

Samples k = 0..N-1 on the control grid t_k = k h. Inputs: the true joint
state (q, q_dot) and platform state (p, p_dot) at t_k, the reference at t_k,
and the torque applied over [t_k, t_{k+1}).

* ``rmse_joint[i]`` (Eq. 32) = sqrt(mean_k (q_i - q_d,i)^2), rad;
* ``rmse_position[j]`` (Eq. 32), j in x, y, z = sqrt(mean_k (p_j - p_d,j)^2), m
  (``*_mm`` in mm, the paper's unit);
* ``rms_torque[i]`` (Eq. 33) = sqrt(mean_k tau_i^2), N m;
* ``individual_norm[i]`` (Eq. 34) = sqrt(mean_k (e_i^2 + e_dot_i^2)) with the joint
  error in rad and its rate in rad/s;
* ``global_norm`` (Eq. 35) = sqrt(mean_k sum_j (x~_j^2 + x~dot_j^2)) over the
  three axes, with the position error and its rate in SI (m, m/s) and, as
  ``global_norm_mm``, in mm and mm/s (the paper's figures are consistent with
  the latter).

The paper leaves open which velocity error enters Eq. 34-35; here it is the
true velocity minus the reference velocity (not a differentiated signal).
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Metrics:
    rmse_joint: tuple           # rad, per joint
    rmse_position: tuple        # m, x y z
    rms_torque: tuple           # N m, per joint
    individual_norm: tuple      # per joint (rad, rad/s)
    global_norm: float          # (m, m/s)
    samples: int

    @property
    def rmse_position_mm(self) -> tuple:
        return tuple(1e3 * v for v in self.rmse_position)

    @property
    def global_norm_mm(self) -> float:
        return self._global_norm_mm

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d['rmse_position_mm'] = list(self.rmse_position_mm)
        d['global_norm_mm'] = self.global_norm_mm
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def tracking_metrics(q, qd, q_d, qd_d, p, pd, p_d, pd_d, tau) -> Metrics:
    """Eq. 32-35 from arrays of shape (N, 3) (SI units)."""
    arrays = [np.asarray(x, dtype=float) for x in (q, qd, q_d, qd_d, p, pd, p_d, pd_d, tau)]
    n = arrays[0].shape[0]
    for a in arrays:
        if a.shape != (n, 3):
            raise ValueError(f'every signal must have shape ({n}, 3), got {a.shape}')
        if not np.all(np.isfinite(a)):
            raise ValueError('signals hold NaN or inf')
    if n == 0:
        raise ValueError('no samples')
    q, qd, q_d, qd_d, p, pd, p_d, pd_d, tau = arrays
    e, ed = q - q_d, qd - qd_d
    x, xd = p - p_d, pd - pd_d
    rms = lambda a: tuple(float(v) for v in np.sqrt(np.mean(a ** 2, axis=0)))
    m = Metrics(rmse_joint=rms(e), rmse_position=rms(x), rms_torque=rms(tau),
                individual_norm=tuple(float(v) for v in np.sqrt(np.mean(e ** 2 + ed ** 2, axis=0))),
                global_norm=float(np.sqrt(np.mean(np.sum(x ** 2 + xd ** 2, axis=1)))), samples=n)
    object.__setattr__(m, '_global_norm_mm',
                       float(np.sqrt(np.mean(np.sum((1e3 * x) ** 2 + (1e3 * xd) ** 2, axis=1)))))
    return m


def format_table(m: Metrics, title: str = '') -> str:
    """A plain-text table, SI plus the paper's mm figures."""
    rows = [('RMSE theta (rad)', m.rmse_joint), ('RMSE x y z (mm)', m.rmse_position_mm),
            ('RMS tau (N m)', m.rms_torque), ('individual norm', m.individual_norm)]
    out = [title] if title else []
    for name, vals in rows:
        out.append(f'  {name:<18}' + ''.join(f'{v:>13.4e}' for v in vals))
    out.append(f'  {"global norm":<18}{m.global_norm:>13.4e}  (SI)   {m.global_norm_mm:.4f} (mm, mm/s)')
    out.append(f'  samples: {m.samples}')
    return '\n'.join(out)
