#!/usr/bin/env python3
"""Chattering of the sliding-mode laws: sign vs boundary layer (sat) vs tanh (docs/control.md).

Total variation of the commanded torque, TV = sum_k |tau_{k+1} - tau_k| (N m, summed over the
joints, per second of run), and the joint RMSE, on trajectory 1 (10 s, offline, nominal and
noise scenarios): every installed law with a switching function (SMC and FOSMC, eta = 0.2 N m
and phi = 0.02 rad/s) for each function, and every other law (PD, super-twisting) as it is.

    scripts/chattering.py [--duration 10]
"""
import argparse
import sys

import numpy as np

from delta_sim.offline import run_offline
from delta_control.gains import SWITCHING
from delta_control.law_api import default_gains
from delta_control.law_api import law_names


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=10.0)
    args = ap.parse_args(argv)
    print('| law | switching | scenario | torque total variation (N m/s) | joint RMSE norm (rad) |')
    print('|---|---|---|---|---|')
    for law in law_names():
        switched = 'switching' in default_gains()[law]
        for sw in (SWITCHING if switched else ('–',)):
            for scenario in ('nominal', 'noise'):
                gains = {law: dict(default_gains()[law], switching=sw)} if switched else None
                r = run_offline(law, '1', scenario, args.duration, gains=gains)
                tv = np.sum(np.abs(np.diff(r.tau, axis=0))) / args.duration
                e = r.q - r.reference.q[:len(r.t)]
                rmse = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
                print(f'| {law} | {sw} | {scenario} | {tv:.4g} | {rmse:.3e} |', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
