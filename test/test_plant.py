"""The plant on each engine (pybullet, MuJoCo): closed loops, agreement with the model, scenarios,
bad input. Every test that builds a plant runs on both."""
import numpy as np
import pytest

from delta_control.laws import FOSMCLaw, TrackingMemory
from delta_control.models import make_model
from delta_description import DeltaDynamics, fkine, ikine, load_robot
from delta_sim.engines import make_plant
from delta_sim.plant import ENGINES, PlantConfig, PlantDiverged, paper_disturbance
from delta_sim import validation as V

ROBOT = load_robot()
MODEL = DeltaDynamics(ROBOT)


@pytest.fixture(scope='module', params=ENGINES)
def engine(request):
    return request.param


def new_plant(engine, robot=ROBOT, **config):
    return make_plant(robot, PlantConfig(engine=engine, **config))


@pytest.fixture(scope='module')
def plant(engine):
    p = new_plant(engine)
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


def test_static_gravity_agrees_with_the_model_to_1e_6(plant):
    # probed over 50 periods: MuJoCo's soft loop constraints need a few to carry the load
    errs = V.static_gravity_errors(plant, MODEL, periods=50)
    assert max(errs) < 1e-6, errs
    if plant.engine == 'pybullet':
        assert max(V.static_gravity_errors(plant, MODEL)) < 1e-5    # one period is enough for a rigid solve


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


def test_payload_changes_the_holding_torque(engine):
    heavy = new_plant(engine, payload=0.5)
    try:
        q = ikine(ROBOT, [0.0, 0.0, -0.285])
        hold, _ = V.static_holding_torque(heavy, q, MODEL.gravload(q), periods=50)
        expected = MODEL.with_payload(0.5).gravload(q)
        assert np.max(np.abs(hold - expected)) / np.max(np.abs(expected)) < 1e-3
    finally:
        heavy.close()


def test_a_payload_taken_at_run_time_is_the_one_built_in_from_the_start(engine):
    """set_payload (a gripper taking an object): the holding torque becomes the model's with the
    payload, and a plant that takes it at run time then moves as one built with it."""
    q = ikine(ROBOT, [0.01, -0.02, -0.28])
    light, heavy = new_plant(engine), new_plant(engine, payload=0.3)
    try:
        light.set_payload(0.3)
        assert light.payload == 0.3 and heavy.payload == 0.3
        # the same torques from the same state: the same motion, to the engines' round-off
        for p in (light, heavy):
            p.reset(q)
        tau = MODEL.with_payload(0.3).gravload(q) + [0.2, -0.1, 0.05]
        for _ in range(100):
            a, b = light.step(tau), heavy.step(tau)
        assert np.allclose(a[0], b[0], atol=1e-9) and np.allclose(a[1], b[1], atol=1e-7)
        hold, _ = V.static_holding_torque(light, q, MODEL.gravload(q), periods=50)
        expected = MODEL.with_payload(0.3).gravload(q)
        assert np.max(np.abs(hold - expected)) / np.max(np.abs(expected)) < 1e-3
        # taking it changes nothing of the state the plant is in
        before = light.platform_state()
        light.set_payload(0.3)
        after = light.platform_state()
        for x, y in zip(before, after):
            np.testing.assert_array_equal(x, y)
        # and let go: back to the bare platform's holding torque
        light.set_payload(0.0)
        hold, _ = V.static_holding_torque(light, q, MODEL.gravload(q), periods=50)
        assert np.max(np.abs(hold - MODEL.gravload(q))) / np.max(np.abs(MODEL.gravload(q))) < 1e-3
        for bad in (-0.1, float('nan'), float('inf')):
            with pytest.raises(ValueError, match='payload must be a finite mass'):
                light.set_payload(bad)
        assert light.payload == 0.0
    finally:
        light.close()
        heavy.close()


def test_friction_from_the_robot_file(engine):
    robot = ROBOT.replace(viscous_friction=0.05)
    p = new_plant(engine, robot)
    try:
        q = ikine(ROBOT, [0.0, 0.0, -0.285])
        G = MODEL.gravload(q)
        p.reset(q, [1.0, 0.0, 0.0])
        p.step(G)
        frictionless = new_plant(engine)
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


def test_divergence_is_detected(engine):
    p = new_plant(engine, limit_effort=False, max_loop_error=1e-4)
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
    with pytest.raises(ValueError, match="unknown engine 'ode'; valid: pybullet, mujoco"):
        PlantConfig(engine='ode')
    with pytest.raises(ValueError, match='integrator'):
        PlantConfig(integrator='leapfrog')


def test_latency_statistics_percentiles_misses_and_windows():
    from delta_sim.latency import LatencyStats
    stats = LatencyStats()
    for i in range(1000):                       # latencies 0..999 us over 20 s of sim time
        stats.tick()
        if i % 10 == 0:
            stats.missed()
        stats.record(i * 1e-6, sim_time_s=0.02 * i)
    s = stats.summary()
    assert s['ticks'] == 1000 and s['deadline_misses'] == 100
    assert abs(s['latency_p50_s'] - 500e-6) <= 1.5e-6 and abs(s['latency_p99_s'] - 990e-6) <= 1.5e-6
    assert s['latency_max_s'] == pytest.approx(999e-6) and set(s['p99_by_10s_of_sim_time']) == {'0', '10'}
    assert LatencyStats().percentile(50) != LatencyStats().percentile(50)        # NaN without answers
    # the histogram: 10 us bins of 10 latencies each; one beyond the 0.2 s range in the last bin
    h = s['latency_histogram']
    assert h['bin_us'] == 10 and h['counts'] == {str(b): 10 for b in range(0, 1000, 10)}
    stats.record(5.0, sim_time_s=30.0)
    assert stats.histogram()['counts']['200000'] == 1 and sum(stats.histogram(1000)['counts'].values()) == 1001


MS = 1_000_000      # ns: a state's stamp on the 1 ms grid


def test_an_answer_is_timed_to_the_command_that_carries_it():
    from delta_sim.latency import AnswerMatcher, LatencyStats
    m = AnswerMatcher(LatencyStats(), keep=10)
    m.state_sent(1 * MS, now=1.0000)
    m.command_taken(now=1.0003)                       # the command, then its ControllerState
    assert m.answer_seen(1 * MS, now=1.0004) == pytest.approx(300e-6)
    assert m.answer_seen(1 * MS, now=1.0005) is None            # a duplicate ControllerState
    m.state_sent(2 * MS, now=1.0010)                  # no command after it (lost): its ControllerState's time
    assert m.answer_seen(2 * MS, now=1.0017) == pytest.approx(700e-6)
    m.state_sent(3 * MS, now=1.0020)                  # a late answer: taken after the next state went out
    m.state_sent(4 * MS, now=1.0030)
    m.command_taken(now=1.0031)
    assert m.answer_seen(3 * MS, now=1.0032) == pytest.approx(1100e-6)
    assert m.stats.hist.sum() == 3 and m.stats.max == pytest.approx(1100e-6)


def test_a_period_is_missed_when_its_command_comes_after_the_next_tick():
    """The plant's rule, and the floor's: the tick steps with the command it has, so the deadline of
    state k is the first tick after it; the ControllerState naming k is monitoring and may come later."""
    from delta_sim.latency import AnswerMatcher, LatencyStats, missed_share
    m = AnswerMatcher(LatencyStats(), keep=10)

    def period(k, t, command_at=None, answer_at=None):
        m.tick(t)                                     # the tick that steps to k (state k - 1 is due)
        m.state_sent(k * MS, now=t + 50e-6)
        if command_at is not None:
            m.command_taken(now=t + command_at)
        if answer_at is not None:
            m.answer_seen(k * MS, now=t + answer_at)
    period(1, 1.000, 300e-6, 320e-6)                  # in time
    period(2, 1.001, 900e-6)                          # command in time, its ControllerState after the tick:
    m.tick(1.002)
    m.answer_seen(2 * MS, now=1.00205)
    assert m.stats.deadline_misses == 0               # not a miss
    m.state_sent(3 * MS, now=1.00205)
    m.tick(1.003)                                     # state 3 unanswered at the tick
    assert m.overdue() == 1
    m.state_sent(4 * MS, now=1.00305)
    m.command_taken(now=1.0032)
    m.answer_seen(3 * MS, now=1.0033)                 # answered after its deadline: one miss
    assert m.stats.deadline_misses == 1 and m.overdue() == 0
    for k in range(5, 9):                             # 4 .. 7 never answered: the controller took the newest
        m.tick(1.0 + k * 1e-3)
        m.state_sent(k * MS, now=1.0 + k * 1e-3 + 50e-6)
    assert m.overdue() == 4                           # 4, 5, 6, 7 past their deadlines, 8 not yet
    m.command_taken(now=1.0083)
    m.answer_seen(8 * MS, now=1.0084)                 # 8 in time: 4 .. 7 will never be answered
    assert m.stats.deadline_misses == 5 and m.unanswered() == 0
    # the end of a run: states after the last answer (the reference ended) are not judged
    for k in range(9, 40):
        m.tick(1.0 + k * 1e-3)
        m.state_sent(k * MS, now=1.0 + k * 1e-3 + 50e-6)
    assert m.stats.deadline_misses == 5 and m.unanswered() == 31 and m.overdue() == 30
    summary = {**m.stats.summary(), 'unanswered_at_end': m.unanswered()}
    assert summary['ticks'] == 39 and missed_share(summary) == pytest.approx(5 / 8)     # 8 judged, 5 missed
    # held states stay bounded (keep = 10): the oldest are counted, and judged at the next answer
    assert len(m._due) <= 10
    m.command_taken(now=1.0400)
    m.answer_seen(39 * MS, now=1.0401)
    assert m.stats.deadline_misses == 5 + 30 and m.unanswered() == 0


def test_loops_stay_closed_on_a_spiral_and_in_a_stress_swing(plant):
    law = FOSMCLaw(make_model(ROBOT), ROBOT.effort_limit)
    worst = []
    V.spiral_run(plant, law, TrackingMemory(1e-3, law.alpha), 'spiral3', 1.0)
    worst.append(plant.loop_closure_error())
    # a stress swing: gravity plus +-0.3 N m at 2 Hz, out of phase on the three arms, for 0.6 s
    # (0.3 rad of swing at up to 1.1 rad/s, five times the spirals' joint rates; the loop error grows
    # with speed: docs/plant.md)
    q = ikine(ROBOT, [0.0, 0.0, -0.3])
    plant.reset(q)
    swing = []
    for k in range(600):
        plant.step(MODEL.gravload(plant.q) + 0.3 * np.sin(2 * np.pi * 2 * k * 1e-3 + np.array([0, 2.1, 4.2])))
        worst.append(plant.check_loops())
        swing.append(plant.q)
    assert np.ptp(np.array(swing)[:, 0]) > 0.25                                  # it really swung
    assert max(worst) < 1e-6, max(worst)


def test_a_mujoco_model_that_does_not_compile_is_one_clear_error(monkeypatch):
    import delta_sim.mujoco_plant as mp
    monkeypatch.setattr(mp, 'mjcf', lambda *a, **k: '<mujoco><worldbody><body><joint type="bogus"/></body></worldbody></mujoco>')
    with pytest.raises(RuntimeError, match='the MuJoCo model of .* does not compile'):
        make_plant(ROBOT, PlantConfig(engine='mujoco'))


def test_the_engines_agree_in_closed_loop_at_a_fine_step():
    """FOSMC on spiral 1 at 0.125 ms on both engines: the dominant metrics agree within the step
    study's 1 ms error bars (1.2 % on the global norm, 0.3 % on the RMS torque)."""
    from delta_sim.offline import run_offline
    m = {e: run_offline('fosmc', '1', 'nominal', 1.0, engine=e, substeps=8).metrics.as_dict() for e in ENGINES}
    a, b = m['pybullet'], m['mujoco']
    assert abs(a['global_norm'] - b['global_norm']) < 0.012 * a['global_norm']
    assert np.allclose(a['rms_torque'], b['rms_torque'], rtol=3e-3)
    assert a['global_norm'] != b['global_norm']                  # two models, not one


def test_brakes_stop_a_moving_arm_and_hold_it_until_released(engine):
    """hold(): the first braked period puts the mechanism at rest where it is; later ones keep it
    exactly there with zero motor torque while time runs on; step() continues from there."""
    plant = new_plant(engine)
    try:
        plant.reset(ikine(ROBOT, ROBOT.home_position))
        for _ in range(30):                                   # no torque: the arms fall and move
            plant.step(np.zeros(3))
        assert np.max(np.abs(plant.qd)) > 0.05
        q_braked, steps = plant.q, plant.steps
        for _ in range(200):
            plant.hold()
        assert plant.steps == steps + 200 and plant.t == pytest.approx((steps + 200) * plant.period)
        np.testing.assert_array_equal(plant.q, q_braked)
        np.testing.assert_array_equal(plant.qd, np.zeros(3))
        np.testing.assert_array_equal(plant.applied, np.zeros(3))
        p, pd, _ = plant.platform_state()
        np.testing.assert_allclose(p, fkine(ROBOT, q_braked), atol=1e-6)
        assert np.max(np.abs(pd)) < 1e-9
        assert plant.check_loops() < 1e-4
        # released with the model's gravity torque, the arm barely moves (it was at rest)
        for _ in range(20):
            plant.step(MODEL.gravload(plant.q))
        assert np.max(np.abs(plant.q - q_braked)) < 1e-3
    finally:
        plant.close()
