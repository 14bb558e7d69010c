"""Replay regression: feed the joint states and the reference a run recorded to a controller core
and compare its torques with the ones the run commanded (no ROS: the controller node runs the
same :class:`~delta_control.core.ControllerCore`).

States are taken in stamp order, once each (as the lockstep controller answers them); state k is
answered with the reference sample of grid index k. With the same controller, gains and model
as the recording the torques are identical; with another law or gain set, the difference is
what that change would have commanded on the same inputs (open loop: the plant did not react
to the replayed torques).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from delta_description import DeltaRobot

from .core import ControllerCore


@dataclasses.dataclass(frozen=True)
class Replay:
    t: np.ndarray            # (n,) state stamps, s
    recorded: np.ndarray     # (n, 3) torque the run commanded, N m
    replayed: np.ndarray     # (n, 3) torque of the replayed controller, N m

    @property
    def difference(self) -> np.ndarray:
        return self.replayed - self.recorded

    def table(self) -> str:
        """Per joint: ``max |difference|``, RMS difference, RMS recorded torque (N m), as Markdown."""
        d = self.difference
        rows = ['| joint | max abs difference (N m) | RMS difference (N m) | RMS recorded (N m) |', '|---|---|---|---|']
        for j in range(3):
            rows.append(f'| {j + 1} | {np.max(np.abs(d[:, j])):.3e} | {np.sqrt(np.mean(d[:, j] ** 2)):.3e} | '
                        f'{np.sqrt(np.mean(self.recorded[:, j] ** 2)):.3e} |')
        return '\n'.join(rows)


def replay(robot: DeltaRobot, period: float, states, reference, recorded, controller_type: str,
           gains: dict | None = None, model=None) -> Replay:
    """``states``: (t_ns, q, qd) arrays as the controller received them; ``reference``: a chunks
    Series of the reference; ``recorded``: {t_ns: commanded torque} of the run (ControllerState).
    Compares on the states that have both a reference sample and a recorded answer."""
    t_ns, q, qd = states
    order = np.argsort(t_ns, kind='stable')
    period_ns = int(round(period * 1e9))
    ref_index = {int(t) // period_ns: i for i, t in enumerate(reference.t_ns)}
    core = ControllerCore(robot, period, controller_type, gains=gains, model=model)
    t_out, rec_out, rep_out = [], [], []
    seen = set()
    for i in order:
        stamp = int(t_ns[i])
        if stamp in seen:
            continue                 # a resent state is answered once
        seen.add(stamp)
        k = stamp // period_ns
        if k not in ref_index or stamp not in recorded:
            continue
        r = ref_index[k]
        out = core.compute(q[i], qd[i], reference['joint_position'][r], reference['joint_velocity'][r],
                           reference['joint_acceleration'][r])
        t_out.append(stamp * 1e-9)
        rec_out.append(recorded[stamp])
        rep_out.append(out.tau)
    if not t_out:
        raise ValueError('no recorded state has both a reference sample and a recorded answer')
    return Replay(np.array(t_out), np.array(rec_out, dtype=float), np.array(rep_out, dtype=float))
