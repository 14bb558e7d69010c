"""delta_control: one tick of each built-in law (model + fractional operator + law), compiled and as
plain Python; operator cost per step."""
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402

from delta_control.fractional import make_operator  # noqa: E402
from delta_control.law_api import law_names  # noqa: E402
from delta_control.laws import FOSMCLaw, TrackingMemory, make_law  # noqa: E402
from delta_control.models import make_model  # noqa: E402
from delta_description import ikine, load_robot  # noqa: E402


def run():
    robot = load_robot()
    law = FOSMCLaw(make_model(robot), robot.effort_limit)
    memory = TrackingMemory(1e-3, alpha=law.alpha)
    q = ikine(robot, [0.01, 0.02, -0.29])
    qd, qr, qdr, qddr = np.array([0.1, -0.2, 0.3]), q + 1e-3, np.zeros(3), np.zeros(3)
    state = law.new_state()
    tick = median_seconds(lambda: law.step(memory, q, qd, qr, qdr, qddr, state))
    reference = median_seconds(lambda: law.step_reference(memory, q, qd, qr, qdr, qddr, state))
    rows = [dict(name='FOSMC tick (model + Oustaloup + law), compiled', value=tick * 1e6, unit='us',
                 target='<= 50 us', ok=tick <= 50e-6),
            dict(name='FOSMC tick, plain-Python law function (step_reference)', value=reference * 1e6, unit='us',
                 target=f'adds {(reference - tick) * 1e6:.0f} us to the compiled tick (<= 100 us)',
                 ok=reference - tick <= 100e-6)]
    for kind in law_names():                 # every other installed law that runs compiled
        other = make_law(kind, make_model(robot), robot.effort_limit)
        if kind == 'fosmc' or not other.runs_compiled(memory):
            continue
        other_state = other.new_state()
        cost = median_seconds(lambda other=other, other_state=other_state: other.step(
            memory, q, qd, qr, qdr, qddr, other_state))
        rows.append(dict(name=f'{kind.upper()} tick, compiled', value=cost * 1e6, unit='us',
                         target=f'{cost / tick:.2f}x the FOSMC tick', ok=None))
    for kind, label in [('oustaloup', 'Oustaloup N=9, 3 joints'), ('gl_short', 'GL short memory 1000'),
                        ('gl', 'GL full memory, after 10,000 steps')]:
        op = make_operator(kind, 0.2327, 1e-3, 3)
        warm = 10_000 if kind == 'gl' else 1000
        for k in range(warm):
            op.update(np.full(3, 1e-3 * k))
        cost = median_seconds(lambda op=op: op.update(np.ones(3)), repeat=5, number=200)
        rows.append(dict(name=f'fractional step: {label}', value=cost * 1e6, unit='us', target='', ok=None))
    return rows
