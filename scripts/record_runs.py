#!/usr/bin/env python3
"""Record one bag per trajectory through the ROS graph (bringup --record), for identification.

    scripts/record_runs.py OUT_DIR [--controller fosmc] [--trajectories 1 2 3] [--duration 10]

Writes OUT_DIR/spiral1, OUT_DIR/spiral2, ... (MCAP bags). Then:
    scripts/identify.py OUT_DIR/spiral1 OUT_DIR/spiral2 OUT_DIR/spiral3 --out-dir OUT_DIR
"""
import argparse
import pathlib
import subprocess
import sys

from delta_control.law_api import DEFAULT_LAW, law_names
from delta_description.names import ENGINES

HERE = pathlib.Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('out_dir')
    ap.add_argument('--controller', default=DEFAULT_LAW, choices=law_names())
    ap.add_argument('--trajectories', nargs='+', default=['1', '2', '3'], choices=['1', '2', '3'])
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--engine', default='pybullet', choices=ENGINES, help="the plant's physics engine")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for traj in args.trajectories:
        bag = out / f'spiral{traj}'
        if bag.exists():
            print(f'record_runs: {bag} exists, skipping', file=sys.stderr)
            continue
        cmd = [sys.executable, str(HERE / 'bringup.py'), '--engine', args.engine, '--controller', args.controller, '--trajectory', traj,
               '--duration', str(args.duration), '--record', str(bag)]
        print('record_runs:', ' '.join(cmd[1:]), file=sys.stderr)
        status = subprocess.call(cmd, stdout=subprocess.DEVNULL)
        if status != 0:
            print(f'record_runs: bringup failed for trajectory {traj} (status {status})', file=sys.stderr)
            return status
    return 0


if __name__ == '__main__':
    sys.exit(main())
