#!/usr/bin/env python3
"""Recorded runs checked message by message, optionally with one CPU kept busy.

    scripts/record_check.py [--runs 10] [--duration 2] [--load] [--out results/recording.md]


Runs ``bringup.py --record`` ``--runs`` times (alternately without and with ``--markers``),
each for ``--duration`` s of sim time. A run passes when bringup exits 0 (its own check:
the bag holds as many messages per topic as the publishers say they sent) and the bag, read
back, holds every joint state, command, controller state and clock message of the run and
the robot description (delta_ident.completeness). One line per run; exit 1 if any failed.
"""
from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
BUSY_LOOP = 'while True:\n    pass\n'


def check_run(folder: pathlib.Path, markers: bool, duration: float) -> tuple[int, list[str], dict]:
    """One recorded bringup run: (bringup's exit status, what the bag lacks, messages per topic)."""
    from delta_ident.bags import BagError, read_bag
    from delta_ident.completeness import lockstep_run_gaps
    bag = folder / 'bag'
    cmd = [sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--duration', str(duration), '--record', str(bag)]
    if markers:
        cmd.append('--markers')
    proc = subprocess.run(cmd, capture_output=True, text=True)
    try:
        data = read_bag(bag)
    except BagError as exc:
        return proc.returncode, [str(exc)], {}
    problems = lockstep_run_gaps(data)
    if proc.returncode != 0:
        problems.insert(0, 'bringup: ' + ' | '.join(proc.stderr.strip().splitlines()[-3:]))
    return proc.returncode, problems, {t: len(d.messages) for t, d in data.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=10)
    ap.add_argument('--duration', type=float, default=2.0, help='s of sim time per run')
    ap.add_argument('--load', action='store_true', help='keep one CPU busy with another process meanwhile')
    ap.add_argument('--out', type=pathlib.Path, help='also write the lines as a Markdown report here')
    args = ap.parse_args(argv)
    lines: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)
        lines.append(line)
    load = subprocess.Popen([sys.executable, '-c', BUSY_LOOP]) if args.load else None
    failed = 0
    try:
        for run in range(args.runs):
            markers = run % 2 == 1
            t0 = time.monotonic()
            with tempfile.TemporaryDirectory(prefix='delta_record_check_') as tmp:
                status, problems, counts = check_run(pathlib.Path(tmp), markers, args.duration)
            failed += bool(problems)
            shown = ', '.join(f'{t} {n}' for t, n in sorted(counts.items()))
            say(f'record_check: run {run + 1} ({"with" if markers else "without"} markers, '
                f'{"one CPU busy" if load else "quiet"}): {"FAILED" if problems else "complete"} in '
                f'{time.monotonic() - t0:.0f} s; exit {status}; {shown}')
            for line in problems:
                say(f'record_check:   {line}')
    finally:
        if load is not None:
            load.kill()
    say(f'record_check: {args.runs - failed} of {args.runs} recordings complete')
    if args.out:
        from delta_experiments.provenance import commit as provenance_commit
        commit = provenance_commit(REPO)
        command = 'scripts/record_check.py ' + ' '.join(argv if argv is not None else sys.argv[1:])
        args.out.write_text(f'# Recorded runs checked message by message\n\n`{command}` on commit {commit}, '
                            f'{time.strftime("%Y-%m-%d")}: each run is `bringup.py --duration {args.duration} '
                            '--record DIR` (every second run with `--markers`); a run is complete when bringup '
                            'exits 0 (the bag holds as many messages per topic as the publishers sent) and the '
                            'bag, read back, holds every joint state, command, controller state and clock '
                            'message of the run and the robot description (delta_ident/completeness.py).\n\n'
                            '```\n' + '\n'.join(lines) + '\n```\n')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
