#!/usr/bin/env python3
"""Where a realtime period's time goes: a realtime bringup with the loop's events time-stamped.

    scripts/period_trace.py [--duration 20] [--period 0.001] [--cpus split|loop|none]

Runs ``bringup.py --realtime`` with DELTA_TRACE_DIR set (delta_node_common.period_trace: the plant
and the controller stamp each step of the state -> command path with CLOCK_MONOTONIC) and prints,
per segment of the period, the median, p90, p99 and maximum, and which segments the slowest 1 % of
answers spent their time in. The plant's own statistics of the same run (misses, p99) are printed
beside them.
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

from delta_description.names import CONTROLLER_NODE, PLANT_NODE
from delta_node_common.period_trace import SEGMENTS, TRACE_DIR_ENV, period_segments, trace_misses

REPO = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=20.0, help='s of the run')
    ap.add_argument('--period', type=float, default=1e-3, help='control period, s')
    ap.add_argument('--cpus', choices=('split', 'loop', 'none'), default=None, help="bringup's placement")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'rt.json'
        cmd = [sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--realtime', '--duration', str(args.duration),
               '--period', str(args.period), '--realtime-stats', str(stats)]
        if args.cpus:
            cmd += ['--cpus', args.cpus]
        res = subprocess.run(cmd, env={**os.environ, TRACE_DIR_ENV: tmp}, capture_output=True, text=True)
        if res.returncode != 0 or not stats.exists():
            print(f'period_trace: bringup failed (exit {res.returncode}):\n{res.stderr[-2000:]}', file=sys.stderr)
            return 1
        plant, controller = (np.load(pathlib.Path(tmp) / f'{name}.npy') for name in (PLANT_NODE, CONTROLLER_NODE))
        summary = json.loads(stats.read_text())
    seg = period_segments(plant, controller)
    answer = seg['state sent -> command taken']
    ks, missed = trace_misses(plant, controller)
    print(f'{answer.size} answered periods; the plant counted {summary["deadline_misses"]} of {summary["ticks"]} '
          f'ticks unanswered ({summary.get("unanswered_at_end", 0)} more after the last answer, not judged), '
          f'p99 {summary["latency_p99_s"] * 1e6:.0f} us; from the traces: {int(missed.sum())} of {ks.size} missed')
    if missed.any():
        seconds = np.bincount((ks[missed] * args.period).astype(int))
        print('missed periods per second of the run:', ' '.join(map(str, seconds.tolist())))
    print('| segment | p50 us | p90 us | p99 us | max us | mean in the slowest 1 % of answers, us |')
    print('|---|---|---|---|---|---|')
    slow = answer > np.percentile(answer, 99)
    for name in SEGMENTS:
        x = seg[name][np.isfinite(seg[name])] * 1e6
        tail = f'{np.nanmean(seg[name][slow]) * 1e6:.0f}' if name != 'tick interval' else '-'
        p50, p90, p99 = np.percentile(x, [50, 90, 99])
        print(f'| {name} | {p50:.0f} | {p90:.0f} | {p99:.0f} | {x.max():.0f} | {tail} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
