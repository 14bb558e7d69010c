#!/usr/bin/env python3
"""The compiled FOSMC tick of this tree against another checkout's, in alternated pairs.

    .venv/bin/python benchmarks/tick_ab.py OTHER_CHECKOUT [--pairs 3]

OTHER_CHECKOUT is a git worktree of another commit (``git worktree add /tmp/old COMMIT``); its
packages are put first on PYTHONPATH for its runs (the delta_msgs build and the venv are this
tree's). Each run is a fresh process timing ``law.step`` (median of repeats) after its warm-up.
Prints every pair, then the median ratio (this / other) and its spread.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys

PACKAGES = ('delta_description', 'delta_node_common', 'delta_control', 'delta_sim')
PROBE = r'''
import inspect, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from _timing import median_seconds
from delta_control.laws import FOSMCLaw, TrackingMemory
from delta_control.models import make_model
from delta_description import ikine, load_robot
robot = load_robot()
law = FOSMCLaw(make_model(robot), robot.effort_limit)
memory = TrackingMemory(1e-3, alpha=law.alpha)
q = ikine(robot, [0.01, 0.02, -0.29])
qd, qr, qdr, qddr = np.array([0.1, -0.2, 0.3]), q + 1e-3, np.zeros(3), np.zeros(3)
args = (memory, q, qd, qr, qdr, qddr)
if 'state' in inspect.signature(law.step).parameters:
    args += (law.new_state(),)
law.step(*args)
print(median_seconds(lambda: law.step(*args), repeat=15, number=2000))
'''


def tick_seconds(tree: pathlib.Path | None) -> float:
    env = dict(os.environ)
    if tree is not None:
        env['PYTHONPATH'] = os.pathsep.join(str(tree / 'src' / p) for p in PACKAGES)
    out = subprocess.run([sys.executable, '-c', PROBE, str(pathlib.Path(__file__).parent)], env=env,
                         capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('other', type=pathlib.Path)
    ap.add_argument('--pairs', type=int, default=3)
    args = ap.parse_args(argv)
    ratios = []
    for k in range(args.pairs):
        order = (None, args.other) if k % 2 == 0 else (args.other, None)
        t = {('this' if tree is None else 'other'): tick_seconds(tree) for tree in order}
        ratios.append(t['this'] / t['other'])
        print(f'pair {k + 1}: this {t["this"] * 1e6:.2f} us, other {t["other"] * 1e6:.2f} us, '
              f'ratio {ratios[-1]:.3f}', flush=True)
    print(f'median ratio this / other: {statistics.median(ratios):.3f} (spread {min(ratios):.3f}-{max(ratios):.3f}, '
          f'{args.pairs} alternated pairs)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
