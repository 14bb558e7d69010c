"""The pybullet plant: closed loops, agreement with the model, scenarios, bad input."""
import numpy as np
import pytest

from delta_control.laws import FOSMCLaw, TrackingMemory
from delta_control.models import make_model
from delta_description import DeltaDynamics, ikine, load_robot
from delta_sim.plant import DeltaPlant, PlantConfig, PlantDiverged, paper_disturbance
from delta_sim import validation as V

ROBOT = load_robot()
MODEL = DeltaDynamics(ROBOT)


@pytest.fixture(scope='module')
def plant():
    p = DeltaPlant(ROBOT)
    yield p
    p.close()


def test_reset_is_loop_consistent_and_holds_with_model_gravity(plant):
    q = ikine(ROBOT, [0.03, -0.02, -0.3])
    plant.reset(q)
    assert plant.loop_closure_error() < 1e-6
    G = MODEL.gravload(q)
    for _ in range(500):
        plant.step(G)
    assert np.max(np.abs(plant.q - q)) < 1e-6 and np.max(np.abs(plant.qd)) < 1e-5
    pos, _, orn = plant.platform_state()
    assert np.allclose(pos, [0.03, -0.02, -0.3], atol=1e-6)
    assert np.allclose(orn, [0, 0, 0, 1], atol=1e-6)          # the parallelograms hold the platform level


def test_static_gravity_within_0p1_percent(plant):
    errs = V.static_gravity_errors(plant, MODEL)
    assert max(errs) < 1e-3, errs


def test_inverse_dynamics_residual_below_1_percent(plant):
    law = FOSMCLaw(make_model(ROBOT), ROBOT.effort_limit)
    res = V.spiral_run(plant, law, TrackingMemory(1e-3, law.alpha), 'spiral3', 2.0)
    resid = V.inverse_dynamics_residual(plant, MODEL, res)
    ratio = np.sqrt(np.mean(resid ** 2)) / np.sqrt(np.mean(res.tau ** 2))
    assert 1e-5 < ratio < 0.01            # real model error, but small
    assert plant.loop_closure_error() < 1e-5


def test_torque_lasts_one_step_and_friction_and_limit(plant):
    q = ikine(ROBOT, [0.0, 0.0, -0.285])
    G = MODEL.gravload(q)
    a_hold = V.plant_response(plant, q, G)
    a_push = V.plant_response(plant, q, G + np.array([0.1, 0, 0]))
    assert a_push[0] - a_hold[0] > 1.0                           # 0.1 N m on ~0.04 kg m^2
    plant.reset(q)
    plant.step(G + np.array([0.1, 0, 0]))
    plant.step(G)                                                # no leftover push in the second step
    v1 = plant.qd.copy()
    plant.step(G)
    assert abs((plant.qd[0] - v1[0]) / plant.period) < 0.1 * (a_push[0] - a_hold[0])
    # effort limit
    plant.reset(q)
    plant.step(np.array([100.0, 0.0, 0.0]))
    assert plant.applied[0] == ROBOT.effort_limit


def test_paper_disturbance_window():
    assert not paper_disturbance(4.999).any() and not paper_disturbance(6.001).any()
    t = 5.003
    assert paper_disturbance(t)[0] == pytest.approx(1.5e5 * np.exp(-2 * t) * np.sin(500 * t))


def test_payload_changes_the_holding_torque():
    heavy = DeltaPlant(ROBOT, PlantConfig(payload=0.5))
    try:
        q = ikine(ROBOT, [0.0, 0.0, -0.285])
        hold, _ = V.static_holding_torque(heavy, q, MODEL.gravload(q))
        expected = MODEL.with_payload(0.5).gravload(q)
        assert np.max(np.abs(hold - expected)) / np.max(np.abs(expected)) < 1e-3
    finally:
        heavy.close()


def test_friction_from_the_robot_file():
    robot = ROBOT.replace(viscous_friction=0.05)
    p = DeltaPlant(robot)
    try:
        q = ikine(ROBOT, [0.0, 0.0, -0.285])
        G = MODEL.gravload(q)
        p.reset(q, [1.0, 0.0, 0.0])
        p.step(G)
        frictionless = DeltaPlant(ROBOT)
        frictionless.reset(q, [1.0, 0.0, 0.0])
        frictionless.step(G)
        # 0.05 N m of drag on ~0.04 kg m^2 over 1 ms
        assert (frictionless.qd[0] - p.qd[0]) == pytest.approx(0.05 / 0.0407 * 1e-3, rel=0.1)
        frictionless.close()
    finally:
        p.close()


@pytest.mark.parametrize('bad', [[np.nan, 0, 0], [0, 0], [np.inf, 0, 0]])
def test_bad_torque_is_refused(plant, bad):
    with pytest.raises(ValueError):
        plant.step(bad)


def test_divergence_is_detected():
    p = DeltaPlant(ROBOT, PlantConfig(limit_effort=False, max_loop_error=1e-4))
    try:
        p.reset()
        with pytest.raises(PlantDiverged, match='loop-closure|non-finite'):
            for _ in range(200):
                p.step(np.array([5e4, -5e4, 5e4]))
                p.check_loops()
    finally:
        p.close()


def test_config_refuses_nonsense():
    with pytest.raises(ValueError, match='solver'):
        PlantConfig(solver='magic')
    with pytest.raises(ValueError, match='period'):
        PlantConfig(period=0.0)
    with pytest.raises(ValueError, match='payload'):
        PlantConfig(payload=-1.0)


def test_latency_statistics_percentiles_misses_and_windows():
    from delta_sim.latency import LatencyStats
    stats = LatencyStats()
    for i in range(1000):                       # latencies 0..999 us over 20 s of sim time
        stats.tick(previous_unanswered=i % 10 == 0)
        stats.record(i * 1e-6, sim_time_s=0.02 * i)
    s = stats.summary()
    assert s['ticks'] == 1000 and s['deadline_misses'] == 100
    assert abs(s['latency_p50_s'] - 500e-6) <= 1.5e-6 and abs(s['latency_p99_s'] - 990e-6) <= 1.5e-6
    assert s['latency_max_s'] == pytest.approx(999e-6) and set(s['p99_by_10s_of_sim_time']) == {'0', '10'}
    assert LatencyStats().percentile(50) != LatencyStats().percentile(50)        # NaN without answers
