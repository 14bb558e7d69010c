#!/usr/bin/env python3
"""Figures of docs/plant.md: each engine's plant vs the delta_description model.

    scripts/plant_report.py [--engines pybullet mujoco]
"""
import argparse
import time

import numpy as np

from delta_control.laws import FOSMCLaw, TrackingMemory
from delta_control.models import make_model
from delta_description import DeltaDynamics, load_robot
from delta_description.names import ENGINES
from delta_sim import validation as V
from delta_sim.engines import make_plant
from delta_sim.plant import PlantConfig


def loop_tracked_run(plant, law, trajectory: str, duration: float = 10.0):
    """A closed-loop run; its result and the largest loop-closure error after any of its steps (m)."""
    worst = 0.0
    step = plant.step

    def tracked(tau):
        nonlocal worst
        out = step(tau)
        worst = max(worst, plant.loop_closure_error())
        return out
    plant.step = tracked
    try:
        return V.spiral_run(plant, law, TrackingMemory(1e-3, law.alpha), trajectory, duration), worst
    finally:
        del plant.step


def report(engine: str, robot, model) -> None:
    plant = make_plant(robot, PlantConfig(engine=engine))
    one, fifty = V.static_gravity_errors(plant, model), V.static_gravity_errors(plant, model, periods=50)
    print(f'\n## {engine}\n\nstatic gravity torque, plant vs model, max relative error at {len(one)} poses: '
          f'{max(one):.2e} probed over 1 period, {max(fifty):.2e} over 50\n')
    print('| trajectory (10 s, FOSMC, nominal model) | residual RMS / torque RMS | '
          'max loop-closure error (m) | wall time per step |')
    print('|---|---|---|---|')
    for name in ('spiral1', 'spiral2', 'spiral3'):
        law = FOSMCLaw(make_model(robot), robot.effort_limit)
        t0 = time.perf_counter()
        res, worst = loop_tracked_run(plant, law, name)
        wall = (time.perf_counter() - t0) / len(res.t)
        resid = V.inverse_dynamics_residual(plant, model, res)
        ratio = np.sqrt(np.mean(resid ** 2)) / np.sqrt(np.mean(res.tau ** 2))
        print(f'| {name} | {ratio:.2e} | {worst:.2e} | {wall * 1e6:.0f} us (with the loop check) |')
    plant.close()
    if engine == 'mujoco':
        from delta_sim.mujoco_plant import MujocoDeltaPlant
        defaults = {'solref': (0.02, 1.0), 'solimp': (0.9, 0.95, 0.001, 0.5, 2.0)}    # MuJoCo's own
        for label, solver in (('solref (2 dt, 1), solimp 0.9999 (ours)', None), ("MuJoCo's defaults", defaults)):
            p = MujocoDeltaPlant(robot, PlantConfig(engine='mujoco'), solver)
            res, worst = loop_tracked_run(p, FOSMCLaw(make_model(robot), robot.effort_limit), 'spiral1')
            e = res.q - res.q_d
            print(f'\nloop constraints with {label}: largest loop-closure error along spiral1 {worst:.2e} m, '
                  f'joint error RMS {np.sqrt(np.mean(e ** 2)):.3e} rad')
    if engine == 'pybullet':
        for solver in ('dantzig', 'si'):
            p = make_plant(robot, PlantConfig(solver=solver))
            law = FOSMCLaw(make_model(robot), robot.effort_limit)
            V.spiral_run(p, law, TrackingMemory(1e-3, law.alpha), 'spiral1', 10.0)
            print(f'\nsolver {solver}: loop-closure error after spiral1 {p.loop_closure_error():.2e} m')


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--engines', nargs='+', default=list(ENGINES), choices=ENGINES)
    args = ap.parse_args(argv)
    robot = load_robot()
    model = DeltaDynamics(robot)
    for engine in args.engines:
        report(engine, robot, model)


if __name__ == '__main__':
    main()
