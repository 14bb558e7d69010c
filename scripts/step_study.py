#!/usr/bin/env python3
"""The physics step study (delta_experiments/step_study.py): each law x spiral x {nominal,
disturbance} at 1-16 physics substeps per control period on pybullet and MuJoCo, against a
converged MuJoCo RK4 reference.

    scripts/step_study.py [--out results] [--duration 10] [--workers N]

Writes OUT/step_study.md (the report), OUT/step_study.json (the default step's relative error
per case and row: the error bars of Tables 3 and 4) and OUT/step_study_worst.json.
"""
import argparse
import json
import pathlib
import sys
import time

from delta_experiments import step_study as S
from delta_ident.executors import make_executor


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default='results')
    ap.add_argument('--duration', type=float, default=10.0, help='s of each run')
    ap.add_argument('--workers', type=int)
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = S.step_cases(args.duration)
    t0 = time.monotonic()
    with make_executor('process', args.workers, None) as (ex, n):
        print(f'step_study: {len(cases)} runs on {n} worker(s)', file=sys.stderr)
        futures = [ex.submit(S.run_step_case, c) for c in cases]
        results = [f.result() for f in futures]
    wall = time.monotonic() - t0
    dev = S.deviations(results)
    text = S.report(dev, wall, len(cases), args.duration, n)
    (out / 'step_study.md').write_text(text)
    S.write_error_bars(dev, out / 'step_study.json')
    (out / 'step_study_worst.json').write_text(json.dumps(S.summary_of(dev), indent=1, sort_keys=True))
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
