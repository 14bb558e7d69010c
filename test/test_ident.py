"""PSO, executors (incl. a local Dask cluster), identification and tuning."""
import numpy as np
import pytest

from delta_description import exit_codes

from delta_sim.offline import run_offline
from delta_description import DeltaDynamics, load_robot
from delta_description.regressors import physical_regressor, stack_rows
from delta_ident import identify as I
from delta_ident.bags import BagError, require_topics
from delta_ident.executors import make_executor
from delta_ident.pso import pso

ROBOT = load_robot()


def sphere(x):
    return float(np.sum((np.asarray(x) - 0.3) ** 2))


def rosenbrock_swarm(X):
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2, axis=1)


def test_pso_finds_known_minima_within_bounds_reproducibly():
    res = pso(rosenbrock_swarm, [-2] * 2, [2] * 2, particles=40, iterations=600, seed=3, vectorized=True,
              patience=100)
    assert np.allclose(res.x, 1.0, atol=1e-2) and res.cost < 1e-4
    again = pso(rosenbrock_swarm, [-2] * 2, [2] * 2, particles=40, iterations=600, seed=3, vectorized=True,
                patience=100)
    assert np.array_equal(res.x, again.x) and np.array_equal(res.history, again.history)
    assert np.all(np.diff(res.history) <= 0)                      # the best never gets worse
    # a minimum outside the box: the answer sits on the bound, never beyond
    edge = pso(lambda X: np.sum((X - 5.0) ** 2, axis=1), [0, 0], [1, 1], vectorized=True, seed=1)
    assert np.allclose(edge.x, 1.0) and np.all(edge.x <= 1.0)


def test_pso_stops_early_on_stagnation():
    res = pso(lambda X: np.zeros(len(X)), [0, 0], [1, 1], iterations=500, patience=10, vectorized=True)
    assert res.stopped_early and res.iterations == 10


def test_pso_bad_bounds_refused():
    with pytest.raises(ValueError, match='bounds'):
        pso(sphere, [0, 1], [1, 0])


@pytest.mark.parametrize('kind', ['serial', 'thread', 'process'])
def test_pso_through_executors_matches_serial(kind):
    ref = pso(sphere, [-1] * 3, [1] * 3, particles=8, iterations=15, seed=5)
    with make_executor(kind, workers=2) as (ex, n):
        res = pso(sphere, [-1] * 3, [1] * 3, particles=8, iterations=15, seed=5, executor=ex, workers=n)
    assert np.array_equal(res.x, ref.x)


def test_pso_on_a_local_dask_cluster():
    distributed = pytest.importorskip('distributed')
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with make_executor(scheduler=cluster.scheduler_address) as (ex, n):
            assert n == 2
            res = pso(sphere, [-1] * 3, [1] * 3, particles=8, iterations=15, seed=5, executor=ex, workers=n)
    ref = pso(sphere, [-1] * 3, [1] * 3, particles=8, iterations=15, seed=5)
    assert np.array_equal(res.x, ref.x)


@pytest.fixture(scope='module')
def runs():
    out = {}
    for traj in '123':
        r = run_offline('fosmc', traj, 'nominal', 4.0)
        effort = np.vstack([np.zeros(3), r.tau[:-1]])          # as /joint_states reports it
        out[traj] = I.regression_data(ROBOT, r.t, r.q, r.qd, effort, name=f'spiral{traj}')
    return out


def test_physical_model_identified_from_the_plant(runs):
    fit = I.fit_least_squares(ROBOT, runs['1'], 'lumped')
    nominal = DeltaDynamics(ROBOT).params.as_vector()
    # the plant is not the lumped model (rods have inertia), yet the base parameters come out close
    assert np.allclose(fit.params[:3], nominal[:3], rtol=0.05)
    assert fit.cond < 100 and not fit.unidentifiable
    for traj in '23':                                          # and they cross-validate
        cost, _ = I.validate(fit, ROBOT, runs[traj])
        assert cost < 0.01 * np.mean(np.linalg.norm(runs[traj].tau, axis=1))


def test_paper_model_on_constant_z_cannot_separate_z_terms(runs):
    fit = I.fit_least_squares(ROBOT, runs['1'], 'paper')          # spiral 1 has z = const
    assert fit.unidentifiable and 'X5' in fit.unidentifiable[0] and 'X4' in fit.unidentifiable[0]
    assert I.fit_least_squares(ROBOT, runs['2'], 'paper').unidentifiable == []   # z varies on spiral 2


def test_pso_reaches_the_least_squares_optimum_on_the_same_cost(runs):
    data = runs['1']
    Y = physical_regressor(ROBOT, data.q, data.qd, data.qdd)
    A, b = stack_rows(Y), data.tau.reshape(-1)
    ls = I.fit_least_squares(ROBOT, data, 'lumped')
    sq = lambda X: np.mean((X @ A.T - b[None]) ** 2, axis=1)
    optimum = float(sq(ls.params[None])[0])
    res = pso(sq, [0.0, 0.0, 0.0, -0.1, -0.1], [0.1, 1.0, 1.0, 0.1, 0.1], particles=40, iterations=800,
              seed=0, vectorized=True, patience=200)
    assert res.cost <= 1.01 * optimum


def test_model_file_round_trip(runs, tmp_path):
    from delta_control.models import load_model_file
    fit = I.fit_least_squares(ROBOT, runs['1'], 'lumped')
    fit.write(tmp_path / 'm.yaml')
    model = load_model_file(ROBOT, tmp_path / 'm.yaml')
    M, _, _ = model.mcg([0.25] * 3, [0.0] * 3)
    assert M[0][0] == pytest.approx(DeltaDynamics(ROBOT).inertia([0.25] * 3)[0, 0], rel=0.05)
    paper = I.fit_least_squares(ROBOT, runs['2'], 'paper')
    paper.write(tmp_path / 'p.yaml')
    assert load_model_file(ROBOT, tmp_path / 'p.yaml').name == 'paper'


def test_bag_without_needed_topics_is_refused():
    with pytest.raises(BagError, match='/joint_states'):
        require_topics({}, ['/joint_states'], 'x')


def test_tuning_improves_on_the_defaults():
    from delta_ident.tuning import tune
    r = tune('smc', particles=4, iterations=2, duration=1.0, executor_kind='serial', progress=False)
    assert r.cost <= r.default_cost          # the defaults are one of the particles
    assert set(r.gains) >= {'lam', 'ks', 'eta'}


def test_identify_cli_refuses_bags_it_cannot_use(tmp_path):
    import subprocess
    import sys

    from conftest import REPO
    from delta_ident.bags import BagWriter
    empty = tmp_path / 'not_a_bag'
    empty.mkdir()
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'identify.py'), str(empty)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == exit_codes.BAD_INPUT and 'metadata.yaml' in res.stderr and 'Traceback' not in res.stderr
    # a valid bag without /joint_states is refused naming what is missing
    bag = tmp_path / 'clock_only'
    w = BagWriter(bag)
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    w.write('/clock', 1, w.store.serialize_cdr(w.store.types['rosgraph_msgs/msg/Clock'](
        clock=w.store.types['builtin_interfaces/msg/Time'](sec=0, nanosec=0)), 'rosgraph_msgs/msg/Clock'))
    w.close()
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'identify.py'), str(bag)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == exit_codes.BAD_INPUT and '/joint_states' in res.stderr and 'Traceback' not in res.stderr
