#!/usr/bin/env python3
"""Rebuild a complete bag from the folder of a recording that did not end cleanly.

    scripts/recover_bag.py BAG_FOLDER NEW_BAG [--storage mcap|sqlite3]

A recorder killed by SIGKILL (or a power loss) leaves its folder without
metadata.yaml; delta_recorder puts what it recorded on disk every second, so
the folder still holds all but the last second. This reads every complete
MCAP record (or committed sqlite3 row) and writes them into NEW_BAG, which
every tool of the stack then reads. A record whose bytes were damaged (it does
not parse) is skipped and said so. BAG_FOLDER is not changed.
"""
import argparse
import sys

from delta_description import exit_codes
from delta_ident.bags import BagError, recover_bag


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bag')
    ap.add_argument('out')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    args = ap.parse_args(argv)
    try:
        recovery = recover_bag(args.bag, args.out, args.storage)
    except (BagError, OSError) as exc:
        print(f'recover_bag: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    counts = recovery.counts
    if recovery.damaged:     # flipped or overwritten bytes, not a kill: say where, keep the rest
        where, offset, why = recovery.damaged[0]
        at = f' at byte {offset}' if offset >= 0 else ''       # -1: found by what the others lack
        print(f'recover_bag: skipped {len(recovery.damaged)} damaged record(s); the first in {where}{at}: {why}',
              file=sys.stderr)
    total = sum(counts.values())
    if not total:           # a storage file holding no complete message (killed before its first flush)
        print(f'recover_bag: {args.bag} holds no complete message ({args.out} is an empty bag)', file=sys.stderr)
        return exit_codes.BAD_INPUT
    print(f'recover_bag: {total} messages into {args.out}: ' + ', '.join(f'{t} {n}' for t, n in counts.items()))
    return exit_codes.OK


if __name__ == '__main__':
    sys.exit(main())
