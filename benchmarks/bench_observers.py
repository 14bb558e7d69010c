"""A ROS user's observers beside a realtime run: alternated pairs with and without them.

Each pair runs ``bringup.py --realtime`` (1 kHz, its defaults) with and without observers (every
2 s a new participant: ``ros2 topic echo --once /joint_states``, a graph query, a parameter read;
delta_experiments.observer_study), with one CPU kept busy and quiet. $BENCH_OBSERVER_PAIRS
pairs (default 5) of $BENCH_OBSERVER_S s (default 20). Goals, per load: with observers no gap in
commands beyond the watchdog's 3 periods (unless the same pair's run without observers had as
long a one: the host's) and no brake episode, misses and worst latency within
1.2x of the runs without (the two loads' medians), every echo's first sample under 0.1 s old.
"""
import os

from delta_experiments import observer_study


def _spread(s: dict, digits: int) -> str:
    return f'{s["median"]:.{digits}f} ({s["low"]:.{digits}f}-{s["high"]:.{digits}f})'


def table(summary: dict, pairs: int, duration: float) -> list[dict]:
    out = []
    for kind, row in summary.items():
        where = f'realtime 1 kHz, {kind}, {pairs} pairs of {duration:.0f} s with / without observers'
        v = row['verdicts']
        gap, brakes = row['longest_gap_periods'], row['brake_episodes']
        out.append(dict(name=f'{where}: longest gap in commands', value=gap['with']['high'], unit='periods',
                        target=f'<= {observer_study.WATCHDOG_PERIODS} (the watchdog) or the same pair\'s without; '
                               f'without: {gap["without"]["high"]}; '
                               f'brake episodes with {brakes["with"]["high"]}, without {brakes["without"]["high"]} '
                               '(goal 0 with)',
                        ok=v['no gap beyond the watchdog with observers'] and v['no brake episode with observers']))
        for key, goal, digits in (('unanswered_pct', 'misses', 2), ('latency_max_ms', 'worst latency', 1)):
            r = row[key]
            label, unit, _ = observer_study.LABELS[key]
            out.append(dict(name=f'{where}: {label}, medians with / without', value=r['medians_ratio'], unit='x',
                            target=f'<= {observer_study.RATIO_GOAL}x; with {_spread(r["with"], digits)} {unit}, '
                                   f'without {_spread(r["without"], digits)} {unit}; per pair {_spread(r["pair_ratios"], 2)}x',
                            ok=v[f'{goal} within {observer_study.RATIO_GOAL}x']))
        age = row['echo_age_max_s']
        out.append(dict(name=f'{where}: oldest first sample of {row["echoes"]} echoes', value=(age or 0.0) * 1e3,
                        unit='ms', target='< 100 ms' + (f'; {len(row["observer_errors"])} observers failed'
                                                         if row['observer_errors'] else ''),
                        ok=v['every echo current (< 0.1 s)'] and not row['observer_errors']))
        out.append(dict(name=f'{where}: runs completed', value=float(row['completed']), unit='(1 = yes)',
                        target='' if row['completed'] else 'a run failed', ok=row['completed']))
    return out


def run():
    pairs = int(os.environ.get('BENCH_OBSERVER_PAIRS', '5'))
    duration = float(os.environ.get('BENCH_OBSERVER_S', '20'))
    data = observer_study.measure(pairs, duration, log=lambda *a, **k: None)
    return table(observer_study.summarize(data), pairs, duration)
