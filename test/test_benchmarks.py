"""The realtime benchmarks' arithmetic (benchmarks/realtime_matrix.py): rounds, ratios to the
floor of the same round, spreads, the winner and the summed histograms, from made-up runs."""
from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'benchmarks'))
import realtime_matrix as M  # noqa: E402


def _stats(misses, p99_ms, hist=None):
    return {'ticks': 1000, 'deadline_misses': misses, 'latency_p99_s': p99_ms * 1e-3, 'completed': True,
            'latency_histogram': {'bin_us': 10, 'counts': hist or {}}}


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


def test_configurations_name_the_placement_and_the_priority():
    c = M.configurations(['split', 'none'], [50, 0])
    assert c == {'split, FIFO 50': ['--cpus', 'split', '--rt-priority', '50'],
                 'split, no FIFO': ['--cpus', 'split', '--rt-priority', '0'],
                 'none, FIFO 50': ['--cpus', 'none', '--rt-priority', '50'],
                 'none, no FIFO': ['--cpus', 'none', '--rt-priority', '0']}
    assert M.main(['--rounds', '2']) == 2          # fewer than 3 pairs settle no ratio on this host
