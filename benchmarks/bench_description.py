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
    q = ikine(robot, [0.01, 0.02, -0.29])
    qd = np.array([0.1, -0.2, 0.3])
    scalar = median_seconds(lambda: model.terms(q, qd))

    def numpy_single():
        p = K.fkine(robot, q)
        K.jacob(robot, q, p)
        model.inertia(q), model.coriolis(q, qd), model.gravload(q)
    single_np = median_seconds(numpy_single)

    rng = np.random.default_rng(0)
    n = 10_000
    r = 0.08 * np.sqrt(rng.uniform(size=n))
    ang = rng.uniform(0, 2 * np.pi, size=n)
    qb = ikine(robot, np.stack([r * np.cos(ang), r * np.sin(ang), rng.uniform(-0.32, -0.26, n)], 1))
    qdb = rng.normal(size=qb.shape)
    qddb = rng.normal(size=qb.shape)
    batch = median_seconds(lambda: model.rne(qb, qdb, qddb), repeat=5, number=3)
    return [
        dict(name='model terms (fkine+J+Jdot+M+C+G), one sample', value=scalar * 1e6, unit='us',
             target='<= 20 us', ok=scalar <= 20e-6),
        dict(name='same with the numpy batch functions, one sample', value=single_np * 1e6, unit='us',
             target=f'ratio {single_np / scalar:.1f}x slower', ok=None),
        dict(name='rne on 10,000 states (batch)', value=batch * 1e3, unit='ms',
             target='<= 20 ms', ok=batch <= 20e-3),
    ]
