#!/usr/bin/env python3
"""The fault report: inject every fault of delta_experiments.faults into real processes and print the table.

    scripts/faults.py [--out results/faults.md]
"""
import argparse
import pathlib
import sys
import time

from delta_experiments.faults import all_faults, report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', help='also write the Markdown table here')
    args = ap.parse_args(argv)
    rows = []
    t0 = time.monotonic()
    for fault in all_faults():
        row = fault()
        rows.append(row)
        print(f'[faults] {"ok    " if row.ok else "FAILED"} {row.fault}', file=sys.stderr, flush=True)
    text = report(rows) + f'\n\n{sum(r.ok for r in rows)} of {len(rows)} faults handled as expected ' \
                          f'({time.monotonic() - t0:.0f} s; `scripts/faults.py`).\n'
    print(text)
    if args.out:
        pathlib.Path(args.out).write_text('# Fault report\n\n' + text)
    return 0 if all(r.ok for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
