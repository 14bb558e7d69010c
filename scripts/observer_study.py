#!/usr/bin/env python3
"""Realtime runs with and without a ROS user's observers, in alternated pairs, busy and quiet.

    .venv/bin/python scripts/observer_study.py [--pairs 5] [--duration 30] [--every 2]
        [--loads busy quiet] [--json results/observers.json] [--report results/observers.md]

Observers: every ``--every`` s a new participant, in turn ``ros2 topic echo --once
/joint_states``, a graph query and a parameter read (delta_experiments.observers). Per load the
report gives, with and without: periods unanswered, worst latency, watchdog trips, brake episodes
and the longest gap in commands at the plant, and the age of every echo's first sample
(delta_experiments.observer_study).
"""
import argparse
import json
import pathlib
import sys

from delta_experiments import observer_study, provenance

REPO = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--pairs', type=int, default=5)
    ap.add_argument('--duration', type=float, default=30.0, help='s per run')
    ap.add_argument('--every', type=float, default=2.0, help='s between observers')
    ap.add_argument('--loads', nargs='+', default=list(observer_study.LOADS), choices=observer_study.LOADS)
    ap.add_argument('--json', type=pathlib.Path, help='write the runs and the summary here')
    ap.add_argument('--report', type=pathlib.Path, help='write the Markdown report here')
    args = ap.parse_args(argv)
    if args.pairs < 1 or not args.duration > 0 or not args.every > 0:
        ap.error('--pairs must be >= 1, --duration and --every > 0')
    stamp = provenance.stamp(REPO)
    data = observer_study.measure(args.pairs, args.duration, args.loads, args.every,
                                  log=lambda line, **k: print(line, file=sys.stderr, **k))
    summary = observer_study.summarize(data)
    command = (f'scripts/observer_study.py --pairs {args.pairs} --duration {args.duration:g} --every {args.every:g} '
               f'--loads {" ".join(args.loads)}')
    text = observer_study.report(data, summary, command, stamp)
    print(text)
    if args.json:
        args.json.write_text(json.dumps({'data': data, 'summary': summary, 'stamp': stamp}, indent=1))
    if args.report:
        args.report.write_text(text + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
