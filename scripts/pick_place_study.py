#!/usr/bin/env python3
"""The pick-and-place study (delta_experiments/pick_place_study.py): every law on the standard
cycle at 50, 75, 90 and 100 % of the time-optimal speed, with and without the paper's payload,
on pybullet and MuJoCo, along the blended leg and the fastest smooth leg; and FOSMC along smooth
legs of several steepnesses (delta_experiments.pick_place_study.SWEEP_*).

    scripts/pick_place_study.py [--out results] [--laws pd,smc,...] [--paths blended,smooth]

Writes OUT/pick_place.md (tables and verdict), OUT/pick_place.json and OUT/pick_place.png.
"""
import argparse
import json
import pathlib
import sys

from delta_experiments import pick_place_study as S
from delta_experiments import provenance


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default='results')
    ap.add_argument('--laws', default='', help='comma-separated laws (default: every installed law)')
    ap.add_argument('--effort-fraction', type=float, default=S.EFFORT_FRACTION,
                    help='the planner plans with this fraction of the effort limit')
    ap.add_argument('--paths', default=','.join(S.STUDY_PATHS), help='comma-separated legs (pick_place.path)')
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    laws = [n for n in args.laws.split(',') if n] or None
    rows = []
    paths = [p for p in args.paths.split(',') if p]
    try:
        cases = S.cases(laws, args.effort_fraction, paths) + (S.sweep_cases(args.effort_fraction)
                                                               if 'smooth' in paths else [])
    except ValueError as exc:
        ap.error(f'--paths: {exc}')
    for case in cases:
        rows.append(S.run_case(case))
        print(f'pick_place_study: {case.path}{"" if case.ratio is None else f" ratio {case.ratio:g}"} {case.engine} {case.scenario} {case.law} speed {case.speed:g}: '
              f'{rows[-1]["max_place_error_mm"]:.3f} mm', file=sys.stderr)
    stamp = provenance.stamp()
    command = 'scripts/pick_place_study.py' + (f' --laws {args.laws}' if args.laws else '') + \
        (f' --effort-fraction {args.effort_fraction:g}' if args.effort_fraction != S.EFFORT_FRACTION else '') + \
        (f' --paths {args.paths}' if tuple(paths) != S.STUDY_PATHS else '')
    text = S.report(rows, command, stamp)
    (out / 'pick_place.md').write_text(text)
    (out / 'pick_place.json').write_text(json.dumps(rows, indent=1, sort_keys=True))
    S.figure(rows, out / 'pick_place.png')
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
