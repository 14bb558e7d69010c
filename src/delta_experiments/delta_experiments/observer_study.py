"""Does a ROS user's inspection disturb the realtime loop? Alternated pairs with and without observers.

A pair runs ``bringup.py --realtime`` (its defaults: 1 kHz, ``split``, ``SCHED_FIFO`` 50 where
permitted) twice under one load, once with observers and once without, the order swapped from
pair to pair so that a drift of the host falls on both sides; under ``busy`` another process
keeps one CPU busy meanwhile. The observers (:mod:`delta_experiments.observers`): every
``every_s`` s a new participant in a process of its own, in turn ``ros2 topic echo --once
/joint_states``, a graph query and a parameter read of the controller, for the whole run.

Per run, from the plant's own statistics: the share of periods unanswered, the worst latency of
an answer, watchdog trips and brake episodes (gaps in the commands that a command ended), the
longest gap in commands (periods); per observed run, the age of each echo's first sample. Per
load: the median and spread of each over the pairs, with / without as the two medians' ratio and
the per-pair ratios beside it.
"""
from __future__ import annotations

import contextlib
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import threading

from delta_sim.latency import missed_share

REPO = pathlib.Path(__file__).resolve().parents[3]
BRINGUP = REPO / 'scripts' / 'bringup.py'
LOADS = ('busy', 'quiet')
SIDES = ('without', 'with')
# what the "done when" asks of observers: within this of the paired runs without them
RATIO_GOAL = 1.2
WATCHDOG_PERIODS = 3            # the plant's default watchdog_periods: a longer gap trips it
RUNNING_S = 0.05                # an echo whose first sample is later than this (sim time) saw the run


@contextlib.contextmanager
def busy_cpu(kind: str):
    """``busy``: one CPU kept busy by another process for the block (``while True: pass``,
    unpinned: the scheduler places it, as any other program's); ``quiet``: nothing."""
    spinner = subprocess.Popen([sys.executable, '-c', 'while True:\n    pass\n']) if kind == 'busy' else None
    try:
        yield
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()


def run(duration_s: float, observed: bool, every_s: float = 2.0, options=()) -> dict:
    """One realtime bringup (with observers when ``observed``, on the domain bringup announces):
    the plant's statistics, the observations and whether the run completed."""
    from delta_bringup.bringup import DOMAIN_ANNOUNCEMENT
    from delta_bringup.processes import ros_environment
    from delta_experiments import observers
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'rt.json'
        proc = subprocess.Popen([sys.executable, str(BRINGUP), '--realtime', '--duration', str(duration_s),
                                 '--realtime-stats', str(stats), *options],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        seen: list[dict] = []
        err: list[str] = []
        watcher = None
        for line in proc.stderr:            # up to the line naming the domain (the nodes are starting)
            err.append(line)
            if DOMAIN_ANNOUNCEMENT in line:
                domain = int(line.split(DOMAIN_ANNOUNCEMENT)[1].split()[0])
                break
        else:
            domain = None
        if observed and domain is not None:
            env = ros_environment(domain)
            watcher = threading.Thread(target=lambda: seen.extend(observers.observe(
                every_s, duration_s * 10, stop=lambda: proc.poll() is not None, env=env, run_s=duration_s)),
                daemon=True)
            watcher.start()
        err.extend(proc.stderr)             # the rest, until bringup exits
        proc.wait(timeout=duration_s * 5 + 300)
        if watcher is not None:
            watcher.join(observers.TIMEOUT_S + 60)
        if not stats.exists():
            raise RuntimeError(f'no realtime statistics (bringup exit {proc.returncode}):\n{"".join(err)[-2000:]}')
        return {'stats': json.loads(stats.read_text()), 'observations': seen, 'completed': proc.returncode == 0}


def figures(result: dict) -> dict:
    """The per-run figures the study compares."""
    s = result['stats']
    # an echo that joined while the plant still held its start pose (brakes until the first command:
    # one stamp, repeated) says nothing about the age of a running state
    echoes = [o for o in result['observations'] if o.get('kind') == 'echo' and 'age_s' in o]
    ages = [abs(o['age_s']) for o in echoes if o['first_stamp_s'] > RUNNING_S]
    return {'unanswered_pct': 100.0 * missed_share(s), 'latency_max_ms': 1e3 * s['latency_max_s'],
            'latency_p99_ms': 1e3 * s['latency_p99_s'], 'watchdog_trips': s.get('watchdog_trips', 0),
            'brake_episodes': s.get('brake_episodes', 0),
            'longest_gap_periods': s.get('longest_command_gap_periods', 0),
            'echo_age_max_s': max(ages) if ages else None, 'echoes': len(ages),
            'echoes_before_run': len(echoes) - len(ages),
            'observer_errors': [o['error'] for o in result['observations'] if 'error' in o],
            'completed': result['completed']}


def measure(pairs: int = 5, duration_s: float = 30.0, loads=LOADS, every_s: float = 2.0, options=(),
            log=print) -> dict:
    """{'runs': [{'pair', 'load', 'side', 'figures'}...]}: every load, ``pairs`` alternated pairs."""
    runs = []
    for k in range(pairs):
        for kind in loads:
            order = SIDES if k % 2 == 0 else SIDES[::-1]
            with busy_cpu(kind):
                for side in order:
                    f = figures(run(duration_s, side == 'with', every_s, options))
                    runs.append({'pair': k, 'load': kind, 'side': side, 'figures': f})
                    log(f'pair {k + 1}, {kind}, {side} observers: {f["unanswered_pct"]:.2f} % unanswered, worst '
                        f'latency {f["latency_max_ms"]:.1f} ms, longest gap {f["longest_gap_periods"]} periods, '
                        f'{f["watchdog_trips"]} trips, {f["brake_episodes"]} brake episodes'
                        + (f', {f["echoes"]} echoes, oldest {f["echo_age_max_s"] * 1e3:.1f} ms'
                           if f['echoes'] else '') + ('' if f['completed'] else ' (FAILED)'), flush=True)
    return {'runs': runs, 'pairs': pairs, 'duration_s': duration_s, 'every_s': every_s, 'loads': list(loads),
            'options': list(options)}


def _spread(values: list[float]) -> dict:
    return {'median': statistics.median(values), 'low': min(values), 'high': max(values), 'values': values}


def _ratio(over: float, under: float) -> float:
    return over / under if under else (1.0 if over == under else float('inf'))


KEYS = ('unanswered_pct', 'latency_max_ms', 'latency_p99_ms', 'watchdog_trips', 'brake_episodes', 'longest_gap_periods')


def summarize(data: dict) -> dict:
    """Per load: each figure's median and spread with and without observers, the medians' ratio
    and the per-pair ratios; the echoes' oldest first sample; and the verdicts of the goal."""
    out = {}
    for kind in data['loads']:
        by = {side: {r['pair']: r['figures'] for r in data['runs'] if r['load'] == kind and r['side'] == side}
              for side in SIDES}
        common = sorted(set(by['with']) & set(by['without']))
        row = {}
        for key in KEYS:
            w = [by['with'][k][key] for k in common]
            wo = [by['without'][k][key] for k in common]
            row[key] = {'with': _spread(w), 'without': _spread(wo),
                        'medians_ratio': _ratio(statistics.median(w), statistics.median(wo)),
                        'pair_ratios': _spread([_ratio(a, b) for a, b in zip(w, wo)])}
        ages = [by['with'][k]['echo_age_max_s'] for k in common if by['with'][k]['echo_age_max_s'] is not None]
        row['echo_age_max_s'] = max(ages) if ages else None
        row['echoes'] = sum(by['with'][k]['echoes'] for k in common)
        row['observer_errors'] = [e for k in common for e in by['with'][k]['observer_errors']]
        row['completed'] = all(by[s][k]['completed'] for s in SIDES for k in common)
        row['verdicts'] = {
            # the host alone leaves gaps of a few periods (runs without observers have them too): a
            # gap is the observers' when it is beyond the watchdog and beyond the same pair's without
            'no gap beyond the watchdog with observers': all(
                w <= max(WATCHDOG_PERIODS, wo) for w, wo in zip(row['longest_gap_periods']['with']['values'],
                                                              row['longest_gap_periods']['without']['values'])),
            'no brake episode with observers': max(row['brake_episodes']['with']['values'], default=0) == 0,
            f'misses within {RATIO_GOAL}x': row['unanswered_pct']['medians_ratio'] <= RATIO_GOAL,
            f'worst latency within {RATIO_GOAL}x': row['latency_max_ms']['medians_ratio'] <= RATIO_GOAL,
            'every echo current (< 0.1 s)': row['echo_age_max_s'] is not None and row['echo_age_max_s'] < 0.1,
        }
        row['pairs'] = len(common)
        out[kind] = row
    return out


LABELS = {'unanswered_pct': ('periods unanswered', '%', 2), 'latency_max_ms': ('worst latency', 'ms', 1),
          'latency_p99_ms': ('latency p99', 'ms', 2), 'watchdog_trips': ('watchdog trips', '', 0),
          'brake_episodes': ('brake episodes', '', 0), 'longest_gap_periods': ('longest gap in commands', 'periods', 0)}


def _fmt(s: dict, digits: int) -> str:
    return f'{s["median"]:.{digits}f} ({s["low"]:.{digits}f}-{s["high"]:.{digits}f})'


def report(data: dict, summary: dict, command: str, stamp: str) -> str:
    lines = ['# Observers of a realtime run', '',
             f'`{command}` ({stamp}): {data["pairs"]} alternated pairs of {data["duration_s"]:.0f} s realtime bringups '
             f'(1 kHz, bringup\'s defaults) per load, with and without observers (every {data["every_s"]:.0f} s a new '
             'participant: `ros2 topic echo --once /joint_states`, a graph query, a parameter read, in turn). '
             'Median (lowest-highest) over the pairs; "ratio" is the two medians\' ratio, the per-pair ratios beside it.',
             '']
    for kind, row in summary.items():
        lines += [f'## {kind}', '', '| figure | without observers | with observers | ratio of medians | per pair |',
                  '|---|---|---|---|---|']
        for key in KEYS:
            label, unit, digits = LABELS[key]
            r = row[key]
            lines.append(f'| {label}{f" ({unit})" if unit else ""} | {_fmt(r["without"], digits)} | '
                         f'{_fmt(r["with"], digits)} | {r["medians_ratio"]:.2f}x | {_fmt(r["pair_ratios"], 2)}x |')
        age = row['echo_age_max_s']
        lines += ['', f'Echoes: {row["echoes"]}, the oldest first sample {age * 1e3:.1f} ms old' if age is not None
                  else 'Echoes: none answered', '']
        if row['observer_errors']:
            lines += [f'Observers that failed: {len(row["observer_errors"])} ({row["observer_errors"][0]})', '']
        lines += [f'- {name}: {"met" if ok else "MISSED"}' for name, ok in row['verdicts'].items()]
        lines += [f'- every run completed: {"yes" if row["completed"] else "NO"}', '']
    return '\n'.join(lines)


__all__ = ['busy_cpu', 'figures', 'measure', 'report', 'run', 'summarize']
