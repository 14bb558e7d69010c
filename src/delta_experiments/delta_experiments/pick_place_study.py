"""The pick-and-place study (no ROS): every installed law on the standard cycle
(delta_control.timing.standard_cycle) at fractions of the time-optimal speed, with and without the
paper's payload, on both physics engines, through the offline runner (the lockstep graph's
computation), along the blended leg and the fastest smooth leg (delta_control.leg_shapes). Which
law keeps the place-point error under 0.1 mm at the highest speed, and how many cycles a minute?"""
from __future__ import annotations

import dataclasses

import numpy as np

from delta_control.law_api import law_names
from delta_control.leg_shapes import PATHS
from delta_control.timing import EFFORT_FRACTION, cycle_metrics, plan_cycle, standard_cycle
from delta_description import load_robot
from delta_description.dynamics import DeltaDynamics
from delta_description.names import ENGINES

SPEEDS = (0.5, 0.75, 0.9, 1.0)
SCENARIOS = ('nominal', 'payload')
STUDY_PATHS = ('blended', 'smooth')     # 'fastest' is one of the two
# the smooth leg's steepness against the place error: fosmc, pybullet, nominal, at these speeds,
# along the leg with each ratio (inner 0.5, timed, not searched)
SWEEP_RATIOS, SWEEP_SPEEDS, SWEEP_INNER = (0.05, 0.3, 1.0, 3.0), (0.5, 1.0), 0.5
TOLERANCE_MM = 0.1          # the place-point error the study asks for
CYCLES = 5
TAIL_S = 0.2


@dataclasses.dataclass(frozen=True)
class Case:
    law: str
    speed: float
    scenario: str
    engine: str
    effort_fraction: float = EFFORT_FRACTION     # what the planner may use of the effort limit
    path: str = 'blended'                        # the leg's shape (delta_control.leg_shapes.PATHS)
    ratio: float | None = None                   # smooth: this ratio at SWEEP_INNER, not the search's


def cases(laws=None, effort_fraction: float = EFFORT_FRACTION, paths=STUDY_PATHS) -> list[Case]:
    for path in paths:
        if path not in PATHS:
            raise ValueError(f'path {path!r} is not one of {", ".join(PATHS)}')
    return [Case(law, speed, scenario, engine, effort_fraction, path) for path in paths for engine in ENGINES
            for scenario in SCENARIOS for law in (laws or law_names()) for speed in SPEEDS]


def sweep_cases(effort_fraction: float = EFFORT_FRACTION) -> list[Case]:
    return [Case('fosmc', speed, 'nominal', 'pybullet', effort_fraction, 'smooth', ratio)
            for ratio in SWEEP_RATIOS for speed in SWEEP_SPEEDS]


def _plan(robot, case: Case):
    from delta_control.leg_shapes import LegShape
    from delta_control.motion import Limits
    from delta_control.timing import CyclePlan, time_leg_shape
    dynamics, cycle = DeltaDynamics(robot), standard_cycle(robot)
    if case.ratio is None:
        return plan_cycle(robot, dynamics, cycle, case.effort_fraction, path=case.path)
    shape = LegShape(cycle.pick, cycle.place, cycle.lift, case.ratio, SWEEP_INNER)
    return CyclePlan(cycle, time_leg_shape(robot, dynamics, shape, Limits.of(robot, case.effort_fraction)), shape)


def run_case(case: Case) -> dict:
    from delta_sim.offline import run_offline
    robot = load_robot()
    plan = _plan(robot, case)
    n = int(round((CYCLES * plan.cycle_time(case.speed) + TAIL_S) / 1e-3))
    t = np.arange(n + 1) * 1e-3
    ref = plan.reference(robot, t, case.speed, CYCLES)
    res = run_offline(case.law, scenario=case.scenario, engine=case.engine, reference=ref, robot=robot)
    m = cycle_metrics(plan, res.t, res.p, ref.p[:len(res.t)], res.tau, case.speed, CYCLES)
    c = plan.cycle
    return {**dataclasses.asdict(case), 'pick': list(c.pick), 'place': list(c.place), 'lift': c.lift,
            'max_place_error_mm': m['max_place_error_mm'],
            'peak_torque_nm': m['peak_torque_nm'], 'saturated': bool(res.saturated.any()),
            'cycle_time_s': m['cycle_time_s'], 'cycles_per_minute': m['cycles_per_minute'],
            'bound_s': plan.cycle_time(1.0), 'max_position_error_mm': m['max_position_error_mm'],
            'shape': None if plan.shape is None else {'ratio': plan.shape.ratio, 'inner': plan.shape.inner}}


def _paths(rows):
    return list(dict.fromkeys(r.get('path', 'blended') for r in rows))


def _studied(rows):
    """The rows of the main grid (not the shape sweep)."""
    return [r for r in rows if r.get('ratio') is None]


def verdicts(rows: list[dict]) -> dict:
    """(path, engine, scenario) -> the row of the fastest run within TOLERANCE_MM (None: no run)."""
    out, rows = {}, _studied(rows)
    for path in _paths(rows):
        for engine in ENGINES:
            for scenario in SCENARIOS:
                ok = [r for r in rows if (r.get('path', 'blended'), r['engine'], r['scenario']) ==
                      (path, engine, scenario) and r['max_place_error_mm'] < TOLERANCE_MM]
                out[(path, engine, scenario)] = max(ok, key=lambda r: (r['cycles_per_minute'],
                                                                        -r['max_place_error_mm']), default=None)
    return out


def _row(rows, path, engine, scenario, law, speed):
    return next(r for r in rows if (r.get('path', 'blended'), r['engine'], r['scenario'], r['law'], r['speed']) ==
                (path, engine, scenario, law, speed))


def report(rows: list[dict], command: str, stamp: str) -> str:
    from delta_control.leg_shapes import LegShape
    rows, sweep = _studied(rows), [r for r in rows if r.get('ratio') is not None]
    laws, paths = list(dict.fromkeys(r['law'] for r in rows)), _paths(rows)
    first = rows[0]
    across = np.linalg.norm(np.subtract(first['place'], first['pick']))
    lines = ['# Pick and place: which law keeps the place point within 0.1 mm, how fast', '',
             f'Generated by `{command}` ({stamp}). The standard 25/305/25 mm cycle scaled to the reference '
             'robot (delta_control.timing.standard_cycle), timed time-optimally at '
             f'{100 * first["effort_fraction"]:.0f} % of the effort limit: {across * 1e3:.1f} mm across at '
             f'z = {first["pick"][2]:.3f} m, {first["lift"] * 1e3:.1f} mm up, {CYCLES} cycles at the '
             'time-optimal speed, then slowed to each fraction of it. Place error: distance of the platform to '
             'the place point at the instant the reference arrives there (no dwell), the worst of the cycles; '
             'offline runner (the lockstep computation), `payload`: the paper\'s 0.5 kg the model does not '
             'know. `*`: the motors saturated.', '',
             '## The legs', '',
             'The same ends, the same height, the same limits, each timed by TOPP-RA '
             '(delta_control.timing.plan_cycle, `pick_place.path`): `blended`, up, across and down with the '
             'corners blended by half the lift; `smooth`, the fastest curve of delta_control.leg_shapes the '
             'search finds. Height: the leg\'s height above the pick point where it has covered 10 % and 25 % '
             'of the way across (a clearance over what stands near the pick point).', '',
             '| leg | shape (ratio, inner) | cycle at speed 1 | cycles/min | height at 10 %, 25 % |',
             '|---|---|---|---|---|']
    blended_bound = None
    for path in paths:
        r = next(r for r in rows if r.get('path', 'blended') == path)
        if r.get('shape'):
            shape = LegShape(tuple(r['pick']), tuple(r['place']), r['lift'], r['shape']['ratio'], r['shape']['inner'])
            heights = shape.height_at([0.1, 0.25]) * 1e3
            name = f'{shape.ratio:g}, {shape.inner:g}'
        else:
            # the blended leg is at the full lift from one blend length (half the lift) past the pick point
            reach = r['lift'] / 2 / across
            heights = [r['lift'] * 1e3 if f >= reach else float('nan') for f in (0.1, 0.25)]
            name = 'polyline, corners blended'
            blended_bound = r['bound_s']
        gain = '' if blended_bound is None or path == 'blended' else \
            f' ({100 * (1 - r["bound_s"] / blended_bound):.0f} % shorter)'
        lines.append(f'| {path} | {name} | {r["bound_s"]:.4f} s{gain} | {60 / r["bound_s"]:.0f} | '
                     + ', '.join('rising' if not np.isfinite(h) else f'{h:.1f} mm' for h in heights) + ' |')
    lines.append('')
    for path in paths:
        for engine in ENGINES:
            for scenario in SCENARIOS:
                lines += [f'## {path} leg: {engine}, {scenario}', '',
                          '| law | ' + ' | '.join(f'speed {s:g}' for s in SPEEDS) + ' |',
                          '|---|' + '---|' * len(SPEEDS)]
                for law in laws:
                    cells = []
                    for s in SPEEDS:
                        r = _row(rows, path, engine, scenario, law, s)
                        cells.append(f'{r["max_place_error_mm"]:.3f} mm, {r["peak_torque_nm"]:.1f} N m'
                                     + (' *' if r['saturated'] else ''))
                    lines.append(f'| {law} | ' + ' | '.join(cells) + ' |')
                lines.append('')
    if sweep:
        lines += ['## The smooth leg\'s steepness against the place error', '',
                  f'fosmc, pybullet, nominal; the smooth leg with each ratio at inner {SWEEP_INNER:g}, timed by the '
                  'same TOPP-RA (not searched): a taller start costs cycle time and arrives more gently.', '',
                  '| ratio | cycle at speed 1 | height at 10 % | ' + ' | '.join(f'speed {v:g}' for v in SWEEP_SPEEDS)
                  + ' |', '|---|---|---|' + '---|' * len(SWEEP_SPEEDS)]
        for ratio in dict.fromkeys(r['ratio'] for r in sweep):
            some = [r for r in sweep if r['ratio'] == ratio]
            height = LegShape(tuple(some[0]['pick']), tuple(some[0]['place']), some[0]['lift'], ratio,
                              SWEEP_INNER).height_at(0.1) * 1e3
            cells = [next((f'{r["max_place_error_mm"]:.3f} mm, {r["cycles_per_minute"]:.0f} cycles/min'
                           + (' *' if r['saturated'] else '') for r in some if r['speed'] == v), '')
                     for v in SWEEP_SPEEDS]
            lines.append(f'| {ratio:g} | {some[0]["bound_s"]:.4f} s | {height:.1f} mm | ' + ' | '.join(cells) + ' |')
        lines.append('')
    lines += ['## Verdict', '', 'The most cycles a minute within the place tolerance, per leg:', '']
    for (path, engine, scenario), best in verdicts(rows).items():
        if best is None:
            lines.append(f'- {path} leg, {engine}, {scenario}: no law keeps the place error under {TOLERANCE_MM} '
                         'mm at any speed studied')
        else:
            lines.append(f'- {path} leg, {engine}, {scenario}: **{best["law"]}** at speed {best["speed"]:g} '
                         f'({best["cycles_per_minute"]:.0f} cycles/min, {best["max_place_error_mm"]:.3f} mm)')
    return '\n'.join(lines) + '\n'


def figure(rows: list[dict], path) -> None:
    """The place error against cycles per minute, a panel per engine and scenario, the blended leg
    solid, the smooth one dashed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from delta_control.law_api import colour
    rows = _studied(rows)
    fig, axes = plt.subplots(1, len(ENGINES) * len(SCENARIOS), figsize=(14, 3.6), sharey=True)
    for ax, (engine, scenario) in zip(axes, [(e, s) for e in ENGINES for s in SCENARIOS]):
        for leg, style in zip(_paths(rows), ('o-', 's--')):
            for law in dict.fromkeys(r['law'] for r in rows):
                pts = sorted((r['cycles_per_minute'], r['max_place_error_mm']) for r in rows
                             if (r.get('path', 'blended'), r['engine'], r['scenario'], r['law']) ==
                             (leg, engine, scenario, law))
                ax.plot(*zip(*pts), style, label=f'{law}, {leg}', color=colour(law))
        ax.axhline(TOLERANCE_MM, color='k', lw=0.8, ls='--')
        ax.set_yscale('log')
        ax.set_title(f'{engine}, {scenario}', fontsize=9)
        ax.set_xlabel('cycles per minute')
    axes[0].set_ylabel('place error (mm)')
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


__all__ = ['Case', 'cases', 'run_case', 'verdicts', 'report', 'figure', 'sweep_cases', 'SPEEDS', 'STUDY_PATHS', 'TOLERANCE_MM']
