#!/usr/bin/env python3
"""Figures of docs/plant.md: pybullet plant vs the delta_description model."""
import time

import numpy as np

from delta_control.laws import FOSMCLaw, TrackingMemory
from delta_control.models import make_model
from delta_description import DeltaDynamics, load_robot
from delta_sim import validation as V
from delta_sim.plant import DeltaPlant, PlantConfig


def main():
    robot = load_robot()
    model = DeltaDynamics(robot)
    plant = DeltaPlant(robot)
    errs = V.static_gravity_errors(plant, model)
    print(f'static gravity torque, plant vs model, max relative error at {len(errs)} poses: {max(errs):.2e}')
    print('| trajectory (10 s, FOSMC, nominal model) | residual RMS / torque RMS | '
          'max loop-closure error (m) | wall time per step |')
    print('|---|---|---|---|')
    for name in ('spiral1', 'spiral2', 'spiral3'):
        law = FOSMCLaw(make_model(robot), robot.effort_limit)
        t0 = time.perf_counter()
        res = V.spiral_run(plant, law, TrackingMemory(1e-3, law.alpha), name, 10.0)
        wall = (time.perf_counter() - t0) / len(res.t)
        resid = V.inverse_dynamics_residual(plant, model, res)
        ratio = np.sqrt(np.mean(resid ** 2)) / np.sqrt(np.mean(res.tau ** 2))
        print(f'| {name} | {ratio:.2e} | {plant.loop_closure_error():.2e} | {wall * 1e6:.0f} us |')
    for solver in ('dantzig', 'si'):
        p = DeltaPlant(robot, PlantConfig(solver=solver))
        law = FOSMCLaw(make_model(robot), robot.effort_limit)
        V.spiral_run(p, law, TrackingMemory(1e-3, law.alpha), 'spiral1', 10.0)
        print(f'solver {solver}: loop-closure error after spiral1 {p.loop_closure_error():.2e} m')


if __name__ == '__main__':
    main()
