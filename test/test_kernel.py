"""The compiled tick (delta_control.kernel) against the same sources run as Python (the laws'
reference path: tick_core.law_output on the model's M, C, G; the filter's tick_core.oustaloup_step):
same torque, surface, errors, saturation flags and fractional memory, tick after tick."""
import copy

import numpy as np
import pytest

from delta_control.laws import GainError, LawOutput, TrackingMemory, make_law
from delta_control.models import make_model
from delta_description import load_robot
from delta_description.terms import raise_terms_error
from delta_description.kinematics import SingularityError, WorkspaceError
from delta_description.trajectories import sample_grid

ROBOT = load_robot()
MODEL = make_model(ROBOT)
H = 1e-3
REF = sample_grid(ROBOT, 'spiral2', 0.6, H)
FIELDS = ('tau', 'tau_raw', 'saturated', 'e', 'edot', 's', 'frac')


def _trajectory(seed):
    """Measured states near the reference: offsets, noise, a velocity bias."""
    rng = np.random.default_rng(seed)
    n = len(REF)
    q = REF.q + 0.01 * np.sin(np.linspace(0, 7, n))[:, None] + rng.uniform(-0.004, 0.004, (n, 3))
    qd = REF.qd + 0.05 * np.cos(np.linspace(0, 5, n))[:, None] + rng.normal(0, 0.02, (n, 3))
    return q, qd


def _compare(law, seed, effort_limit_hit=None):
    compiled, reference = TrackingMemory(H, 0.2327), TrackingMemory(H, 0.2327)
    if law.memory_order is not None:
        compiled.set_alpha(law.memory_order), reference.set_alpha(law.memory_order)
    state_a, state_b = law.new_state(), law.new_state()       # the law's own state (STA's integral)
    q, qd = _trajectory(seed)
    worst = 0.0
    saturated = False
    for k in range(len(REF) - 1):
        a = law.step(compiled, q[k], qd[k], REF.q[k], REF.qd[k], REF.qdd[k], state_a)
        b = law.step_reference(reference, q[k], qd[k], REF.q[k], REF.qd[k], REF.qdd[k], state_b)
        for f in FIELDS:
            x, y = np.asarray(getattr(a, f), float), np.asarray(getattr(b, f), float)
            assert x.shape == y.shape == (3,), f
            worst = max(worst, float(np.max(np.abs(x - y) / (1.0 + np.abs(y)))))
        assert np.array_equal(a.saturated, b.saturated)
        saturated |= bool(np.any(b.saturated))
        # the filter's dot product is summed in another order (numpy's BLAS vs a loop): a few ulp of
        # the largest mode, amplified by the derivative's 1/h
        assert np.allclose(compiled.frac, reference.frac, rtol=1e-10, atol=1e-13)
        assert np.allclose(compiled.dfrac, reference.dfrac, rtol=1e-8, atol=1e-10)
    assert compiled.ticks == reference.ticks == len(REF) - 1
    np.testing.assert_allclose(state_a, state_b, rtol=1e-9, atol=1e-12)
    assert effort_limit_hit is None or saturated == effort_limit_hit
    return worst


@pytest.mark.parametrize('kind,gains', [
    ('pd', {}), ('pd', {'kp': [50.0, 80.0, 120.0], 'kd': [10.0, 20.0, 30.0]}),
    ('smc', {'switching': 'sign'}), ('smc', {'switching': 'sat'}), ('smc', {'switching': 'tanh', 'lam': 25.0}),
    ('fosmc', {}), ('fosmc', {'switching': 'sign', 'alpha': 0.7}), ('fosmc', {'switching': 'tanh', 'ks': 3.0}),
    ('sta', {}), ('sta', {'lam': 20.0, 'k1': 40.0, 'k2': 600.0}),
])
def test_compiled_tick_equals_the_reference(kind, gains):
    law = make_law(kind, MODEL, ROBOT.effort_limit, **gains)
    assert law._kernel_args is not None                   # the lumped model runs compiled
    assert _compare(law, seed=3) < 1e-11


def test_compiled_tick_saturates_like_the_reference():
    law = make_law('fosmc', MODEL, 0.3, ks=40.0)           # a low limit: saturation on and off
    assert _compare(law, seed=5, effort_limit_hit=True) < 1e-11


def test_bumpless_switching_through_the_compiled_tick():
    """One memory shared by PD, SMC and FOSMC ticks (as the core does): the same as the reference."""
    laws = [make_law(k, MODEL, ROBOT.effort_limit) for k in ('pd', 'smc', 'fosmc')]
    m1, m2 = TrackingMemory(H, laws[2].alpha), TrackingMemory(H, laws[2].alpha)
    q, qd = _trajectory(9)
    for k in range(300):
        law = laws[(k // 37) % 3]
        a = law.step(m1, q[k], qd[k], REF.q[k], REF.qd[k], REF.qdd[k])
        b = law.step_reference(m2, q[k], qd[k], REF.q[k], REF.qd[k], REF.qdd[k])
        assert np.allclose(a.tau, b.tau, rtol=1e-9, atol=1e-12)


def test_compiled_tick_raises_the_model_errors_and_leaves_the_memory():
    short = ROBOT.replace(lower_arm_length=0.2)          # loops that cannot close at q = 0
    law = make_law('fosmc', make_model(short), short.effort_limit)
    mem = TrackingMemory(H, law.alpha)
    before = copy.deepcopy(mem.op.__dict__)
    with pytest.raises(WorkspaceError, match='cannot close the loops'):
        law.step(mem, [0.0, 0.0, 0.0], [0.0] * 3, REF.q[0], REF.qd[0], REF.qdd[0])
    with pytest.raises(WorkspaceError, match='cannot close the loops'):   # the reference says the same
        law.step_reference(TrackingMemory(H, law.alpha), [0.0] * 3, [0.0] * 3, REF.q[0], REF.qd[0], REF.qdd[0])
    for key, value in before.items():                    # nothing of the failed tick stayed
        assert np.array_equal(np.asarray(value), np.asarray(mem.op.__dict__[key])), key
    assert mem.ticks == 0
    with pytest.raises(GainError, match='set_alpha'):
        law.step(TrackingMemory(H, 0.5), REF.q[0], REF.qd[0], REF.q[0], REF.qd[0], REF.qdd[0])


@pytest.mark.parametrize('status,kind,text', [(1, SingularityError, 'on a line'), (2, WorkspaceError, 'close'),
                                              (3, SingularityError, 'chain 2'), (4, SingularityError, 'parallel')])
def test_every_model_status_becomes_its_exception(status, kind, text):
    with pytest.raises(kind, match=text):
        raise_terms_error(status, 2.0, (0.1, 0.2, 0.3))


def test_other_models_and_operators_run_the_reference():
    law = make_law('fosmc', make_model(ROBOT), ROBOT.effort_limit)
    gl = TrackingMemory(H, law.alpha, operator='gl')
    out = law.step(gl, REF.q[1], REF.qd[1], REF.q[0], REF.qd[0], REF.qdd[0])
    assert isinstance(out, LawOutput) and np.all(np.isfinite(out.tau))


def test_the_oustaloup_source_compiled_equals_itself_as_python():
    """One source (tick_core.oustaloup_step), run as Python and compiled, and the filter's modal
    form written as numpy array operations (an independent formulation of the same recursion)."""
    from delta_control import tick_core
    from delta_control.fractional import Oustaloup
    rng = np.random.default_rng(3)
    py, compiled = Oustaloup(0.37, H, 3), Oustaloup(0.37, H, 3)
    x, e0, last = np.zeros_like(py.modal_state()[0]), np.zeros(3), np.zeros(3)
    _, _, _, _, pole, residue, c0, gain, _ = py.modal_state()
    for k in range(300):
        e = rng.normal(size=3) * 0.01 + 0.002 * k
        f_py, d_py = np.empty(3), np.empty(3)
        tick_core.oustaloup_step(e, *py.modal_state(), f_py, d_py)
        f_c, d_c = compiled.update(e)
        # numpy: x = p x + u, y = c0 u + r . x
        if k == 0:
            e0[:] = e
        u = gain * (e - e0)
        x = pole[:, None] * x + u
        y = c0 * u + residue @ x
        dy = np.zeros(3) if k == 0 else (y - last) / H
        last = y
        assert np.allclose(f_py, f_c, rtol=0, atol=1e-12) and np.allclose(d_py, d_c, rtol=0, atol=1e-9)
        assert np.allclose(f_c, y, rtol=1e-12, atol=1e-12) and np.allclose(d_c, dy, rtol=1e-9, atol=1e-9)
