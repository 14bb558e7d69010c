r"""Identification of the dynamic model from recorded runs (no ROS).

Regression data (:func:`regression_data`): from ``/joint_states`` (what a
real drive reports: position, velocity and the applied torque as effort).
theta and theta_dot are low-passed with a zero-phase Butterworth filter
(``scipy.signal.filtfilt``, order 4, default cut-off 20 Hz: the spirals live
below 1 Hz, the Eq. 36 disturbance at 80 Hz), theta_ddot is the central
difference of the filtered velocity, filtered again the same way; x, y, z
come from fkine. The effort reported with state k was applied over
[t_{k-1}, t_k], so torque sample k is paired with the state at k-1 (and the
acceleration centred there). The first and last 0.25 s are dropped (filter
edges).

Estimators (the paper estimates on trajectory 1 and validates on 2 and 3):

* the paper's 14-parameter model (Eq. 15-16, corrected, see
  delta_description.regressors) by least squares and by PSO on the cost of
  Eq. 17, :math:`E = \frac1N\sum_i \sqrt{e_1(i)^2 + e_2(i)^2 + e_3(i)^2}`;
* the physical base parameters [I_a, m_t, g_m, f_v, f_c] by least squares.

For each: Eq. 17 cost, per-joint torque RMSE, condition number of the
(column-scaled) regressor, and which parameters the data identify (the
right-singular vectors of negligible singular values name the parameter
combinations the data cannot see).
"""
from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import yaml
from scipy.signal import butter, filtfilt

from delta_description import DeltaRobot, fkine
from delta_description.names import JOINT_STATES
from delta_description.regressors import (PAPER_PARAMETER_NAMES, PHYSICAL_PARAMETER_NAMES,
                                          paper_regressor, physical_regressor, stack_rows)

from .bags import BagError, read_bag, require_topics
from .pso import PSOResult, pso

EDGE = 0.25   # s trimmed at both ends (filter transients)
MIN_SAMPLES = 100   # joint states needed for a fit, before and after the trim


@dataclasses.dataclass
class RegressionData:
    name: str
    t: np.ndarray      # s (N,)
    q: np.ndarray      # rad (N, 3)
    qd: np.ndarray     # rad/s
    qdd: np.ndarray    # rad/s^2
    p: np.ndarray      # m
    tau: np.ndarray    # N m

    def __len__(self):
        return self.t.shape[0]


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    b, a = butter(order, cutoff_hz * 2 * dt)
    return filtfilt(b, a, x, axis=0)


def regression_data(robot: DeltaRobot, t, q, qd, effort, name: str = 'run', cutoff_hz: float = 20.0) -> RegressionData:
    """Build the regression data from joint-state samples (see the module docstring)."""
    t, q, qd, effort = (np.asarray(a, dtype=float) for a in (t, q, qd, effort))
    if len(t) < MIN_SAMPLES:
        raise ValueError(f'{name}: need at least {MIN_SAMPLES} joint-state samples, got {len(t)}')
    bad = ~(np.isfinite(t) & np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(qd), axis=1)
            & np.all(np.isfinite(effort), axis=1))
    if bad.any():
        raise ValueError(f'{name}: {int(bad.sum())} of {len(t)} joint states hold a non-finite number '
                         f'(the first at t = {t[np.argmax(bad)]:.4g} s): the filter needs every sample')
    dt = float(np.median(np.diff(t)))
    if not dt > 0 or np.max(np.abs(np.diff(t) - dt)) > 1e-6 * max(dt, 1e-9) + 1e-12:
        raise ValueError(f'{name}: joint states are not evenly sampled (needed for the zero-phase filter)')
    qf, qdf = lowpass(q, dt, cutoff_hz), lowpass(qd, dt, cutoff_hz)
    qdd = lowpass(np.gradient(qdf, dt, axis=0), dt, cutoff_hz)
    # effort[k] was applied over [t_{k-1}, t_k]: pair it with state k-1
    tau = effort[1:]
    qf, qdf, qdd, ts = qf[:-1], qdf[:-1], qdd[:-1], t[:-1]
    keep = (ts >= ts[0] + EDGE) & (ts <= ts[-1] - EDGE)
    qf, qdf, qdd, ts, tau = qf[keep], qdf[keep], qdd[keep], ts[keep], tau[keep]
    if len(ts) < MIN_SAMPLES:
        raise ValueError(f'{name}: {len(ts)} joint-state samples left after dropping {EDGE} s at each end (the '
                         f'filter\'s edges) of {len(t)}; need at least {MIN_SAMPLES}: record a longer run')
    return RegressionData(name, ts, qf, qdf, qdd, fkine(robot, qf), tau)


def regression_data_from_bag(robot: DeltaRobot, path, cutoff_hz: float = 20.0) -> RegressionData:
    data = read_bag(path, topics=[JOINT_STATES])
    require_topics(data, [JOINT_STATES], path)
    js = data[JOINT_STATES]
    names = list(js.messages[0].name)
    if sorted(names) != sorted(robot.joint_names):
        raise BagError(f'{path}: joint names {names} are not the robot\'s {list(robot.joint_names)}')
    perm = [names.index(n) for n in robot.joint_names]
    # resent (duplicate) lockstep states: keep the first of each stamp
    _, first = np.unique(js.stamp, return_index=True)
    msgs = [js.messages[i] for i in first]
    grab = lambda field: np.array([np.asarray(getattr(m, field))[perm] for m in msgs])
    return regression_data(robot, js.stamp[first], grab('position'), grab('velocity'), grab('effort'),
                           name=pathlib.Path(path).name, cutoff_hz=cutoff_hz)


# --- cost and error figures ---------------------------------------------------------
def eq17_cost(tau_model: np.ndarray, tau: np.ndarray) -> float:
    """E = mean over samples of the Euclidean norm of the 3 joint torque errors (N m)."""
    return float(np.mean(np.linalg.norm(tau_model - tau, axis=1)))


def torque_rmse(tau_model, tau) -> np.ndarray:
    return np.sqrt(np.mean((tau_model - tau) ** 2, axis=0))


def conditioning(A: np.ndarray, rel_tol: float = 1e-6):  # rel_tol = RCOND
    """Condition number of the column-scaled regressor, and the unidentifiable directions."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    _, sv, vt = np.linalg.svd(A / scale, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float('inf')
    null = vt[sv < rel_tol * sv[0]]
    return cond, sv, null


@dataclasses.dataclass
class Fit:
    model: str                  # 'paper' or 'lumped'
    method: str                 # 'least squares' or 'PSO'
    names: tuple
    params: np.ndarray
    cost: float                 # Eq. 17 on the estimation data
    rmse: np.ndarray            # per joint, N m
    cond: float
    unidentifiable: list        # text, one entry per null direction
    pso: PSOResult | None = None

    def predict(self, robot: DeltaRobot, data: RegressionData) -> np.ndarray:
        if self.model == 'paper':
            return paper_regressor(data.q, data.qdd, data.p) @ self.params
        return physical_regressor(robot, data.q, data.qd, data.qdd) @ self.params

    def write(self, path) -> None:
        """The parameter file delta_controller loads (``model:=identified`` or ``paper``)."""
        doc = {'model': self.model, 'method': self.method,
               'parameters': {n: float(v) for n, v in zip(self.names, self.params)},
               'estimation_cost_eq17': self.cost}
        pathlib.Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))


def _describe_null(null, names) -> list:
    out = []
    for v in null:
        big = np.argsort(-np.abs(v))[:4]
        out.append(' + '.join(f'{v[i]:+.2f} {names[i]}' for i in big if abs(v[i]) > 0.05))
    return out


RCOND = 1e-6   # relative singular-value cut-off: directions below it are "not identified"


def _lstsq(A, b):
    """Least squares in column-scaled coordinates, truncated at RCOND: the unidentified
    combinations are set to zero (minimum norm) instead of being fitted to noise."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    x, *_ = np.linalg.lstsq(A / scale, b, rcond=RCOND)
    return x / scale


def fit_least_squares(robot: DeltaRobot, data: RegressionData, model: str) -> Fit:
    if model == 'paper':
        Y, names = paper_regressor(data.q, data.qdd, data.p), PAPER_PARAMETER_NAMES
    elif model == 'lumped':
        Y, names = physical_regressor(robot, data.q, data.qd, data.qdd), PHYSICAL_PARAMETER_NAMES
    else:
        raise ValueError(f'unknown model {model!r}; valid: paper, lumped')
    A, b = stack_rows(Y), data.tau.reshape(-1)
    params = _lstsq(A, b)
    pred = Y @ params
    cond, _, null = conditioning(A)
    return Fit(model, 'least squares', names, params, eq17_cost(pred, data.tau), torque_rmse(pred, data.tau),
               cond, _describe_null(null, names))


class PaperCost:
    """Eq. 17 for a swarm of paper-model parameter vectors (vectorized; picklable)."""

    def __init__(self, data: RegressionData):
        self.Y = paper_regressor(data.q, data.qdd, data.p)     # (N, 3, 14)
        self.tau = data.tau

    def __call__(self, X: np.ndarray) -> np.ndarray:
        pred = np.einsum('nij,pj->pni', self.Y, X)             # (P, N, 3)
        return np.mean(np.linalg.norm(pred - self.tau[None], axis=2), axis=1)


def fit_paper_pso(robot: DeltaRobot, data: RegressionData, reference: Fit | None = None, seed: int = 0,
                  particles: int = 60, iterations: int = 400, progress: bool = False) -> Fit:
    """The paper's method: PSO on Eq. 17. Bounds: +-3x the least-squares magnitudes (or 0.1)."""
    ref = reference or fit_least_squares(robot, data, 'paper')
    half = np.maximum(3.0 * np.abs(ref.params), 0.05)
    lower, upper = -half, half
    lower[0] = 0.0                                   # X1 is an inertia
    cost = PaperCost(data)
    res = pso(cost, lower, upper, particles=particles, iterations=iterations, seed=seed, vectorized=True,
              progress=progress, label='PSO (Eq. 17)')
    pred = paper_regressor(data.q, data.qdd, data.p) @ res.x
    return Fit('paper', 'PSO', PAPER_PARAMETER_NAMES, res.x, res.cost, torque_rmse(pred, data.tau), ref.cond,
               ref.unidentifiable, res)


def validate(fit: Fit, robot: DeltaRobot, data: RegressionData) -> tuple[float, np.ndarray]:
    """(Eq. 17 cost, per-joint RMSE) of a fit on other data."""
    pred = fit.predict(robot, data)
    return eq17_cost(pred, data.tau), torque_rmse(pred, data.tau)


def table(fits: list[Fit], robot: DeltaRobot, validation: list[RegressionData]) -> str:
    """A Markdown report: parameters laid out like the paper's Table 1, then the error figures."""
    lines = []
    paper_fits = [f for f in fits if f.model == 'paper']
    if paper_fits:
        lines += ['| parameter | ' + ' | '.join(f'paper model, {f.method}' for f in paper_fits) + ' |',
                  '|---|' + '---|' * len(paper_fits)]
        for k, name in enumerate(PAPER_PARAMETER_NAMES):
            lines.append(f'| {name} | ' + ' | '.join(f'{f.params[k]:.4e}' for f in paper_fits) + ' |')
        lines.append('')
    lumped = [f for f in fits if f.model == 'lumped']
    for f in lumped:
        lines += ['| physical parameter | estimate |', '|---|---|']
        lines += [f'| {n} | {v:.5g} |' for n, v in zip(f.names, f.params)]
        lines.append('')
    header = '| model | method | Eq. 17 cost (N m) | torque RMSE per joint (N m) | cond | ' + \
             ' | '.join(f'Eq. 17 on {d.name}' for d in validation) + ' |'
    lines += [header, '|---' * (5 + len(validation)) + '|']
    for f in fits:
        val = ' | '.join(f'{validate(f, robot, d)[0]:.4e}' for d in validation)
        lines.append(f'| {f.model} | {f.method} | {f.cost:.4e} | ' + ', '.join(f'{v:.3e}' for v in f.rmse)
                     + f' | {f.cond:.3g} | {val} |')
    for f in fits:
        if f.unidentifiable and f.method == 'least squares':
            lines.append('')
            lines.append(f'{f.model} model: the data do not identify ' + '; '.join(f.unidentifiable)
                         + ' (these combinations are ~0 in every sample; least squares returns the minimum-norm '
                           'solution, PSO an arbitrary point along them).')
    return '\n'.join(lines)
