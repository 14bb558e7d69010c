#!/usr/bin/env python3
"""Bad input at scale: every input of every node fuzzed, parameters through the real services, the
bag readers on damaged bags, and the recorder killed at random instants; writes the reports.

    scripts/fuzz.py [--budget 10000] [--seed 0] [--bag-cases 2] [--kills 100] [--disk-fulls 10]
                    [--bringup-kills 10] [--out results/fuzz.md] [--crash-out results/crash.md]

Every figure comes from the run itself. Exit 1 when any property broke (the reports list which,
with the seed that replays it); 0 otherwise. ``make fuzz`` runs it at the defaults.
"""
import argparse
import pathlib
import sys
import time

from delta_experiments import bag_fuzz, crash, fuzz, provenance

REPO = pathlib.Path(__file__).resolve().parents[1]
PARTS = ('messages', 'bags', 'crash')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--budget', type=int, default=10_000, help='messages per input')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--bag-cases', type=int, default=2, help='damaged bags of each kind, each into every reader')
    ap.add_argument('--kills', type=int, default=100, help='recorders killed with SIGKILL')
    ap.add_argument('--disk-fulls', type=int, default=10, help='recorders under a random file-size limit')
    ap.add_argument('--bringup-kills', type=int, default=10, help='bringup --record runs killed with SIGKILL')
    ap.add_argument('--parts', nargs='+', choices=PARTS, default=list(PARTS), help='what to run (default: all)')
    ap.add_argument('--out', type=pathlib.Path, help='write the fuzzing report here (results/fuzz.md)')
    ap.add_argument('--crash-out', type=pathlib.Path, help='write the crash-consistency report here (results/crash.md)')
    args = ap.parse_args(argv)
    stamp = provenance.stamp(REPO)
    command = 'scripts/fuzz.py ' + ' '.join(sys.argv[1:] if argv is None else argv)
    t0 = time.monotonic()
    results = fuzz.fuzz(args.budget, args.seed) if 'messages' in args.parts else []
    cases = bag_fuzz.fuzz_readers(args.bag_cases, args.seed) if 'bags' in args.parts and args.bag_cases else []
    text = (fuzz.report(results, command.strip(), stamp) if results else '') + '\n' + (
        bag_fuzz.report(cases, command.strip(), stamp) if cases else '')
    crashes = (crash.recorder_cases(args.kills, args.disk_fulls, args.seed)
               + crash.bringup_cases(args.bringup_kills, args.seed)) if 'crash' in args.parts else []
    crash_text = crash.report(crashes, command.strip(), stamp) if crashes else ''
    print(text + '\n' + crash_text)
    print(f'fuzz: {time.monotonic() - t0:.0f} s', file=sys.stderr)
    if args.out and text.strip():
        args.out.write_text(text)
    if args.crash_out and crash_text:
        args.crash_out.write_text(crash_text)
    broken = fuzz.failures(results) + [c for c in cases if not c.ok] + [c for c in crashes if not c.ok]
    return 1 if broken else 0


if __name__ == '__main__':
    sys.exit(main())
