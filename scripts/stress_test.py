#!/usr/bin/env python3
"""The developers' check before they stop (``make test-stress``): the whole suite, from a fresh
clone in a private (0700) folder, while another process keeps one CPU busy, several times in a
row. Every run must pass.

    scripts/stress_test.py [--runs 3] [--no-load] [--keep]

Then, under the same load, ten recorded two-second runs, each bag checked message by message
(``scripts/record_check.py``). Clones the committed HEAD of this checkout (what CI would see), so commit first. The first run
also builds the clone's environment (``make test`` does that itself). Prints one line per run
(exit status, wall time) and exits non-zero if any run failed.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
BUSY_LOOP = 'while True:\n    pass\n'
# what the ROS wheels' bootstrapper set for *this* venv's interpreter: the clone's venv must set its own
# (a child that inherits them loads this checkout's ROS libraries, and skips its own re-exec)
INHERITED = ('LD_LIBRARY_PATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE', 'VIRTUAL_ENV', 'PYTHONPATH', 'AMENT_PREFIX_PATH')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=3, help='consecutive runs of the suite (default 3)')
    ap.add_argument('--no-load', action='store_true', help='no load generator (the quiet-machine check)')
    ap.add_argument('--keep', action='store_true', help='keep the clone afterwards')
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error('--runs must be at least 1')
    root = pathlib.Path(tempfile.mkdtemp(prefix='delta_stress_'))      # mkdtemp makes it 0700
    clone = root / 'delta'
    subprocess.run(['git', 'clone', '-q', str(REPO), str(clone)], check=True)
    head = subprocess.run(['git', '-C', str(clone), 'rev-parse', '--short', 'HEAD'], capture_output=True,
                          text=True, check=True).stdout.strip()
    print(f'stress: {args.runs} runs of make test in {clone} (mode {oct(root.stat().st_mode & 0o777)}, '
          f'uid {os.geteuid()}, commit {head}), load: {"none" if args.no_load else "one CPU busy"}', flush=True)
    load = None if args.no_load else subprocess.Popen([sys.executable, '-c', BUSY_LOOP])
    results = []
    try:
        for run in range(1, args.runs + 1):
            t0 = time.monotonic()
            log = root / f'run{run}.log'
            with open(log, 'wb') as fh:
                env = {k: v for k, v in os.environ.items() if k not in INHERITED}
                code = subprocess.run(['make', 'test'], cwd=clone, env=env, stdout=fh,
                                      stderr=subprocess.STDOUT).returncode
            elapsed = time.monotonic() - t0
            summary = next((line for line in reversed(log.read_text(errors='replace').splitlines())
                            if ' passed' in line or ' failed' in line or 'error' in line.lower()), '')
            results.append(code)
            print(f'stress: run {run}: exit {code} in {elapsed:.0f} s: {summary.strip("= ")}  ({log})', flush=True)
        # recordings under the same load: ten two-second runs, with and without markers, every
        # message of each run in its bag (scripts/record_check.py)
        env = {k: v for k, v in os.environ.items() if k not in INHERITED}
        code = subprocess.run([str(clone / '.venv' / 'bin' / 'python'), 'scripts/record_check.py', '--runs', '10'],
                              cwd=clone, env=env).returncode
        results.append(code)
        print(f'stress: recordings: exit {code}', flush=True)
    finally:
        if load is not None:
            load.kill()
            load.wait()
        if not args.keep and all(c == 0 for c in results):
            shutil.rmtree(root, ignore_errors=True)
    failed = sum(c != 0 for c in results)
    print(f'stress: {len(results) - failed}/{len(results)} runs passed' + ('' if failed else ' (clone removed)'))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
