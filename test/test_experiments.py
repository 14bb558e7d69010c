"""The experiment matrix: tables beside the paper's, verdicts, figures (short runs)."""
import csv

import pytest

from delta_control.law_api import law_names
from delta_experiments import experiments as E
from delta_experiments.paper_tables import ROWS, paper_value
from delta_ident.executors import make_executor


@pytest.fixture(scope='module')
def results():
    cases = E.cases(trajectories=(1, 3), scenarios=('nominal', 'noise'), seeds=2, duration=0.6)
    n = len(law_names())                                    # every installed law by default
    assert len(cases) == 2 * n + 2 * n * 2
    with make_executor('process', workers=2) as (ex, _):
        return E.run_matrix(cases, ex)


def test_noise_is_repeated_over_seeds_with_mean_and_std(results):
    agg = E.aggregate(results)
    mean, std, n = agg[('noise', 1, 'fosmc')]['rmse_theta1']
    assert n == 2 and std > 0                               # different seeds, different noise
    assert agg[('nominal', 1, 'fosmc')]['rmse_theta1'][1:] == (0.0, 1)


def test_tables_put_ours_beside_the_paper(results, tmp_path):
    agg = E.aggregate(results)
    files = E.write_tables(agg, tmp_path)
    md = (tmp_path / 'table3_nominal.md').read_text()
    assert '| global_norm |' in md and f'{paper_value("nominal", "global_norm", 1, "fosmc"):.4g}' in md
    rows = list(csv.reader(open(tmp_path / 'table6_noise.csv')))
    assert [r[0] for r in rows[1:]] == list(ROWS)
    assert len(files) == 4
    assert 'traj 1 STA' in md                               # a law the paper does not have: ours only
    assert md.count(' / –') >= len(ROWS) * 3


def test_verdicts_and_figures(results, tmp_path):
    text = E.verdicts(E.aggregate(results))
    assert 'lowest global norm' in text and '| nominal |' in text
    assert 'among every law run (FOSMC, SMC, PD, STA)' in text
    figs = E.write_figures(results, tmp_path)
    assert len(figs) == 8 and all(p.stat().st_size > 10_000 for p in figs)


def test_a_case_through_the_ros_graph_matches_the_offline_case():
    offline = E.run_case(E.Case('smc', 2, 'nominal', 0, 0.5))
    ros = E.run_case(E.Case('smc', 2, 'nominal', 0, 0.5, via_ros=True))
    for row, value in offline['rows'].items():
        assert ros['rows'][row] == pytest.approx(value, rel=1e-6), row
    assert ros['series'] is None


def test_the_study_on_two_engines_compares_verdicts_and_values(results):
    pyb = E.aggregate(results)
    cases = E.cases(trajectories=(1, 3), scenarios=('nominal',), seeds=1, duration=0.6, engine='mujoco')
    assert {c.engine for c in cases} == {'mujoco'}
    muj = E.aggregate(E.run_matrix(cases))
    text = E.engine_comparison({'pybullet': pyb, 'mujoco': muj})
    assert '| pybullet: holds on | mujoco: holds on | same |' in text
    assert '| nominal | lowest global norm |' in text and '| noise |' not in text    # only what both ran
    # each nominal case on both engines: values close (two independent models of one robot), not equal
    for key in pyb:
        if key[0] == 'nominal':
            a, b = pyb[key]['global_norm'][0], muj[key]['global_norm'][0]
            assert a != b and abs(a - b) < 0.05 * a, key
    rows = [line for line in text.splitlines() if line.startswith('| nominal | 1 | fosmc |')]
    assert len(rows) == 1 and rows[0].endswith(' % |')
