#!/usr/bin/env python3
"""Figures of docs/model.md: lumped parameters, reach and conditioning along the spirals,
and how far the paper's "constant" Lagrange multipliers move along them."""
import numpy as np

from delta_description import DeltaDynamics, load_robot
from delta_description import kinematics as K
from delta_description.trajectories import sample


def main():
    robot = load_robot()
    model = DeltaDynamics(robot)
    P = model.params
    q_home = K.ikine(robot, [0.0, 0.0, -0.285])
    print(f'lumped parameters: I_a = {P.arm_inertia:.5f} kg m^2, m_t = {P.platform_mass:.4f} kg, '
          f'g_m = {P.gravity_moment:.5f} N m')
    print(f'home (0, 0, -0.285) m: theta = {q_home[0]:.5f} rad each, G = {model.gravload(q_home)[0]:.5f} N m each')
    print('| trajectory | theta range (rad) | max cond(J) | lambda_1 range (N/m) | lambda_2 range | lambda_3 range |')
    print('|---|---|---|---|---|---|')
    for name in ('spiral1', 'spiral2', 'spiral3'):
        ref = sample(robot, name, np.linspace(0.0, 10.0, 2001))
        lam = model.lagrange_multipliers(ref.q, ref.qd, ref.qdd)
        lam_txt = ' | '.join(f'{lo:.3f} .. {hi:.3f}' for lo, hi in zip(lam.min(0), lam.max(0)))
        print(f'| {name} | {ref.q.min():.3f} .. {ref.q.max():.3f} | {K.condition_number(robot, ref.q).max():.3f} '
              f'| {lam_txt} |')


if __name__ == '__main__':
    main()
