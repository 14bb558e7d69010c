#!/usr/bin/env python3
"""The hardware study (delta_experiments/hardware_study.py): every law on spiral 1 and the
pick-and-place cycle through the fieldbus beside the direct plant, and the drives' units.

    scripts/hardware_study.py [--out results] [--laws pd,smc,...] [--repeats 3]

Writes OUT/hardware.md and OUT/hardware.json. Realtime runs: keep the machine otherwise idle.
"""
import argparse
import json
import pathlib
import sys

from delta_experiments import hardware_study as S
from delta_experiments import provenance


def main(argv=None) -> int:
    from delta_control.law_api import law_names
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default='results')
    ap.add_argument('--laws', default='', help='comma-separated laws (default: every installed law)')
    ap.add_argument('--repeats', type=int, default=3, help='alternated direct/bus pairs of FOSMC on spiral 1')
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    laws = [n for n in args.laws.split(',') if n] or list(law_names())
    rows = []
    for case in S.cases(laws, args.repeats):
        rows.append(S.run_case(case))
        r = rows[-1]
        print(f'hardware_study: {case}: {r.get("global_norm_mm", r.get("error"))}', file=sys.stderr, flush=True)
    command = 'scripts/hardware_study.py' + (f' --laws {args.laws}' if args.laws else '') + \
        (f' --repeats {args.repeats}' if args.repeats != 3 else '')
    text = S.report(rows, command, provenance.stamp(cpus=True))
    (out / 'hardware.md').write_text(text)
    (out / 'hardware.json').write_text(json.dumps(rows, indent=1, sort_keys=True))
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
