r"""PSO tuning of the controller gains (the paper's Table 2) on the offline runner.

Tracking cost of one closed-loop run (documented, SI):

.. math:: J = \sqrt{\tfrac1N\sum_k \lVert\theta_k - \theta_{d,k}\rVert^2}
          + w_\tau \sqrt{\tfrac1N\sum_k \lVert\tau_k\rVert^2}

with the joint error in rad and the torque in N m, and ``TORQUE_WEIGHT``
w_tau = 1e-4 rad/(N m): tracking first, with a small price on effort so that
ties go to the gentler controller. The tuning cost is the mean of J over
``TUNING_SCENARIOS``: the nominal run and the noise run (seed 0). On the
noise-free plant alone every law just wants the largest gains the search
allows (measured: PD, SMC and FOSMC all ended on their upper bounds); the
+-0.5 deg measurement noise is what makes high gains pay, as on a real robot.
A run that fails (a diverged simulation) costs +inf. Searched gains and
bounds: each law's gains table (``Gain.search``, :func:`search_space`); switching is ``sat`` with the default boundary
(sign chatters at 1 kHz), fixed.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import yaml

from delta_control.law_api import default_gains

from .executors import make_executor
from .pso import PSOResult, pso

TORQUE_WEIGHT = 1e-4   # rad per N m
TUNING_SCENARIOS = ('nominal', 'noise')


def search_space(controller: str) -> dict[str, tuple[float, float]]:
    """{gain: (lower, upper)} PSO searches for one installed law: the gains its table gives
    search bounds (``Gain.search``); ValueError for an unknown law or one with nothing to tune."""
    from delta_control.law_api import law_class
    try:
        table = law_class(controller).gains
    except ValueError as exc:
        raise ValueError(str(exc)) from None
    space = {g.name: tuple(g.search) for g in table if g.search is not None}
    if not space:
        raise ValueError(f'law {controller!r} declares no search bounds (Gain.search) to tune')
    return space


def tunable_laws() -> list[str]:
    """The installed laws with at least one gain to tune."""
    from delta_control.law_api import laws
    return [name for name, cls in laws().items() if any(g.search is not None for g in cls.gains)]


def tracking_cost(result) -> float:
    e = result.q - result.reference.q[:len(result.t)]
    j = math.sqrt(np.mean(np.sum(e ** 2, axis=1))) + TORQUE_WEIGHT * math.sqrt(np.mean(np.sum(result.tau ** 2, axis=1)))
    return j if math.isfinite(j) else math.inf


@dataclasses.dataclass
class GainCost:
    """Picklable cost of one gain vector: a whole offline run."""

    controller: str
    trajectory: str = '1'
    scenarios: tuple = TUNING_SCENARIOS
    duration: float = 10.0
    engine: str = 'pybullet'

    def gains(self, x) -> dict:
        names = list(search_space(self.controller))
        return dict(default_gains()[self.controller], **{n: float(v) for n, v in zip(names, x)})

    def __call__(self, x) -> float:
        from delta_sim.offline import run_offline
        costs = []
        for scenario in self.scenarios:
            try:
                res = run_offline(self.controller, self.trajectory, scenario, self.duration,
                                  gains={self.controller: self.gains(x)}, engine=self.engine)
            except (ValueError, RuntimeError, ArithmeticError):
                return math.inf
            costs.append(tracking_cost(res))
        return float(np.mean(costs))


@dataclasses.dataclass
class TuningResult:
    controller: str
    gains: dict
    cost: float
    default_cost: float
    pso: PSOResult


def tune(controller: str, particles: int = 12, iterations: int = 10, seed: int = 0, duration: float = 10.0,
         trajectory: str = '1', executor_kind: str = 'process', scheduler: str | None = None,
         workers: int | None = None, progress: bool = True, engine: str = 'pybullet') -> TuningResult:
    space = search_space(controller)
    lower = np.array([b[0] for b in space.values()])
    upper = np.array([b[1] for b in space.values()])
    cost = GainCost(controller, trajectory, TUNING_SCENARIOS, duration, engine)
    start = np.array([default_gains()[controller][n] for n in space])       # the paper's / our defaults
    with make_executor(executor_kind, workers, scheduler) as (ex, n):
        res = pso(cost, lower, upper, particles=particles, iterations=iterations, seed=seed, executor=ex,
                  workers=n, progress=progress, initial=start[None], patience=max(3, iterations // 3),
                  label=f'tuning {controller}')
    return TuningResult(controller, cost.gains(res.x), res.cost, cost(np.clip(start, lower, upper)), res)


def write_gains_file(path, results: list[TuningResult], note: str = '') -> None:
    doc = {'note': note or 'PSO-tuned gains (scripts/tune_gains.py); cost: delta_ident.tuning.tracking_cost',
           'gains': {r.controller: r.gains for r in results},
           'cost': {r.controller: {'tuned': r.cost, 'default': r.default_cost} for r in results}}
    with open(path, 'w') as fh:
        yaml.safe_dump(doc, fh, sort_keys=False)
