#!/usr/bin/env python3
"""Tune the control laws' gains by PSO on trajectory 1 with the offline runner (the paper's Table 2).

    scripts/tune_gains.py [--controllers LAW ...] [--particles 12] [--iterations 10] [--out gains.yaml]
                          [--scheduler tcp://host:8786]

Every installed law whose gains table gives search bounds (``Gain.search``) can be tuned; the
default is all of them.

The cost is documented in delta_ident/tuning.py. Writes a gains file that
``bringup.py --gains-file`` and the controller's ``gains_file`` parameter use.
"""
import argparse
import sys
import time

from delta_description.names import ENGINES

from delta_ident.tuning import search_space, tunable_laws, tune, write_gains_file


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--controllers', nargs='+', default=tunable_laws(), choices=tunable_laws(),
                    help='default: every installed law with search bounds')
    ap.add_argument('--particles', type=int, default=12)
    ap.add_argument('--iterations', type=int, default=10)
    ap.add_argument('--duration', type=float, default=10.0, help='s of trajectory 1 per evaluation')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--workers', type=int, help='local worker processes (default: one per core)')
    ap.add_argument('--scheduler', help='Dask scheduler address: evaluate on that cluster')
    ap.add_argument('--out', default='gains.yaml')
    ap.add_argument('--engine', default='pybullet', choices=ENGINES, help="the plant's physics engine")
    args = ap.parse_args(argv)
    results = []
    print('| controller | gains | cost (tuned) | cost (defaults) | evaluations | wall (s) |')
    print('|---|---|---|---|---|---|')
    for c in args.controllers:
        t0 = time.monotonic()
        r = tune(c, args.particles, args.iterations, args.seed, args.duration, workers=args.workers,
                 scheduler=args.scheduler, progress=sys.stderr.isatty(), engine=args.engine)
        results.append(r)
        shown = ', '.join(f'{k} = {r.gains[k]:.4g}' for k in search_space(c))
        print(f'| {c} | {shown} | {r.cost:.4e} | {r.default_cost:.4e} | {r.pso.evaluations} | '
              f'{time.monotonic() - t0:.0f} |', flush=True)
    write_gains_file(args.out, results)
    print(f'wrote {args.out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
