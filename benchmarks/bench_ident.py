"""delta_ident: least squares on 10,000 samples; PSO reaching the least-squares optimum; the experiment matrix."""
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402

from delta_sim.offline import run_offline  # noqa: E402
from delta_description import load_robot  # noqa: E402
from delta_description.regressors import physical_regressor, stack_rows  # noqa: E402
from delta_ident import identify as I  # noqa: E402
from delta_ident.pso import pso  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]


def run():
    robot = load_robot()
    res = run_offline('fosmc', '1', 'nominal', 10.5)
    effort = np.vstack([np.zeros(3), res.tau[:-1]])
    data = I.regression_data(robot, res.t, res.q, res.qd, effort, name='spiral1')
    n = len(data)
    ls_time = median_seconds(lambda: I.fit_least_squares(robot, data, 'paper'), repeat=5, number=3)
    ls = I.fit_least_squares(robot, data, 'lumped')
    A, b = stack_rows(physical_regressor(robot, data.q, data.qd, data.qdd)), data.tau.reshape(-1)
    sq = lambda X: np.mean((X @ A.T - b[None]) ** 2, axis=1)
    optimum = float(sq(ls.params[None])[0])
    t0 = time.perf_counter()
    best = pso(sq, [0.0, 0.0, 0.0, -0.1, -0.1], [0.1, 1.0, 1.0, 0.1, 0.1], particles=40, iterations=800, seed=0,
               vectorized=True, patience=200)
    pso_time = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, str(REPO / 'scripts' / 'experiments.py'), '--out', tmp, '--no-figures'],
                       check=True, capture_output=True)
        matrix = time.perf_counter() - t0
    return [
        dict(name=f'least squares, paper model, {n} samples', value=ls_time * 1e3, unit='ms', target='<= 50 ms',
             ok=ls_time <= 50e-3),
        dict(name='PSO on the physical model: cost / least-squares optimum', value=best.cost / optimum, unit='',
             target='<= 1.01', ok=best.cost <= 1.01 * optimum),
        dict(name='  ... in', value=pso_time, unit='s', target='<= 10 s', ok=pso_time <= 10),
        dict(name='experiment matrix (117 offline runs, 10 noise seeds)', value=matrix, unit='s', target='<= 300 s',
             ok=matrix <= 300),
    ]
