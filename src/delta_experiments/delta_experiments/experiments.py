"""The paper's robustness study (Tables 3-6, Figs. 7-14) on our plant, and verdicts on its claims.

Every case is one offline run (``run_case``, picklable, so the matrix runs on
any executor: local processes or Dask). The noise scenario is repeated over
seeds and reported as mean +- std. Tables put our value beside the paper's
(position RMSE and the global norm in mm as in the paper; joint RMSE in rad;
torque in N m). Verdicts check each claim of the paper on our numbers and on
the paper's own table.
"""
from __future__ import annotations

import csv
import dataclasses
import pathlib

import numpy as np

from delta_control import law_api

from .paper_tables import CONTROLLERS, ROWS, TABLE_NUMBER, paper_value

SCENARIO_ORDER = ('nominal', 'disturbance', 'payload', 'noise')
TRAJECTORIES = (1, 2, 3)
DOWNSAMPLE = 10   # keep every 10th sample of the series for figures


@dataclasses.dataclass(frozen=True)
class Case:
    controller: str
    trajectory: int
    scenario: str
    seed: int = 0
    duration: float = 10.0
    gains: tuple = ()        # ((law, ((gain, value), ...)), ...) hashable form of a gains dict
    model: str = 'nominal'
    model_file: str = ''
    via_ros: bool = False    # through the ROS graph (bringup, lockstep) instead of the offline runner
    engine: str = 'pybullet'     # the plant's physics engine (delta_description.names.ENGINES)
    substeps: int = 1            # physics steps per control period
    integrator: str = 'Euler'    # MuJoCo's integrator (pybullet has one)


def gains_dict(case: Case) -> dict | None:
    return {law: dict(g) for law, g in case.gains} or None


def freeze_gains(gains: dict | None) -> tuple:
    return tuple((law, tuple(sorted(g.items()))) for law, g in sorted((gains or {}).items()))


def metric_row_values(m) -> dict:
    """Our metrics in the paper's rows and units."""
    out = {}
    for i in range(3):
        out[f'rmse_theta{i + 1}'] = m['rmse_joint'][i]
        out[f'rms_tau{i + 1}'] = m['rms_torque'][i]
        out[f'individual_norm{i + 1}'] = m['individual_norm'][i]
    for i, ax in enumerate('xyz'):
        out[f'rmse_{ax}_mm'] = m['rmse_position_mm'][i]
    out['global_norm'] = m['global_norm_mm']
    return out


def run_case_via_ros(case: Case) -> dict:
    """One lockstep run through the ROS graph (scripts/bringup.py): metrics only, no series."""
    import json
    import subprocess
    import sys
    import tempfile

    import yaml
    if case.model != 'nominal':
        raise ValueError('--via-ros runs use the nominal model')
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / 'metrics.json'
        cmd = [sys.executable, '-m', 'delta_bringup.bringup', '--controller', case.controller, '--trajectory', str(case.trajectory),
               '--scenario', case.scenario, '--seed', str(case.seed), '--duration', str(case.duration),
               '--metrics-json', str(out), '--engine', case.engine, '--substeps', str(case.substeps),
               '--integrator', case.integrator]
        if case.gains:
            gfile = pathlib.Path(tmp) / 'gains.yaml'
            gfile.write_text(yaml.safe_dump({'gains': gains_dict(case)}))
            cmd += ['--gains-file', str(gfile)]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f'bringup failed for {case}:\n{res.stderr[-2000:]}')
        metrics = json.loads(out.read_text())
    return {'case': case, 'rows': metric_row_values(metrics), 'series': None}


def run_case(case: Case) -> dict:
    """One offline run: metrics (paper rows) and downsampled series for the figures."""
    if case.via_ros:
        return run_case_via_ros(case)
    from delta_control.models import make_model
    from delta_description import load_robot

    from delta_sim.offline import run_offline
    robot = load_robot()
    model = make_model(robot, case.model, case.model_file or None)
    res = run_offline(case.controller, str(case.trajectory), case.scenario, case.duration, seed=case.seed,
                      gains=gains_dict(case), robot=robot, model=model, engine=case.engine,
                      substeps=case.substeps, integrator=case.integrator)
    s = slice(None, None, DOWNSAMPLE)
    series = {'t': res.t[s], 'p': res.p[s], 'p_d': res.reference.p[:len(res.t)][s],
              'e_joint1': (res.q[:, 0] - res.reference.q[:len(res.t), 0])[s], 'tau1': res.tau[s, 0]}
    return {'case': case, 'rows': metric_row_values(res.metrics.as_dict()), 'series': series}


def laws_in(agg) -> list[str]:
    """The laws a set of results holds: the paper's in its tables' order (FOSMC, SMC, PD), then the
    others in the registry's order (delta_control.law_api), then any other."""
    present = {k[2] if isinstance(k, tuple) else k['case'].controller for k in agg}
    order = list(CONTROLLERS) + [c for c in law_api.law_names() if c not in CONTROLLERS]
    return [c for c in order if c in present] + sorted(present - set(order))


def cases(controllers=None, trajectories=TRAJECTORIES, scenarios=SCENARIO_ORDER, seeds: int = 10,
          duration: float = 10.0, gains: dict | None = None, via_ros: bool = False, engine: str = 'pybullet',
          substeps: int = 1, integrator: str = 'Euler') -> list[Case]:
    """The study's cases: every scenario, trajectory and law (default: every installed law)."""
    controllers = law_api.law_names() if controllers is None else controllers
    frozen = freeze_gains(gains)
    out = []
    for sc in scenarios:
        for tr in trajectories:
            for c in controllers:
                for seed in (range(seeds) if sc == 'noise' else [0]):
                    out.append(Case(c, tr, sc, seed, duration, frozen, via_ros=via_ros, engine=engine,
                                    substeps=substeps, integrator=integrator))
    return out


def run_matrix(case_list: list[Case], executor=None, progress: bool = False) -> list[dict]:
    if executor is None:
        return [run_case(c) for c in case_list]
    futures = [executor.submit(run_case, c) for c in case_list]
    results = []
    bar = None
    if progress:
        import sys

        from tqdm import tqdm
        bar = tqdm(total=len(futures), desc='experiments', file=sys.stderr, leave=False)
    for f in futures:
        results.append(f.result())
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return results


def aggregate(results: list[dict]) -> dict:
    """{(scenario, trajectory, controller): {row: (mean, std, n)}}."""
    groups: dict = {}
    for r in results:
        c = r['case']
        groups.setdefault((c.scenario, c.trajectory, c.controller), []).append(r['rows'])
    out = {}
    for key, rows in groups.items():
        out[key] = {name: (float(np.mean([x[name] for x in rows])), float(np.std([x[name] for x in rows])),
                           len(rows)) for name in ROWS}
    return out


def _fmt(mean, std, n):
    return f'{mean:.4g} ± {std:.2g}' if n > 1 else f'{mean:.4g}'


def write_tables(agg: dict, out: pathlib.Path, error_bars: dict | None = None) -> list[pathlib.Path]:
    """Tables 3-6 as Markdown and CSV. ``error_bars`` ({(scenario, trajectory, controller): {row:
    relative error}}, delta_experiments.step_study.read_error_bars) adds each value's integration
    error at the plant's step to the cells it covers."""
    written = []
    error_bars = error_bars or {}
    for sc in SCENARIO_ORDER:
        if not any(k[0] == sc for k in agg):
            continue
        n = TABLE_NUMBER[sc]
        laws = laws_in(agg)
        md = [f'# Table {n} ({sc}): ours beside the paper\'s',
              '', 'Each cell: ours / paper (– where the paper has no such law). Joint RMSE in rad, position RMSE and global norm in mm '
              '(and mm/s), torque RMS in N m, individual norm from rad and rad/s.'
              + (' Noise: mean ± std over seeds.' if sc == 'noise' else '')
              + (' [±x %]: the integration error of our value at the plant\'s 1 ms physics step against a converged '
                 'step (results/step_study.md).' if any(k[0] == sc for k in error_bars) else ''), '']
        head = '| index |' + ''.join(f' traj {t} {c.upper()} |' for t in TRAJECTORIES for c in laws)
        md += [head, '|---|' + '---|' * (len(TRAJECTORIES) * len(laws))]
        rows_csv = [['index'] + [f'traj{t}_{c}_{w}' for t in TRAJECTORIES for c in laws
                                 for w in ('ours_mean', 'ours_std', 'paper')]]
        for row in ROWS:
            cells, csv_cells = [], [row]
            for t in TRAJECTORIES:
                for c in laws:
                    ours = agg.get((sc, t, c))
                    paper = paper_value(sc, row, t, c) if c in CONTROLLERS else float('nan')
                    paper_text = f'{paper:.4g}' if c in CONTROLLERS else '–'
                    paper_csv = paper if c in CONTROLLERS else ''
                    if ours is None:
                        cells.append(f' – / {paper_text}')
                        csv_cells += ['', '', paper_csv]
                    else:
                        mean, std, k = ours[row]
                        bar = error_bars.get((sc, t, c), {}).get(row)
                        shown = _fmt(mean, std, k) + (f' [±{100 * bar:.2g} %]' if bar is not None else '')
                        cells.append(f' {shown} / {paper_text}')
                        csv_cells += [mean, std, paper_csv]
            md.append(f'| {row} |' + ' |'.join(cells) + ' |')
            rows_csv.append(csv_cells)
        p_md, p_csv = out / f'table{n}_{sc}.md', out / f'table{n}_{sc}.csv'
        p_md.write_text('\n'.join(md) + '\n')
        with open(p_csv, 'w', newline='') as fh:
            csv.writer(fh).writerows(rows_csv)
        written += [p_md, p_csv]
    return written


CLAIMS = (
    ('lowest joint RMSE (all three joints)', ('rmse_theta1', 'rmse_theta2', 'rmse_theta3')),
    ('lowest position RMSE (x, y and z)', ('rmse_x_mm', 'rmse_y_mm', 'rmse_z_mm')),
    ('lowest individual norms (all three joints)', ('individual_norm1', 'individual_norm2', 'individual_norm3')),
    ('lowest global norm', ('global_norm',)),
    ('least RMS torque (all three joints)', ('rms_tau1', 'rms_tau2', 'rms_tau3')),
)


def _claim_holds(values: dict, rows) -> tuple[bool, list[str]]:
    """values: controller -> row -> number. FOSMC strictly lowest on every row?"""
    fails = [r for r in rows if not all(values['fosmc'][r] < values[c][r] for c in CONTROLLERS if c != 'fosmc')]
    return not fails, fails


def verdicts(agg: dict) -> str:
    lines = ['# Verdicts on the paper\'s claims ("FOSMC has the ...")', '',
             'For each scenario and trajectory: does the claim hold on our plant, and in the paper\'s own table?',
             '', '| scenario | claim | ours: holds on | ours: fails on (rows) | paper\'s table: holds on |',
             '|---|---|---|---|---|']
    for sc in SCENARIO_ORDER:
        if not any(k[0] == sc for k in agg):
            continue
        for text, rows in CLAIMS:
            ours_ok, ours_fail, paper_ok = [], [], []
            for t in TRAJECTORIES:
                if all((sc, t, c) in agg for c in CONTROLLERS):
                    ours = {c: {r: agg[(sc, t, c)][r][0] for r in ROWS} for c in CONTROLLERS}
                    ok, fails = _claim_holds(ours, rows)
                    (ours_ok if ok else ours_fail).append(f'{t}' if ok else f'{t} ({", ".join(fails)})')
                paper = {c: {r: paper_value(sc, r, t, c) for r in ROWS} for c in CONTROLLERS}
                if _claim_holds(paper, rows)[0]:
                    paper_ok.append(str(t))
            lines.append(f'| {sc} | {text} | {", ".join(ours_ok) or "none"} | {"; ".join(ours_fail) or "–"} '
                         f'| {", ".join(paper_ok) or "none"} |')
    laws = laws_in(agg)
    if set(laws) - set(CONTROLLERS):
        lines += ['', f'## The lowest value per row among every law run ({", ".join(c.upper() for c in laws)})', '',
                  'For each scenario and trajectory, the law with the lowest mean on each row group (ties: both).',
                  '', '| scenario | trajectory | ' + ' | '.join(text for text, _ in CLAIMS) + ' |',
                  '|---|---|' + '---|' * len(CLAIMS)]
        for sc in SCENARIO_ORDER:
            for t in TRAJECTORIES:
                if not all((sc, t, c) in agg for c in laws):
                    continue
                cells = []
                for _text, rows in CLAIMS:
                    best = [min(laws, key=lambda c: agg[(sc, t, c)][r][0]) for r in rows]
                    cells.append(', '.join(f'{r}: {b.upper()}' for r, b in zip(rows, best)))
                lines.append(f'| {sc} | {t} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def _claim_verdict(agg: dict, sc: str, rows) -> tuple[list[str], list[str]]:
    """(trajectories where the claim holds, where it fails with the failing rows) on one engine."""
    holds, fails = [], []
    for t in TRAJECTORIES:
        if all((sc, t, c) in agg for c in CONTROLLERS):
            ours = {c: {r: agg[(sc, t, c)][r][0] for r in ROWS} for c in CONTROLLERS}
            ok, failing = _claim_holds(ours, rows)
            (holds if ok else fails).append(str(t) if ok else f'{t} ({", ".join(failing)})')
    return holds, fails


def engine_comparison(aggs: dict, command: str = 'scripts/experiments.py --engine both') -> str:
    """Markdown: per scenario and claim, the verdict on each engine and whether they agree; then
    each case's global norm and position RMSE on each engine with the relative difference."""
    names = list(aggs)
    lines = ['# The paper study on two engines', '',
             f'The same runs on {" and ".join(names)} (`{command}`). A claim\'s '
             'verdict is the list of trajectories where it holds; "same" says whether the engines agree.', '',
             '| scenario | claim | ' + ' | '.join(f'{e}: holds on' for e in names) + ' | same |',
             '|---|---|' + '---|' * len(names) + '---|']
    for sc in SCENARIO_ORDER:
        if not all(any(k[0] == sc for k in agg) for agg in aggs.values()):
            continue
        for text, rows in CLAIMS:
            per = [_claim_verdict(aggs[e], sc, rows) for e in names]
            same = all(p[0] == per[0][0] for p in per)
            lines.append(f'| {sc} | {text} | ' + ' | '.join(', '.join(p[0]) or 'none' for p in per)
                         + f' | {"yes" if same else "**no**"} |')
    first, *others = names
    lines += ['', '## Values', '', 'Global norm (mm) and position RMSE x, y, z (mm) per case; the last column is the '
              'largest relative difference between the engines over these four rows.', '',
              '| scenario | trajectory | controller | ' + ' | '.join(f'{e}: global norm | {e}: RMSE x, y, z'
                                                              for e in names) + ' | max rel. difference |',
              '|---|---|---|' + '---|---|' * len(names) + '---|']
    keys = ('global_norm', 'rmse_x_mm', 'rmse_y_mm', 'rmse_z_mm')
    order = laws_in(aggs[first])
    for key in sorted(aggs[first], key=lambda k: (SCENARIO_ORDER.index(k[0]), k[1], order.index(k[2]))):
        if not all(key in aggs[e] for e in others):
            continue
        vals = {e: [aggs[e][key][r][0] for r in keys] for e in names}
        diff = max(abs(vals[e][i] - vals[first][i]) / abs(vals[first][i]) for e in others for i in range(4))
        cells = ' | '.join(f'{vals[e][0]:.4f} | {vals[e][1]:.4f}, {vals[e][2]:.4f}, {vals[e][3]:.4f}' for e in names)
        lines.append(f'| {key[0]} | {key[1]} | {key[2]} | {cells} | {100 * diff:.2f} % |')
    return '\n'.join(lines) + '\n'


def write_figures(results: list[dict], out: pathlib.Path) -> list[pathlib.Path]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    pick = {}
    for r in results:
        c = r['case']
        if c.seed == 0 and r['series'] is not None:
            pick[(c.scenario, c.trajectory, c.controller)] = r['series']
    laws = laws_in(results)
    colours = {c: law_api.colour(c) for c in laws}
    written = []
    kinds = {'tracking': 'platform path (mm)', 'x_error': 'x position error (mm)',
             'joint1_error': 'joint 1 error (rad)', 'joint1_torque': 'joint 1 torque (N m)'}
    for sc in SCENARIO_ORDER:
        for kind, label in kinds.items():
            if not any(k[0] == sc for k in pick):
                continue
            fig = plt.figure(figsize=(15, 4.6))
            for j, t in enumerate(TRAJECTORIES):
                ax = fig.add_subplot(1, 3, j + 1, projection='3d' if kind == 'tracking' else None)
                for c in laws:
                    s = pick.get((sc, t, c))
                    if s is None:
                        continue
                    if kind == 'tracking':
                        ax.plot(*(1e3 * s['p']).T, color=colours[c], lw=0.8, label=c.upper())
                    else:
                        y = {'x_error': 1e3 * (s['p'][:, 0] - s['p_d'][:, 0]), 'joint1_error': s['e_joint1'],
                             'joint1_torque': s['tau1']}[kind]
                        ax.plot(s['t'], y, color=colours[c], lw=0.8, label=c.upper())
                s = next((pick[(sc, t, c)] for c in laws if (sc, t, c) in pick), None)
                if kind == 'tracking' and s is not None:
                    ax.plot(*(1e3 * s['p_d']).T, 'k--', lw=0.8, label='reference')
                    ax.set_xlabel('x (mm)'), ax.set_ylabel('y (mm)'), ax.set_zlabel('z (mm)')
                    zc = 1e3 * float(np.mean(s['p_d'][:, 2]))
                    span = max(10.0, 1e3 * float(np.ptp(s['p_d'][:, 2])))   # no sub-mm z axis
                    ax.set_zlim(zc - span, zc + span)
                else:
                    ax.set_xlabel('t (s)'), ax.set_ylabel(label)
                    ax.grid(True, alpha=0.3)
                ax.set_title(f'({"abc"[j]}) trajectory {t}' + ('' if s is not None else ': not run'))
                if s is not None:
                    ax.legend(fontsize=8)
            fig.suptitle(f'{label}, scenario: {sc}')
            fig.tight_layout()
            path = out / f'{sc}_{kind}.png'
            fig.savefig(path, dpi=90)
            plt.close(fig)
            written.append(path)
    return written
