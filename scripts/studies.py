#!/usr/bin/env python3
"""Two studies beyond the paper, on the offline runner (results/studies.md).

(a) FOSMC sensitivity to alpha over (0, 1) on each trajectory, against SMC with
    the same surface gain: does the fractional term buy anything, and where?
(b) each controller with each model (nominal; the physical base parameters
    identified by least squares; the paper's 14-parameter regression model
    identified by PSO on Eq. 17, both from an offline run on trajectory 1), on
    each trajectory: what model error costs each law.

    scripts/studies.py [--out results] [--duration 10] [--workers N | --scheduler ADDR]
"""
import argparse
import pathlib
import sys
import time

import numpy as np

from delta_experiments import experiments as E
from delta_sim.offline import run_offline
from delta_control.law_api import PAPER_LAWS, default_gains
from delta_description import load_robot
from delta_ident import identify as I
from delta_ident.executors import make_executor

ALPHAS = (0.05, 0.1, 0.2327, 0.4, 0.6, 0.8, 0.95)


def identified_models(out: pathlib.Path, duration: float) -> dict:
    robot = load_robot()
    res = run_offline('fosmc', '1', 'nominal', duration)
    effort = np.vstack([np.zeros(3), res.tau[:-1]])
    data = I.regression_data(robot, res.t, res.q, res.qd, effort, name='spiral1')
    # physical model: least squares; the paper's model: PSO on Eq. 17 as the paper does (bounded: its
    # unconstrained least-squares fit on spiral 1 has a negative X1, i.e. a negative inertia)
    fits = {'identified': I.fit_least_squares(robot, data, 'lumped'),
            'paper': I.fit_paper_pso(robot, data, I.fit_least_squares(robot, data, 'paper'), seed=0)}
    paths = {}
    for kind, fit in fits.items():
        paths[kind] = out / f'{kind}_model.yaml'
        fit.write(paths[kind])
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default='results')
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--workers', type=int)
    ap.add_argument('--scheduler')
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    (out / 'models').mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    models = identified_models(out / 'models', args.duration)
    kp = default_gains()['fosmc']['kp']
    alpha_cases = [E.Case('fosmc', t, 'nominal', 0, args.duration,
                          E.freeze_gains({'fosmc': dict(default_gains()['fosmc'], alpha=a)}))
                   for t in E.TRAJECTORIES for a in ALPHAS]
    alpha_cases += [E.Case('smc', t, 'nominal', 0, args.duration,
                           E.freeze_gains({'smc': dict(default_gains()['smc'], lam=kp)})) for t in E.TRAJECTORIES]
    model_cases = [E.Case(c, t, 'nominal', 0, args.duration, (), m, str(models.get(m, '')))
                   for m in ('nominal', 'identified', 'paper') for c in PAPER_LAWS for t in E.TRAJECTORIES]
    with make_executor('process', args.workers, args.scheduler) as (ex, n):
        print(f'studies: {len(alpha_cases) + len(model_cases)} runs on {n} worker(s)', file=sys.stderr)
        alpha_res = E.run_matrix(alpha_cases, ex)
        model_res = E.run_matrix(model_cases, ex)
    lines = ['# Studies beyond the paper', '',
             f'Produced by `scripts/studies.py --duration {args.duration}` in {time.monotonic() - t0:.0f} s.', '',
             f'## (a) FOSMC alpha sensitivity (K_p = {kp}, other gains as default), nominal scenario', '',
             'Global norm (mm, mm/s) and joint-1 RMSE (rad). The SMC row uses lambda = K_p: the same surface '
             'without the fractional term.', '',
             '| controller | alpha | ' + ' | '.join(f'traj {t} global norm | traj {t} RMSE theta1' for t in E.TRAJECTORIES)
             + ' |', '|---|---|' + '---|---|' * 3]
    rows = {}
    for r in alpha_res:
        c = r['case']
        key = ('smc', '–') if c.controller == 'smc' else ('fosmc', dict(dict(c.gains)['fosmc'])['alpha'])
        rows.setdefault(key, {})[c.trajectory] = r['rows']
    for (ctrl, a), by_t in sorted(rows.items(), key=lambda kv: (kv[0][0] == 'smc', str(kv[0][1]))):
        lines.append(f'| {ctrl} | {a} | ' + ' | '.join(f'{by_t[t]["global_norm"]:.4g} | {by_t[t]["rmse_theta1"]:.3e}'
                                                     for t in E.TRAJECTORIES) + ' |')
    lines += ['', '## (b) controller x model (nominal scenario)', '',
              'Global norm (mm, mm/s). Models identified from an offline spiral-1 run (physical: least '
              'squares; paper: PSO on Eq. 17), in `results/models/`.', '',
              '| model | controller | ' + ' | '.join(f'traj {t}' for t in E.TRAJECTORIES) + ' |',
              '|---|---|---|---|---|']
    table = {}
    for r in model_res:
        c = r['case']
        table.setdefault((c.model, c.controller), {})[c.trajectory] = r['rows']['global_norm']
    for (m, c), by_t in table.items():
        lines.append(f'| {m} | {c} | ' + ' | '.join(f'{by_t[t]:.4g}' for t in E.TRAJECTORIES) + ' |')
    text = '\n'.join(lines) + '\n'
    (out / 'studies.md').write_text(text)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
