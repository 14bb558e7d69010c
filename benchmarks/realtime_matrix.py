#!/usr/bin/env python3
"""Realtime beside its floor, quiet and with one CPU kept busy, for any set of bringup options,
in alternated rounds: the figures docs/performance.md and results/realtime.md quote.

    .venv/bin/python benchmarks/realtime_matrix.py [--rounds 3] [--duration 20] [--period 1e-3]
        [--placements split loop none] [--priorities 50 0] [--loads quiet busy]
        [--json results/realtime.json] [--report results/realtime.md] [--figure results/realtime_latency.png]

A round runs, under each load, the floor (benchmarks/floor_loop.py) and then every configuration
(a CPU placement and a SCHED_FIFO priority of ``bringup.py --realtime``); odd rounds run the
configurations in the reverse order, so that a drift of the host over the hour falls on both
sides. "busy": another process spins on one CPU meanwhile (``while True: pass``, unpinned: the
scheduler places it), as any other program on the machine would. Per configuration and load:
the median over the rounds of the share of periods unanswered and of the latency p99, with their
spread (lowest-highest), and the median of the per-round ratios to the floor of the same round.
The latency histograms (cyclictest style, 10 us bins) of the rounds are summed per configuration.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile

from delta_experiments.observer_study import busy_cpu
from delta_node_common.host_stalls import cpu_times, steal_share
from delta_sim.latency import missed_share

REPO = pathlib.Path(__file__).resolve().parents[1]
FLOOR = REPO / 'benchmarks' / 'floor_loop.py'
LOADS = ('quiet', 'busy')


# one CPU kept busy by another process for a block ('busy'; 'quiet': nothing): the study's own
load = busy_cpu


def stack(period: float, duration: float, options: list[str]) -> dict:
    """One ``bringup.py --realtime`` run: the plant's realtime statistics (--realtime-stats)."""
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'rt.json'
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--realtime', '--period',
                              str(period), '--duration', str(duration), '--realtime-stats', str(stats), *options],
                             capture_output=True, text=True, timeout=duration * 5 + 180)
        if not stats.exists():
            raise RuntimeError(f'no realtime statistics (bringup {" ".join(options)} exit {res.returncode}):\n'
                               f'{res.stderr[-2000:]}')
        return dict(json.loads(stats.read_text()), completed=res.returncode == 0)


# the floor's placement, fixed so that it does not move with the stack's default: the ticker on a
# CPU of its own, the echo on the other (the fastest place for a two-process loop on this host)
FLOOR_CPUS = 'split'


def floor(period: float, duration: float) -> dict:
    """The floor loop, the ticker and the echo placed by FLOOR_CPUS."""
    from delta_bringup.processes import ProcessGroup, cpu_plan, reserve_domain_id
    plan = cpu_plan(FLOOR_CPUS)
    with tempfile.TemporaryDirectory() as tmp, reserve_domain_id() as domain:
        stats = pathlib.Path(tmp) / 'floor.json'
        group = ProcessGroup(domain, tmp)
        try:
            group.start('echo', [sys.executable, str(FLOOR), 'echo'], cpus=plan.controller)
            ticker = group.start('ticker', [sys.executable, str(FLOOR), 'ticker', str(period), str(duration),
                                            str(stats)], cpus=plan.plant)
            ticker.popen.wait(timeout=duration * 5 + 180)
        finally:
            group.stop_all()
        if not stats.exists():
            raise RuntimeError(f'no floor statistics:\n{ticker.log_tail()}')
        return dict(json.loads(stats.read_text()), completed=True)


def unanswered(stats: dict) -> float:
    """The share of periods left unanswered, % (delta_sim.latency.missed_share)."""
    return 100.0 * missed_share(stats)


def configurations(placements, priorities) -> dict[str, list[str]]:
    """Name -> bringup options, e.g. 'split, FIFO 50' -> ['--cpus', 'split', '--rt-priority', '50']."""
    return {f'{cpus}, ' + (f'FIFO {prio}' if prio else 'no FIFO'): ['--cpus', cpus, '--rt-priority', str(prio)]
            for cpus in placements for prio in priorities}


def measure(configs: dict[str, list[str]], loads=LOADS, rounds: int = 3, duration: float = 20.0,
            period: float = 1e-3, log=print) -> dict:
    """{'runs': [{'round', 'load', 'name', 'stats'}...]}: the floor (name 'floor') and every
    configuration under every load, ``rounds`` times, the order reversed in odd rounds."""
    runs = []
    for k in range(rounds):
        names = list(configs) if k % 2 == 0 else list(configs)[::-1]
        for kind in loads:
            with load(kind):
                for name in ['floor', *names]:
                    before = cpu_times()
                    stats = floor(period, duration) if name == 'floor' else stack(period, duration, configs[name])
                    # the host's own noise over the run: CPU time the hypervisor took (start-up included)
                    stats['host_steal_pct'] = 100.0 * steal_share(before, cpu_times())
                    runs.append({'round': k, 'load': kind, 'name': name, 'stats': stats})
                    log(f'round {k + 1}, {kind}, {name}: {unanswered(stats):.1f} % unanswered, '
                        f'p99 {stats["latency_p99_s"] * 1e3:.2f} ms, host steal {stats["host_steal_pct"]:.1f} %'
                        + ('' if stats['completed'] else ' (FAILED)'), flush=True)
    return {'runs': runs, 'rounds': rounds, 'duration_s': duration, 'period_s': period, 'configurations': configs,
            'loads': list(loads)}


def _spread(values: list[float]) -> dict:
    return {'median': statistics.median(values), 'low': min(values), 'high': max(values), 'values': values}


def summarize(data: dict) -> dict:
    """Per (load, name): medians and spreads of unanswered % and p99 (ms), and of the ratios to the
    floor of the same round and load; the summed histogram."""
    by = {}
    for run in data['runs']:
        by.setdefault((run['load'], run['name']), {})[run['round']] = run['stats']
    out = {}
    for (kind, name), rounds in by.items():
        floors = by[(kind, 'floor')]
        common = sorted(set(rounds) & set(floors))
        row = {'unanswered_pct': _spread([unanswered(rounds[k]) for k in common]),
               'p99_ms': _spread([rounds[k]['latency_p99_s'] * 1e3 for k in common]),
               'steal_pct': _spread([rounds[k].get('host_steal_pct', float('nan')) for k in common]),
               'completed': all(rounds[k]['completed'] for k in common)}
        if name != 'floor':
            row['unanswered_ratio'] = _spread([unanswered(rounds[k]) / unanswered(floors[k])
                                               if unanswered(floors[k]) else float('inf') for k in common])
            row['p99_ratio'] = _spread([rounds[k]['latency_p99_s'] / floors[k]['latency_p99_s'] for k in common])
        hist: dict[int, int] = {}
        for k in common:
            for edge, n in rounds[k].get('latency_histogram', {}).get('counts', {}).items():
                hist[int(edge)] = hist.get(int(edge), 0) + n
        row['histogram_us'] = dict(sorted(hist.items()))
        out[f'{kind} | {name}'] = row
    return out


def load_effect(data: dict) -> dict:
    """Per configuration (the floor included), busy against quiet: each round's busy figure over the
    same round's quiet one (misses and p99; median and spread), the two loads' medians over each
    other, and in how many rounds busy missed more. A few tenths of a percent is tens of periods in a
    20 s run: the per-round ratio then spreads widely while the medians of the two loads may agree."""
    by: dict[tuple[str, str], dict[int, dict]] = {}
    for run in data['runs']:
        by.setdefault((run['name'], run['load']), {})[run['round']] = run['stats']
    out = {}
    for name in dict.fromkeys(run['name'] for run in data['runs']):
        quiet, busy = by.get((name, 'quiet')), by.get((name, 'busy'))
        if not quiet or not busy:
            continue
        common = sorted(set(quiet) & set(busy))
        q = [unanswered(quiet[k]) for k in common]
        b = [unanswered(busy[k]) for k in common]
        q99 = [quiet[k]['latency_p99_s'] for k in common]
        b99 = [busy[k]['latency_p99_s'] for k in common]
        out[name] = {'unanswered_ratio': _spread(_ratios(b, q)), 'p99_ratio': _spread(_ratios(b99, q99)),
                     'unanswered_medians_ratio': _ratios([statistics.median(b)], [statistics.median(q)])[0],
                     'p99_medians_ratio': _ratios([statistics.median(b99)], [statistics.median(q99)])[0],
                     'rounds_busy_worse': sum(bk > qk for bk, qk in zip(b, q)), 'rounds': len(common)}
    return out


def _ratios(over: list[float], under: list[float]) -> list[float]:
    """over / under per pair; 0 / 0 is 1 (no difference), n / 0 infinite."""
    return [o / u if u else (1.0 if o == 0 else float('inf')) for o, u in zip(over, under)]


def winners(summary: dict, loads=LOADS) -> dict[str, str]:
    """Per load, the configuration with the fewest periods unanswered at the median."""
    out = {}
    for kind in loads:
        rows = {key.split(' | ')[1]: row for key, row in summary.items()
                if key.startswith(f'{kind} | ') and not key.endswith('| floor')}
        out[kind] = min(rows, key=lambda n: rows[n]['unanswered_pct']['median'])
    return out


def best(summary: dict, loads=LOADS) -> str:
    """The configuration whose worst median share of periods unanswered, over the loads, is the
    lowest: the one that wins under every load when there is one."""
    names = {key.split(' | ')[1] for key in summary if not key.endswith('| floor')}
    return min(sorted(names), key=lambda n: max(summary[f'{kind} | {n}']['unanswered_pct']['median'] for kind in loads))


def _fmt(s: dict, digits: int = 1, unit: str = '') -> str:
    return f'{s["median"]:.{digits}f}{unit} ({s["low"]:.{digits}f}-{s["high"]:.{digits}f})'


def report(data: dict, summary: dict, command: str, stamp: str) -> str:
    lines = [f'# Realtime at {1 / data["period_s"]:.0f} Hz: CPU placement and SCHED_FIFO, quiet and with one CPU busy',
             '', f'Generated by `{command}` ({stamp}). {data["rounds"]} rounds of {data["duration_s"]:.0f} s runs; '
             'in each round and load the floor (`benchmarks/floor_loop.py`: the middleware\'s trivial loop, no '
             f'physics, no control; placed `{FLOOR_CPUS}`) and then every configuration, the order reversed in odd rounds. "busy": another '
             'process spins on one CPU meanwhile. Figures: median over the rounds (lowest-highest); ratios: the '
             'median of each round\'s figure over the floor of the same round. "host steal": the share of the '
             'machine\'s CPU time the hypervisor took during the run (/proc/stat), the hour\'s own noise.', '']
    for kind in data['loads']:
        lines += [f'## {kind}', '', '| configuration | periods unanswered | × floor | latency p99 | × floor | host steal |',
                  '|---|---|---|---|---|---|']
        for key, row in summary.items():
            if not key.startswith(f'{kind} | '):
                continue
            name = key.split(' | ')[1]
            ratios = (('–', '–') if name == 'floor' else
                      (_fmt(row['unanswered_ratio'], 2, '×'), _fmt(row['p99_ratio'], 2, '×')))
            lines.append(f'| {name}{"" if row["completed"] else " (a run failed)"} | {_fmt(row["unanswered_pct"], 1, " %")} '
                         f'| {ratios[0]} | {_fmt(row["p99_ms"], 2, " ms")} | {ratios[1]} | {_fmt(row["steal_pct"], 1, " %")} |')
        lines.append('')
    effect = load_effect(data)
    if effect:
        lines += ['## busy against quiet', '', 'Per round: the busy run\'s figure over the quiet run\'s of the same round, '
                  'median (lowest-highest); medians: the busy runs\' median over the quiet runs\'.', '',
                  '| configuration | periods unanswered, per round | the same, medians | rounds busy missed more '
                  '| latency p99, per round |', '|---|---|---|---|---|']
        for name, row in effect.items():
            lines.append(f'| {name} | {_fmt(row["unanswered_ratio"], 2, "×")} | {row["unanswered_medians_ratio"]:.2f}× '
                         f'| {row["rounds_busy_worse"]} of {row["rounds"]} | {_fmt(row["p99_ratio"], 2, "×")} |')
        lines.append('')
    winner, per_load = best(summary, data['loads']), winners(summary, data['loads'])
    worst = max(summary[f'{kind} | {winner}']['unanswered_pct']['median'] for kind in data['loads'])
    if len(set(per_load.values())) == 1:
        verdict = f'**{winner}** has the fewest periods unanswered at the median under every load.'
    else:
        verdict = ('No one configuration wins under every load (' + ', '.join(
            f'{kind}: {name}' for kind, name in per_load.items()) + f'); **{winner}** has the lowest worst case '
            f'({worst:.1f} % unanswered at the median under its worse load).')
    lines += ['## Verdict', '', verdict, '']
    return '\n'.join(lines)


def figure(summary: dict, loads, path: pathlib.Path, names: list[str]) -> None:
    """Latency histograms (counts per 10 us, log scale) of the floor and ``names`` under each load."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(loads), figsize=(6 * len(loads), 4), sharey=True, squeeze=False)
    for ax, kind in zip(axes[0], loads):
        for name in ['floor', *names]:
            row = summary.get(f'{kind} | {name}')
            if not row or not row['histogram_us']:
                continue
            edges = sorted(row['histogram_us'])
            ax.step([e / 1e3 for e in edges], [row['histogram_us'][e] for e in edges], where='post', label=name)
        ax.set_yscale('log')
        ax.set_xscale('log')
        ax.set_xlabel('state-to-command latency, ms')
        ax.set_title(kind)
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel('answers per 10 µs bin')
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--duration', type=float, default=20.0, help='s per run')
    ap.add_argument('--period', type=float, default=1e-3, help='s')
    ap.add_argument('--placements', nargs='+', default=['split', 'loop', 'none'])
    ap.add_argument('--priorities', nargs='+', type=int, default=[50, 0], help='SCHED_FIFO priorities (0: off)')
    ap.add_argument('--loads', nargs='+', default=list(LOADS), choices=LOADS)
    ap.add_argument('--json', type=pathlib.Path, help='write every run and the summary here')
    ap.add_argument('--report', type=pathlib.Path, help='write the markdown report here')
    ap.add_argument('--figure', type=pathlib.Path, help='write the latency histograms here (PNG)')
    args = ap.parse_args(argv)
    if args.rounds < 3:
        print('realtime_matrix: --rounds must be at least 3 (a ratio on this host needs 3 pairs)', file=sys.stderr)
        return 2
    configs = configurations(args.placements, args.priorities)
    data = measure(configs, args.loads, args.rounds, args.duration, args.period)
    summary = summarize(data)
    from delta_experiments.provenance import stamp as provenance_stamp
    stamp = provenance_stamp(REPO, cpus=True)
    command = 'benchmarks/realtime_matrix.py ' + ' '.join(argv if argv is not None else sys.argv[1:])
    text = report(data, summary, command.strip(), stamp)
    print(text)
    if args.json:
        args.json.write_text(json.dumps({'summary': summary, 'load_effect': load_effect(data), **data, 'stamp': stamp},
                                        indent=1) + '\n')
    if args.report:
        args.report.write_text(text)
    if args.figure:
        figure(summary, args.loads, args.figure, list(configs))
    return 0


if __name__ == '__main__':
    sys.exit(main())
