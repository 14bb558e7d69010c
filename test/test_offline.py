"""The offline runner's fused loop (delta_sim.offline_kernel) against its per-object loop: the same
numbers, bit for bit, for every law, scenario and engine, and the same errors."""
import numpy as np
import pytest

import delta_sim.offline as offline
from delta_control.core import BadSample
from delta_control.law_api import law_names
from delta_description.names import SCENARIOS
from delta_sim.plant import ENGINES
from delta_sim.scenarios import Sensor

SIGNALS = ('t', 'q', 'qd', 'q_measured', 'p', 'pd', 'tau', 's', 'saturated')


def assert_same_run(a, b):
    for name in SIGNALS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and np.array_equal(x, y), name
    assert a.metrics.as_dict() == b.metrics.as_dict()


@pytest.mark.parametrize('engine', ENGINES)
@pytest.mark.parametrize('law', law_names())
def test_fused_loop_equals_the_object_loop_in_every_scenario(engine, law):
    runs = {}
    for scenario in SCENARIOS:
        # the disturbance acts from t = 5 s: that run goes past it
        duration = 5.3 if scenario == 'disturbance' else 0.4
        runs[scenario] = offline.run_offline(law, '2', scenario, duration, engine=engine)
        assert_same_run(runs[scenario], offline.run_offline(law, '2', scenario, duration, engine=engine, fused=False))
    # the scenarios acted: each run differs from the nominal one, the disturbance only from t = 5 s
    nominal, k = runs['nominal'], len(runs['nominal'].t)
    for scenario in ('payload', 'noise'):
        assert not np.array_equal(runs[scenario].tau, nominal.tau), scenario
    disturbed, onset = runs['disturbance'], int(round(5.0 / 1e-3))
    assert np.array_equal(disturbed.tau[:k], nominal.tau)
    assert not np.array_equal(disturbed.tau[onset + 1:onset + 10], disturbed.tau[onset - 9:onset])


def test_fused_loop_with_substeps_and_another_integrator():
    for kwargs in (dict(substeps=3), dict(engine='mujoco', integrator='RK4', substeps=2)):
        assert_same_run(offline.run_offline('fosmc', '3', 'noise', 0.3, **kwargs),
                        offline.run_offline('fosmc', '3', 'noise', 0.3, fused=False, **kwargs))


def test_noise_draws_are_the_draws_measure_would_add():
    sensor_cfg = offline.make_scenario('noise', 1e-3, seed=7)[1]
    drawn = Sensor(sensor_cfg, 1e-3).noise_draws(50)
    one_by_one = Sensor(sensor_cfg, 1e-3)
    measured = np.array([one_by_one.measure(np.zeros(3), np.zeros(3))[0] for _ in range(50)])
    assert np.array_equal(drawn, measured) and np.ptp(drawn) > 0.01


class ScriptedNoise(Sensor):
    """A sensor whose position error at period k is noise[k], in both loops' ways of asking."""

    def __init__(self, config, period, noise):
        super().__init__(config, period)
        self._noise, self._k = noise, 0

    def noise_draws(self, n):
        return self._noise[:n].copy()

    def measure(self, q, qd):
        k, self._k = self._k, self._k + 1
        return np.asarray(q) + self._noise[k], np.asarray(qd, dtype=float).copy()


@pytest.mark.parametrize('bad, expected', [(np.nan, 'joint position: holds NaN or inf'),
                                           (2.7, 'law fosmc cannot act at q')])
def test_a_bad_sample_raises_the_same_error_in_both_loops(monkeypatch, bad, expected):
    noise = np.zeros((1000, 3))
    noise[120, 1] = bad          # NaN, or an arm angle at which the loops cannot close
    monkeypatch.setattr(offline, 'Sensor', lambda config, period: ScriptedNoise(config, period, noise))
    messages = []
    for fused in (True, False):
        with pytest.raises(BadSample) as err:
            offline.run_offline('fosmc', '1', 'nominal', 0.5, fused=fused)
        messages.append(str(err.value))
    assert messages[0] == messages[1] and expected in messages[0]


def test_a_law_that_does_not_run_compiled_takes_the_object_loop(monkeypatch):
    """The Grunwald-Letnikov memory has no compiled tick: run_offline must not fuse it."""
    calls = []
    monkeypatch.setattr(offline, '_fused_loop', lambda *a: calls.append(a))
    from delta_control import core as core_module
    real_core = core_module.ControllerCore
    monkeypatch.setattr(offline, 'ControllerCore',
                        lambda *a, **kw: real_core(*a, operator='gl_short', **kw))
    result = offline.run_offline('fosmc', '1', 'nominal', 0.05)
    assert not calls and np.all(np.isfinite(result.tau)) and np.any(result.tau != 0)
