"""The physics step study: convergence with the step on both engines, the report, the error bars
that the tables carry."""
import json

import pytest

from delta_experiments import experiments as E
from delta_experiments import step_study as S
from delta_experiments.paper_tables import ROWS


@pytest.fixture(scope='module')
def short_study():
    """One case (FOSMC, spiral 1, nominal, 0.4 s) at every configuration and the reference."""
    cases = S.step_cases(duration=0.4, controllers=('fosmc',), trajectories=(1,), scenarios=('nominal',))
    assert len(cases) == len(S.CONFIGS) + 2           # every configuration, the reference and its check
    return S.deviations([S.run_step_case(c) for c in cases])


def test_the_error_falls_with_the_step_on_both_engines(short_study):
    key = ('nominal', 1, 'fosmc')
    for engine in ('pybullet', 'mujoco'):
        errs = [short_study[(engine, 'Euler', n)][key]['global_norm'] for n in S.SUBSTEPS]
        assert all(b < a for a, b in zip(errs, errs[1:])), errs          # monotone
        assert errs[-1] < 0.2 * errs[0], errs                             # first order: 16x finer, ~16x smaller
    # the reference itself is converged: RK4 at 4x finer moves nothing by more than 1 %
    assert max(short_study[S.CHECK][key].values()) < 0.01


def test_the_report_and_the_error_bars_in_the_tables(short_study, tmp_path):
    text = S.report(short_study, 1.0, 12, 0.4, 1)
    assert '| global_norm |' in text and 'MuJoCo 0.0625 ms' in text and 'The reference is converged' in text
    assert 'MuJoCo RK4 1 ms' in text and 'MuJoCo implicitfast 1 ms' in text
    S.write_error_bars(short_study, tmp_path / 'bars.json')
    assert S.read_error_bars_config(tmp_path / 'bars.json') == ('pybullet', 1)
    bars = S.read_error_bars(tmp_path / 'bars.json')
    assert set(bars) == {('nominal', 1, 'fosmc')} and set(bars[('nominal', 1, 'fosmc')]) == set(ROWS)
    assert json.loads((tmp_path / 'bars.json').read_text())['reference']['integrator'] == 'RK4'
    agg = {('nominal', 1, 'fosmc'): {row: (1.0, 0.0, 1) for row in ROWS}}
    E.write_tables(agg, tmp_path, bars)
    md = (tmp_path / 'table3_nominal.md').read_text()
    err = 100 * bars[('nominal', 1, 'fosmc')]['global_norm']
    assert f'| global_norm | 1 [±{err:.2g} %] /' in md and 'integration error' in md
