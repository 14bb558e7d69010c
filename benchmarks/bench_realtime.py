"""Real-time mode at 1 kHz and 500 Hz beside its floor, in alternated pairs, quiet and busy.

The floor (benchmarks/floor_loop.py): a JointState on a 1 kHz rclpy timer answered by a
Float64MultiArray from a second process, with the stack's QoS and middleware profile, the
ticker and the echo on CPUs of their own (realtime_matrix.FLOOR_CPUS): what the middleware and
Python cost with no physics and no control. The
stack: ``bringup.py --realtime`` with its defaults. Each figure is the median of
$BENCH_REALTIME_PAIRS (default 8) alternated floor/stack pairs of $BENCH_REALTIME_S s runs
(default 20) at 1 kHz, quiet and with one CPU kept busy by another process, and
$BENCH_REALTIME_500_PAIRS (default 3) quiet ones at 500 Hz, with its spread (lowest-highest)
(benchmarks/realtime_matrix.py, which also compares the CPU placements and SCHED_FIFO).
Reported: the share of periods left unanswered (deadline misses) and the state-to-command
latency p99, each as the median of the per-pair ratios to the floor (goals at 1 kHz, quiet and
busy: misses <= 2x, p99 <= 1.5x), and at 1 kHz busy against quiet as the two loads' medians'
ratio (goal <= 1.2x, judged over at least 8 pairs; the per-round ratios beside it); beside each,
the share of CPU time the host took meanwhile (steal).
"""
import os
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from realtime_matrix import load_effect, measure, summarize  # noqa: E402

MISS_GOAL, P99_GOAL = 2.0, 1.5
BUSY_GOAL = 1.2         # with one CPU busy, misses and p99 against the quiet figures (the medians)
BUSY_PAIRS = 8          # busy against quiet is judged over at least this many alternated pairs


def _spread(s: dict, digits: int, unit: str = '') -> str:
    return f'{s["median"]:.{digits}f}{unit} ({s["low"]:.{digits}f}-{s["high"]:.{digits}f})'


def rows(period: float, loads, pairs: int, duration: float) -> list[dict]:
    data = measure({'stack': []}, loads, pairs, duration, period, log=lambda *a, **k: print(*a, file=sys.stderr, **k))
    return table(data, period, loads, pairs, duration)


def table(data: dict, period: float, loads, pairs: int, duration: float) -> list[dict]:
    """The bench rows of realtime_matrix runs of the floor and 'stack'."""
    summary = summarize(data)
    rate = f'{1 / period:.0f} Hz'
    goals = period == 1e-3
    out = []
    for kind in loads:
        f, s = summary[f'{kind} | floor'], summary[f'{kind} | stack']
        where = f'{rate}, {kind}, {pairs} pairs of {duration:.0f} s'
        miss, p99 = s['unanswered_ratio']['median'], s['p99_ratio']['median']
        out += [
            dict(name=f'realtime {where}: runs completed', value=float(s['completed']), unit='(1 = yes)',
                 target='' if s['completed'] else 'a run failed (plant diverged or bringup error)', ok=s['completed']),
            dict(name=f'floor {where}: periods unanswered', value=f['unanswered_pct']['median'], unit='%',
                 target=f'spread {_spread(f["unanswered_pct"], 1, " %")}; p99 {_spread(f["p99_ms"], 2, " ms")}; '
                        f'host steal {_spread(f["steal_pct"], 1, " %")}', ok=None),
            dict(name=f'stack {where}: periods unanswered', value=s['unanswered_pct']['median'], unit='%',
                 target=f'{_spread(s["unanswered_ratio"], 2, "x")} the floor' + (f' (<= {MISS_GOAL}x)' if goals else ''),
                 ok=miss <= MISS_GOAL if goals else None),
            dict(name=f'stack {where}: latency p99', value=s['p99_ms']['median'] * 1e3, unit='us',
                 target=f'{_spread(s["p99_ratio"], 2, "x")} the floor' + (f' (<= {P99_GOAL}x)' if goals else '')
                        + f'; host steal {_spread(s["steal_pct"], 1, " %")}', ok=p99 <= P99_GOAL if goals else None),
        ]
    if goals and {'quiet', 'busy'} <= set(loads):
        effect = load_effect(data)['stack']
        judged = effect['rounds'] >= BUSY_PAIRS
        for key, label in (('unanswered', 'periods unanswered'), ('p99', 'latency p99')):
            medians, r = effect[f'{key}_medians_ratio'], effect[f'{key}_ratio']
            # judged by the two loads' medians: with few misses the per-round ratio is one of two small
            # counts and moves with the hour (docs/performance.md, "Real-time scheduling")
            more = (f'; busy missed more in {effect["rounds_busy_worse"]} of {effect["rounds"]}'
                    if key == 'unanswered' else '')
            out.append(dict(name=f'stack {rate}, {pairs} rounds: {label}, busy / quiet (the two loads\' medians)',
                            value=medians, unit='x',
                            target=f'<= {BUSY_GOAL}x' + ('' if judged else f' (judged with >= {BUSY_PAIRS} pairs)')
                                   + f'; per round {_spread(r, 2, "x")}{more}',
                            ok=medians <= BUSY_GOAL if judged else None))
    return out


def run():
    duration = float(os.environ.get('BENCH_REALTIME_S', '20'))
    pairs = int(os.environ.get('BENCH_REALTIME_PAIRS', str(BUSY_PAIRS)))
    pairs_500 = int(os.environ.get('BENCH_REALTIME_500_PAIRS', '3'))
    return rows(1e-3, ('quiet', 'busy'), pairs, duration) + rows(2e-3, ('quiet',), pairs_500, duration)
