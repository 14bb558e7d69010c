r"""Particle swarm optimisation: bounded, seeded, vectorized over the swarm, executor-parallel.

Global-best PSO with constriction-equivalent coefficients (Clerc & Kennedy:
w = 0.7298, c1 = c2 = 1.49618):

.. math:: v \leftarrow w v + c_1 r_1 (p_{best} - x) + c_2 r_2 (g_{best} - x),\qquad
          x \leftarrow \mathrm{clip}(x + v, lower, upper)

with the velocity clamped to ``vmax`` times the box width, and a particle
that hits a bound losing the velocity component that pushed it out.

Why our own and not pyswarms (1.3.0, last release 2021): pyswarms works with
numpy 2 here, but it evaluates the swarm in one process (or a
multiprocessing pool it builds itself), has no early stop on stagnation and
no hook to send evaluations to a Dask cluster; its bounds handling and
seeding go through global numpy state. The loop below is 60 lines, seeded
by a local Generator, and hands particle evaluations to any
``concurrent.futures``-style executor (local processes, or
``distributed.Client.get_executor()``). The tests compare it with a
reference answer (least squares) instead of with pyswarms.

Cost functions: ``vectorized=True`` means ``cost(X)`` takes the whole swarm
(P, D) and returns (P,) (cheap costs, e.g. a regression residual); otherwise
``cost(x)`` takes one particle and the swarm is split over the executor's
workers (expensive costs, e.g. a closed-loop simulation).
"""
from __future__ import annotations

import dataclasses
import math
import sys
from concurrent.futures import Executor
from typing import Callable

import numpy as np


@dataclasses.dataclass
class PSOResult:
    x: np.ndarray               # best position found, (D,)
    cost: float                 # its cost
    history: np.ndarray         # best cost after each iteration
    iterations: int
    evaluations: int
    stopped_early: bool

    def summary(self) -> str:
        why = 'stagnated (early stop)' if self.stopped_early else 'iteration limit'
        return (f'PSO: best cost {self.cost:.6g} after {self.iterations} iterations, '
                f'{self.evaluations} evaluations ({why})')


def _evaluate_chunk(cost, chunk):
    return [float(cost(x)) for x in chunk]


def _evaluate(cost, X, vectorized: bool, executor: Executor | None, workers: int) -> np.ndarray:
    if vectorized:
        values = np.asarray(cost(X), dtype=float)
        if values.shape != (X.shape[0],):
            raise ValueError(f'vectorized cost must return shape ({X.shape[0]},), got {values.shape}')
        return values
    if executor is None:
        return np.array(_evaluate_chunk(cost, X))
    chunks = [c for c in np.array_split(X, max(1, workers)) if len(c)]
    futures = [executor.submit(_evaluate_chunk, cost, c) for c in chunks]
    return np.concatenate([f.result() for f in futures])


def pso(cost: Callable, lower, upper, particles: int = 40, iterations: int = 200, seed: int = 0,
        w: float = 0.7298, c1: float = 1.49618, c2: float = 1.49618, vmax: float = 0.2,
        patience: int = 30, rtol: float = 1e-9, vectorized: bool = False, executor: Executor | None = None,
        workers: int = 1, progress: bool = False, initial=None, label: str = 'PSO') -> PSOResult:
    """Minimise ``cost`` over the box [lower, upper] (arrays of shape (D,)).

    Stops after ``iterations``, or early when the best cost improved by less
    than ``rtol`` (relative) during ``patience`` iterations. ``initial`` may
    seed some particles (rows, clipped to the box). Non-finite costs count as
    +inf (a diverged simulation is simply a bad particle).
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if lower.shape != upper.shape or lower.ndim != 1 or not np.all(upper > lower):
        raise ValueError('bounds must be two 1-D arrays of equal length with upper > lower')
    if particles < 2 or iterations < 1:
        raise ValueError('need at least 2 particles and 1 iteration')
    rng = np.random.default_rng(seed)
    dim = lower.size
    width = upper - lower
    X = lower + rng.uniform(size=(particles, dim)) * width
    if initial is not None:
        init = np.atleast_2d(np.asarray(initial, dtype=float))[:particles]
        X[:len(init)] = np.clip(init, lower, upper)
    V = rng.uniform(-1, 1, size=(particles, dim)) * width * vmax
    f = np.nan_to_num(_evaluate(cost, X, vectorized, executor, workers), nan=np.inf)
    P, fP = X.copy(), f.copy()
    g = int(np.argmin(fP))
    history, evaluations, since_improved = [], particles, 0
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=iterations, desc=label, file=sys.stderr, leave=False)
    stopped_early = False
    it = 0
    for it in range(1, iterations + 1):  # noqa: B007 - the last count is returned
        r1, r2 = rng.uniform(size=(2, particles, dim))
        V = w * V + c1 * r1 * (P - X) + c2 * r2 * (P[g] - X)
        V = np.clip(V, -vmax * width, vmax * width)
        X = X + V
        out = (X < lower) | (X > upper)
        X = np.clip(X, lower, upper)
        V[out] = 0.0
        f = np.nan_to_num(_evaluate(cost, X, vectorized, executor, workers), nan=np.inf)
        evaluations += particles
        better = f < fP
        P[better], fP[better] = X[better], f[better]
        old_best = fP[g]
        g = int(np.argmin(fP))
        improved = old_best - fP[g] > rtol * max(abs(old_best), 1e-300)
        since_improved = 0 if improved else since_improved + 1
        history.append(float(fP[g]))
        if bar is not None:
            bar.update(1)
            bar.set_postfix(best=f'{fP[g]:.4g}')
        if since_improved >= patience:
            stopped_early = True
            break
    if bar is not None:
        bar.close()
    best = float(fP[g])
    return PSOResult(P[g].copy(), best if math.isfinite(best) else math.inf, np.array(history), it,
                     evaluations, stopped_early)
