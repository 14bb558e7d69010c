#!/usr/bin/env python3
"""The whole stack of this tree against another checkout's, in alternated pairs of bringup runs.

    .venv/bin/python benchmarks/stack_ab.py OTHER_CHECKOUT [--pairs 3] [--realtime] [--duration S]
           [--this-args "..."] [--other-args "..."] [--load]

OTHER_CHECKOUT may be ``.`` (this tree) to compare bringup options instead (``--this-args
"--rt-priority 50" --other-args "--rt-priority 0"``); ``--load`` keeps one CPU busy with
another process meanwhile.

OTHER_CHECKOUT is a git worktree of another commit (``git worktree add /tmp/old COMMIT``); its
packages go first on PYTHONPATH for its runs (its nodes inherit it); the venv and the delta_msgs
build are this tree's. Lockstep: control steps per second of wall clock; realtime: the share of
plant periods unanswered and the latency p99 (the plant's own statistics, ``--realtime-stats``).
Prints every run, then per figure the median ratio this / other and its spread over the pairs.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from realtime_matrix import load, unanswered  # noqa: E402

PACKAGES = ('delta_description', 'delta_node_common', 'delta_control', 'delta_sim', 'delta_ident', 'delta_viz',
            'delta_bringup', 'delta_experiments')
HERE = pathlib.Path(__file__).resolve().parents[1]


def run(tree: pathlib.Path, realtime: bool, duration: float, extra: list[str]) -> dict:
    env = dict(os.environ)
    if tree != HERE:
        env['PYTHONPATH'] = os.pathsep.join(str(tree / 'src' / p) for p in PACKAGES)
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'stats.json'
        cmd = [sys.executable, str(tree / 'scripts' / 'bringup.py'), '--duration', str(duration), *extra]
        if realtime:
            cmd += ['--realtime', '--realtime-stats', str(stats)]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=duration * 10 + 300)
        if out.returncode != 0:
            raise RuntimeError(f'{tree}: bringup exited {out.returncode}: {out.stderr.strip().splitlines()[-3:]}')
        if realtime:
            s = json.loads(stats.read_text())
            return {'unanswered %': unanswered(s),
                    'p99 ms': 1e3 * s['latency_p99_s']}
        rate = float(re.search(r'control steps per second of wall clock: (\d+)', out.stdout).group(1))
        return {'steps/s': rate}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('other', type=pathlib.Path)
    ap.add_argument('--pairs', type=int, default=3)
    ap.add_argument('--realtime', action='store_true')
    ap.add_argument('--duration', type=float, default=10.0, help='s of sim time per run')
    ap.add_argument('--this-args', default='', help="bringup options of this tree's runs")
    ap.add_argument('--other-args', default='', help="bringup options of the other's runs")
    ap.add_argument('--load', action='store_true', help='keep one CPU busy with another process meanwhile')
    args = ap.parse_args(argv)
    sides = {'this': (HERE, args.this_args.split()), 'other': (args.other.resolve(), args.other_args.split())}
    ratios: dict[str, list[float]] = {}
    with load('busy' if args.load else 'quiet'):
        pairs = [run_pair(sides, k, args) for k in range(args.pairs)]
    for this, other in pairs:
        for key in this:
            ratios.setdefault(key, []).append(this[key] / other[key] if other[key] else float('nan'))
    for key, r in ratios.items():
        print(f'{key}: median ratio this / other {statistics.median(r):.3f} (spread {min(r):.3f}-{max(r):.3f}, '
              f'{args.pairs} alternated pairs{", one CPU busy" if args.load else ""})')
    return 0


def run_pair(sides: dict, k: int, args) -> tuple[dict, dict]:
    """Pair k: this then the other (the other way round for odd k); both runs' figures."""
    order = ('this', 'other') if k % 2 == 0 else ('other', 'this')
    got = {side: run(sides[side][0], args.realtime, args.duration, sides[side][1]) for side in order}
    this, other = got['this'], got['other']
    print(f'pair {k + 1}: this ' + ', '.join(f'{key} {v:.4g}' for key, v in this.items())
          + '; other ' + ', '.join(f'{key} {v:.4g}' for key, v in other.items()), flush=True)
    return this, other


if __name__ == '__main__':
    sys.exit(main())
