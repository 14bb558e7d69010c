"""The realtime benchmarks' arithmetic (benchmarks/realtime_matrix.py): rounds, ratios to the
floor of the same round, spreads, the winner and the summed histograms, from made-up runs."""
from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'benchmarks'))
import realtime_matrix as M  # noqa: E402


def _stats(misses, p99_ms, hist=None):
    # 1,010 ticks, the last 10 after the last answer (not judged): 1,000 judged periods
    return {'ticks': 1010, 'unanswered_at_end': 10, 'deadline_misses': misses, 'latency_p99_s': p99_ms * 1e-3,
            'completed': True, 'latency_histogram': {'bin_us': 10, 'counts': hist or {}}, 'host_steal_pct': 1.0}


def _data():
    # per round: floor, a, b; "a" misses twice the floor in every round and "b" fewer quiet, more busy
    made = {('quiet', 'floor'): [(50, 1.0), (100, 1.2), (80, 1.1)], ('quiet', 'a'): [(100, 1.5), (200, 1.8), (160, 2.2)],
            ('quiet', 'b'): [(40, 1.0), (90, 1.1), (60, 1.0)], ('busy', 'floor'): [(100, 2.0), (100, 2.0), (100, 2.0)],
            ('busy', 'a'): [(150, 3.0), (120, 2.0), (130, 2.5)], ('busy', 'b'): [(300, 4.0), (200, 3.0), (250, 5.0)]}
    runs = [{'round': k, 'load': kind, 'name': name, 'stats': _stats(m, p, {'100': 1, '200': k})}
            for (kind, name), values in made.items() for k, (m, p) in enumerate(values)]
    return {'runs': runs, 'rounds': 3, 'duration_s': 20.0, 'period_s': 1e-3, 'loads': ['quiet', 'busy'],
            'configurations': {'a': [], 'b': []}}


def test_ratios_are_per_round_against_the_same_rounds_floor_and_reported_with_their_spread():
    s = M.summarize(_data())
    assert s['quiet | a']['unanswered_ratio']['values'] == [2.0, 2.0, 2.0]
    assert s['quiet | a']['unanswered_pct'] == {'median': 16.0, 'low': 10.0, 'high': 20.0, 'values': [10.0, 20.0, 16.0]}
    assert s['quiet | a']['p99_ratio']['median'] == pytest.approx(1.5)
    assert s['busy | b']['unanswered_ratio']['median'] == pytest.approx(2.5)
    assert s['quiet | b']['histogram_us'] == {100: 3, 200: 3}
    assert 'unanswered_ratio' not in s['quiet | floor']
    assert M.winners(s) == {'quiet': 'b', 'busy': 'a'}
    assert M.best(s) == 'a'                       # worst medians: a 16 % (quiet), b 25 % (busy)
    assert M.best(s, ['quiet']) == 'b'
    text = M.report(_data(), s, 'benchmarks/realtime_matrix.py', 'commit x')
    assert '| a | 16.0 % (10.0-20.0) | 2.00× (2.00-2.00) |' in text
    assert 'No one configuration wins under every load (quiet: b, busy: a); **a** has the lowest' in text


def test_busy_against_quiet_per_round_and_by_the_medians_of_the_two_loads():
    e = M.load_effect(_data())
    assert e['a']['unanswered_ratio']['values'] == pytest.approx([1.5, 0.6, 0.8125])      # 15/10, 12/20, 13/16 %
    assert e['a']['unanswered_medians_ratio'] == pytest.approx(13 / 16) and e['a']['rounds_busy_worse'] == 1
    assert e['a']['p99_medians_ratio'] == pytest.approx(2.5 / 1.8)
    assert e['a']['p99_ratio']['median'] == pytest.approx(2.5 / 2.2)
    assert e['floor']['rounds_busy_worse'] == 2 and e['b']['rounds'] == 3                 # 10 against 10 is not worse
    # few misses in both loads and the same median: the per-round ratios still spread far from 1
    runs = [{'round': k, 'load': kind, 'name': 'c', 'stats': _stats(m, 1.0)}
            for kind, values in (('quiet', [10, 100, 50]), ('busy', [50, 20, 100])) for k, m in enumerate(values)]
    c = M.load_effect({'runs': runs})['c']
    assert c['unanswered_ratio']['median'] == pytest.approx(2.0) and c['unanswered_medians_ratio'] == pytest.approx(1.0)
    text = M.report(_data(), M.summarize(_data()), 'benchmarks/realtime_matrix.py', 'commit x')
    assert '| a | 0.81× (0.60-1.50) | 0.81× | 1 of 3 | 1.14× (1.11-2.00) |' in text


def test_configurations_name_the_placement_and_the_priority():
    c = M.configurations(['split', 'none'], [50, 0])
    assert c == {'split, FIFO 50': ['--cpus', 'split', '--rt-priority', '50'],
                 'split, no FIFO': ['--cpus', 'split', '--rt-priority', '0'],
                 'none, FIFO 50': ['--cpus', 'none', '--rt-priority', '50'],
                 'none, no FIFO': ['--cpus', 'none', '--rt-priority', '0']}
    assert M.main(['--rounds', '2']) == 2          # fewer than 3 pairs settle no ratio on this host


def test_the_bench_rows_hold_the_stack_to_the_floor_and_busy_to_quiet():
    """bench_realtime.table: the goals against the floor of the same round (misses <= 2x, p99 <= 1.5x)
    and, with one CPU busy, against the quiet figures by the two loads' medians (<= 1.2x), judged
    only over at least 8 pairs, the per-round ratios beside them."""
    import bench_realtime as B

    def rows_of(made, pairs):
        runs = [{'round': k, 'load': kind, 'name': name, 'stats': _stats(m, p)}
                for (kind, name), values in made.items() for k, (m, p) in enumerate(values)]
        return {r['name']: r for r in B.table({'runs': runs}, 1e-3, ('quiet', 'busy'), pairs, 20.0)}
    quiet = [(50, 1.0), (100, 1.0), (80, 1.0), (60, 1.0), (90, 1.0), (70, 1.0), (40, 1.0), (110, 1.0)]
    # busy: the same counts shuffled (the medians agree) although single rounds are up to 2.5x apart
    busy = [(110, 1.1), (40, 1.0), (80, 1.3), (90, 1.0), (60, 1.0), (70, 1.0), (100, 1.0), (50, 1.0)]
    made = {('quiet', 'floor'): [(500, 3.0)] * 8, ('quiet', 'stack'): quiet,
            ('busy', 'floor'): [(500, 3.0)] * 8, ('busy', 'stack'): busy}
    rows = rows_of(made, 8)
    busy_miss = rows["stack 1000 Hz, 8 rounds: periods unanswered, busy / quiet (the two loads' medians)"]
    assert busy_miss['value'] == pytest.approx(1.0) and busy_miss['ok']
    assert busy_miss['target'].startswith('<= 1.2x; per round 1.00x (0.40-2.50)'), busy_miss['target']
    assert busy_miss['target'].endswith('busy missed more in 3 of 8')
    busy_p99 = rows["stack 1000 Hz, 8 rounds: latency p99, busy / quiet (the two loads' medians)"]
    assert busy_p99['value'] == pytest.approx(1.0) and busy_p99['ok']
    q = rows['stack 1000 Hz, quiet, 8 pairs of 20 s: periods unanswered']
    assert q['value'] == pytest.approx(7.5) and q['ok'] and 'host steal 1.0 %' in \
        rows['stack 1000 Hz, quiet, 8 pairs of 20 s: latency p99']['target']
    made[('busy', 'stack')] = [(2 * m, p) for m, p in busy]                      # twice the misses: over 1.2
    assert not rows_of(made, 8)["stack 1000 Hz, 8 rounds: periods unanswered, busy / quiet (the two loads' medians)"]['ok']
    # three pairs: shown, not judged
    three = {k: v[:3] for k, v in made.items()}
    row = rows_of(three, 3)["stack 1000 Hz, 3 rounds: periods unanswered, busy / quiet (the two loads' medians)"]
    assert row['ok'] is None and '(judged with >= 8 pairs)' in row['target']


def test_the_startup_rows_hold_the_bringup_to_the_floor_plus_its_own_run():
    import bench_startup as S
    times = {'floor_s': [1.0, 1.2, 0.8], 'first_state_s': [2.0, 2.5, 1.8], 'exit_s': [3.0, 3.6, 2.4],
             'run_s': [1.0, 1.0, 0.8]}
    rows = {r['name'].split(' (')[0]: r for r in S.table(times)}
    ratio = rows['bringup 1.5 s lockstep: launch to exit /']
    assert ratio['value'] == pytest.approx(3.0 / 2.0) and ratio['ok']            # medians: 3.0 / (1.0 + 1.0)
    assert 'per pair 1.50 (1.50-1.64)x' in ratio['target']
    assert rows['bringup 1.5 s lockstep: launch to the first state']['value'] == 2.0
    times['exit_s'] = [3.1, 3.7, 2.5]
    assert not {r['name'].split(' (')[0]: r for r in S.table(times)}['bringup 1.5 s lockstep: launch to exit /']['ok']
