"""The physics step study: how much of each reported metric is integration error (no ROS).

Every law x spiral x scenario (nominal, disturbance) runs at 1, 2, 4, 8, 16 physics substeps
per 1 ms control period on each engine (pybullet: semi-implicit Euler, its only integrator;
MuJoCo: semi-implicit Euler, and implicitfast and RK4 at the coarse steps), against a converged reference: MuJoCo's RK4 at ``REFERENCE_SUBSTEPS``
substeps (0.25 ms), itself checked against RK4 at 16 substeps (0.0625 ms). For each metric row of
the paper's tables the study reports the relative deviation from the reference, the largest over
the cases, and the default step's deviation per case: the error bars of Tables 3 and 4
(``scripts/experiments.py --error-bars results/step_study.json``).

Two independent plants of one robot (pybullet's rigid MLCP solve, MuJoCo's soft constraints)
converge to slightly different limits; the difference between them at a converged step is part
of what the study shows.
"""
from __future__ import annotations

import dataclasses
import json

from .experiments import CONTROLLERS, TRAJECTORIES, metric_row_values
from .paper_tables import ROWS

SUBSTEPS = (1, 2, 4, 8, 16)
SCENARIOS = ('nominal', 'disturbance')
REFERENCE = ('mujoco', 'RK4', 4)           # engine, integrator, substeps of the converged reference
CHECK = ('mujoco', 'RK4', 16)              # the reference's own convergence check
# pybullet has one integrator (semi-implicit Euler); MuJoCo's others at the coarse steps
CONFIGS = (tuple(('pybullet', 'Euler', n) for n in SUBSTEPS) + tuple(('mujoco', 'Euler', n) for n in SUBSTEPS)
           + (('mujoco', 'implicitfast', 1), ('mujoco', 'RK4', 1), ('mujoco', 'RK4', 2)))
TOLERANCE = 0.01                           # a metric is converged within 1 % of the reference
LABEL = {'pybullet': 'pybullet', 'mujoco': 'MuJoCo'}


@dataclasses.dataclass(frozen=True)
class StepCase:
    controller: str
    trajectory: int
    scenario: str
    engine: str
    integrator: str
    substeps: int
    duration: float = 10.0


def run_step_case(case: StepCase) -> dict:
    """One offline run; its paper-row metrics."""
    from delta_sim.offline import run_offline
    res = run_offline(case.controller, str(case.trajectory), case.scenario, case.duration, engine=case.engine,
                      substeps=case.substeps, integrator=case.integrator)
    return {'case': case, 'rows': metric_row_values(res.metrics.as_dict())}


def step_cases(duration: float = 10.0, controllers=CONTROLLERS, trajectories=TRAJECTORIES,
               scenarios=SCENARIOS, check_cases: int = 1) -> list[StepCase]:
    """Every configuration and the reference for each case; the 16-substep RK4 check for the
    first ``check_cases`` cases."""
    out = []
    k = 0
    for sc in scenarios:
        for t in trajectories:
            for c in controllers:
                for engine, integrator, n in CONFIGS + (REFERENCE,) + ((CHECK,) if k < check_cases else ()):
                    out.append(StepCase(c, t, sc, engine, integrator, n, duration))
                k += 1
    return out


def deviations(results: list[dict]) -> dict:
    """{(engine, integrator, substeps): {(scenario, trajectory, controller): {row: relative
    deviation from the reference}}}."""
    ref = {}
    for r in results:
        c = r['case']
        if (c.engine, c.integrator, c.substeps) == REFERENCE:
            ref[(c.scenario, c.trajectory, c.controller)] = r['rows']
    out: dict = {}
    for r in results:
        c = r['case']
        config = (c.engine, c.integrator, c.substeps)
        if config == REFERENCE:
            continue
        base = ref[(c.scenario, c.trajectory, c.controller)]
        out.setdefault(config, {})[(c.scenario, c.trajectory, c.controller)] = {
            row: abs(r['rows'][row] - base[row]) / abs(base[row]) for row in ROWS}
    return out


def worst(dev: dict, config) -> dict:
    """{row: the largest relative deviation over the cases} of one configuration."""
    return {row: max(case[row] for case in dev[config].values()) for row in ROWS}


def converged_substeps(dev: dict, engine: str) -> int | None:
    """The fewest substeps at which every row of every case is within TOLERANCE (None: never)."""
    for n in SUBSTEPS:
        if all(v <= TOLERANCE for v in worst(dev, (engine, 'Euler', n)).values()):
            return n
    return None


def report(dev: dict, wall_s: float, runs: int, duration: float = 10.0, workers: int = 1) -> str:
    """The Markdown report (results/step_study.md)."""
    ref = f'{LABEL[REFERENCE[0]]} {REFERENCE[1]} at {1.0 / REFERENCE[2]:g} ms'
    lines = ['# Physics step study', '',
             f'Produced by `scripts/step_study.py` ({runs} offline runs of {duration:g} s in {wall_s:.0f} s on {workers} worker(s)): every law x '
             f'spiral x {{{", ".join(SCENARIOS)}}} at 1-16 physics substeps per 1 ms control period on both engines, '
             f'each metric row of the paper\'s tables against the converged reference ({ref}). Cells: the largest '
             'relative deviation over the 18 cases, in %. Bold: above 1 %.', '']
    check = dev.get(CHECK)
    if check:
        w = max(max(v.values()) for v in check.values())
        lines += [f'The reference is converged: {LABEL[CHECK[0]]} {CHECK[1]} at {1.0 / CHECK[2]:g} ms differs from it by '
                  f'at most {100 * w:.2g} % on any row of the case(s) checked ({len(check)}).', '']
    configs = [c for c in CONFIGS if c in dev]
    lines += ['| row | ' + ' | '.join(f'{LABEL[e]}{"" if i == "Euler" else " " + i} {1.0 / n:g} ms'
                                      for e, i, n in configs) + ' |',
              '|---|' + '---|' * len(configs)]
    table = {c: worst(dev, c) for c in configs}
    for row in ROWS:
        cells = []
        for c in configs:
            v = 100 * table[c][row]
            cells.append(f'**{v:.3g}**' if v > 100 * TOLERANCE else f'{v:.3g}')
        lines.append(f'| {row} | ' + ' | '.join(cells) + ' |')
    lines += ['']
    for engine in ('pybullet', 'mujoco'):
        n = converged_substeps(dev, engine)
        lines.append(f'- {LABEL[engine]}: every row of every case within 1 % of the reference '
                     + (f'from {n} substeps ({1.0 / n:g} ms) on.' if n else 'at no step tried (see the table).'))
    default = ('pybullet', 'Euler', 1)
    over = sorted({row for case in dev[default].values() for row, v in case.items() if v > TOLERANCE})
    lines += [f'- At the default step (pybullet, 1 ms) the rows above 1 % in some case: {", ".join(over) or "none"}. '
              'Their digits beyond the error bar in Tables 3 and 4 are integration error.', '']
    return '\n'.join(lines) + '\n'


def error_bars(dev: dict, config=('pybullet', 'Euler', 1)) -> dict:
    """{'scenario/trajectory/controller': {row: relative deviation}} of one configuration (JSON-ready)."""
    return {f'{sc}/{t}/{c}': rows for (sc, t, c), rows in dev[config].items()}


def write_error_bars(dev: dict, path, config=('pybullet', 'Euler', 1)) -> None:
    payload = {'config': {'engine': config[0], 'integrator': config[1], 'substeps': config[2]},
               'reference': {'engine': REFERENCE[0], 'integrator': REFERENCE[1], 'substeps': REFERENCE[2]},
               'relative_error': error_bars(dev, config)}
    with open(path, 'w') as fh:
        json.dump(payload, fh, indent=1, sort_keys=True)


def read_error_bars_config(path) -> tuple[str, int]:
    """(engine, substeps) the error bars of a write_error_bars file were measured for."""
    with open(path) as fh:
        config = json.load(fh)['config']
    return config['engine'], int(config['substeps'])


def read_error_bars(path) -> dict:
    """{(scenario, trajectory, controller): {row: relative error}} from write_error_bars' file."""
    with open(path) as fh:
        data = json.load(fh)['relative_error']
    out = {}
    for key, rows in data.items():
        sc, t, c = key.split('/')
        out[(sc, int(t), c)] = {row: float(v) for row, v in rows.items()}
    return out


def summary_of(dev: dict) -> dict:
    """A compact JSON-able summary: the worst deviation per configuration and row."""
    return {f'{e}/{i}/{n}': {row: float(v) for row, v in worst(dev, (e, i, n)).items()} for e, i, n in dev}

