"""delta_description: one model evaluation for a 1 kHz controller; batch evaluation."""
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402

from delta_description import DeltaDynamics, ikine, load_robot  # noqa: E402
from delta_description import kinematics as K  # noqa: E402


def run():
    robot = load_robot()
    model = DeltaDynamics(robot)
    p0 = [0.01, 0.02, -0.29]
    q = ikine(robot, p0)
    qd = np.array([0.1, -0.2, 0.3])
    qdd = np.array([1.0, -0.5, 0.2])
    scalar = median_seconds(lambda: model.terms(q, qd))
    # the public API on one pose (the scalar path), each as a ratio to terms() of the same run
    one_pose = {
        'ikine': lambda: K.ikine(robot, p0), 'fkine': lambda: K.fkine(robot, q), 'jacob': lambda: K.jacob(robot, q),
        'jacob_dot': lambda: K.jacob_dot(robot, q, qd), 'inertia': lambda: model.inertia(q),
        'coriolis': lambda: model.coriolis(q, qd), 'gravload': lambda: model.gravload(q),
        'rne': lambda: model.rne(q, qd, qdd), 'accel': lambda: model.accel(q, qd, qdd),
    }
    rows = [dict(name='model terms (fkine+J+Jdot+M+C+G), one sample', value=scalar * 1e6, unit='us',
                 target='<= 20 us', ok=scalar <= 20e-6)]
    for name, fn in one_pose.items():
        t = median_seconds(fn)
        rows.append(dict(name=f'{name}, one pose', value=t * 1e6, unit='us',
                         target=f'{t / scalar:.2f}x terms() (<= 2.5x, <= 20 us)',
                         ok=t <= 2.5 * scalar and t <= 20e-6))

    rng = np.random.default_rng(0)
    n = 10_000
    r = 0.08 * np.sqrt(rng.uniform(size=n))
    ang = rng.uniform(0, 2 * np.pi, size=n)
    pb = np.stack([r * np.cos(ang), r * np.sin(ang), rng.uniform(-0.32, -0.26, n)], 1)
    qb = ikine(robot, pb)
    qdb = rng.normal(size=qb.shape)
    qddb = rng.normal(size=qb.shape)
    batch = {'ikine': lambda: K.ikine(robot, pb), 'fkine': lambda: K.fkine(robot, qb),
             'jacob': lambda: K.jacob(robot, qb), 'rne': lambda: model.rne(qb, qdb, qddb),
             'accel': lambda: model.accel(qb, qdb, qddb)}
    for name, fn in batch.items():
        t = median_seconds(fn, repeat=5, number=3) / n
        rows.append(dict(name=f'{name}, 10,000 poses (batch), per pose', value=t * 1e6, unit='us',
                         target='<= 2 us', ok=t <= 2e-6))
    return rows
