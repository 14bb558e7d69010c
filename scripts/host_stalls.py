#!/usr/bin/env python3
"""How often this machine takes a CPU away from its most urgent thread (cyclictest style).

    scripts/host_stalls.py [--duration 20] [--busy N] [--period 0.001] [--stall 0.01]

Runs one probe per CPU (delta_node_common.host_stalls: pinned, SCHED_FIFO 90 where permitted,
waking every period) for the duration, optionally with N other processes keeping CPUs busy at
the ordinary policy, and prints per CPU the wake-up lateness histogram, the worst wake-up, the
stalls (wake-ups later than --stall) and the steal time the kernel counted (/proc/stat). A stall
here is the host's: nothing in this machine at a lower priority can hold the probe that long.
"""
import argparse
import multiprocessing
import sys
import time

from delta_description import exit_codes
from delta_node_common.host_stalls import HISTOGRAM_EDGES_US, HostStallProbes


def _busy() -> None:
    while True:
        pass


def steal_ticks() -> int:
    """Steal time of all CPUs so far, in USER_HZ ticks (/proc/stat, field 8 of the cpu line)."""
    with open('/proc/stat') as f:
        return int(f.readline().split()[8])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=20.0, help='s')
    ap.add_argument('--busy', type=int, default=0, help='processes keeping CPUs busy meanwhile (SCHED_OTHER)')
    ap.add_argument('--period', type=float, default=1e-3, help='s between wake-ups')
    ap.add_argument('--stall', type=float, default=0.01, help='a wake-up at least this late (s) is a stall')
    args = ap.parse_args(argv)
    if args.duration <= 0 or args.period <= 0 or args.stall <= 0 or args.busy < 0:
        print('host_stalls: --duration, --period and --stall must be > 0, --busy >= 0', file=sys.stderr)
        return exit_codes.BAD_INPUT
    hogs = [multiprocessing.Process(target=_busy, daemon=True) for _ in range(args.busy)]
    for hog in hogs:
        hog.start()
    try:
        steal0 = steal_ticks()
        with HostStallProbes(period_s=args.period, stall_s=args.stall) as probes:
            # the probes measure; this process only waits for the duration to pass
            time.sleep(args.duration)
        steal = steal_ticks() - steal0
    finally:
        for hog in hogs:
            hog.terminate()
    results = probes.results
    edges = [f'<= {e} us' for e in HISTOGRAM_EDGES_US] + [f'> {HISTOGRAM_EDGES_US[-1]} us']
    print(f'{args.duration:.0f} s, {args.busy} CPU(s) kept busy, a wake-up every {args.period * 1e3:g} ms, '
          f'stall = at least {args.stall * 1e3:g} ms late')
    print('| lateness | ' + ' | '.join(f'CPU {r.cpu}' for r in results) + ' |')
    print('|---|' + '---|' * len(results))
    for i, edge in enumerate(edges):
        if any(r.histogram[i] for r in results):
            print(f'| {edge} | ' + ' | '.join(str(r.histogram[i]) for r in results) + ' |')
    for r in results:
        durations = ', '.join(f'{s.duration_ns / 1e6:.1f}' for s in r.stalls[:12]) + (' ...' if len(r.stalls) > 12 else '')
        print(f'CPU {r.cpu} ({r.policy}): {r.wakeups} wake-ups, worst {r.max_late_ns / 1e6:.2f} ms late; '
              f'{len(r.stalls)} stalls, {r.stalled_ns / 1e6:.0f} ms in all' + (f' (ms: {durations})' if r.stalls else ''))
    print(f'steal time counted by the kernel: {steal * 10} ms over all CPUs (USER_HZ 100)')
    return exit_codes.OK


if __name__ == '__main__':
    sys.exit(main())
