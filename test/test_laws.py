"""Control laws: hand calculations, closed-loop convergence, reaching condition, limits, switching."""
import numpy as np
import pytest

from delta_control.laws import FOSMCLaw, GainError, PDLaw, SMCLaw, TrackingMemory, make_law
from delta_control.models import LumpedModel, PaperRegressionModel, make_model
from delta_control.simulate import ModelPlant, closed_loop
from delta_description import DeltaDynamics, load_robot
from delta_description.trajectories import sample_grid

ROBOT = load_robot()
H = 1e-3


class FixedModel:
    """M, C, G fixed numbers, for hand calculations."""
    name = 'fixed'
    M = np.array([[0.04, 0.001, 0.0], [0.001, 0.05, 0.002], [0.0, 0.002, 0.06]])
    C = np.array([[0.0, 0.01, -0.02], [0.03, 0.0, 0.0], [0.0, -0.01, 0.005]])
    G = np.array([-0.2, -0.25, -0.3])

    def mcg(self, q, qd):
        return self.M, self.C, self.G


Q, QD = np.array([0.3, 0.2, 0.25]), np.array([0.1, -0.2, 0.05])
QR, QDR, QDDR = np.array([0.29, 0.21, 0.25]), np.array([0.12, -0.1, 0.0]), np.array([1.0, -0.5, 0.2])


def test_pd_matches_hand_calculation():
    law = PDLaw(FixedModel(), 15.0, kp=80.0, kd=20.0)
    out = law.step(TrackingMemory(H), Q, QD, QR, QDR, QDDR)
    e, ed = Q - QR, QD - QDR                  # e = [0.01, -0.01, 0], edot = [-0.02, -0.1, 0.05]
    expected = FixedModel.M @ (QDDR - 20 * ed - 80 * e) + FixedModel.C @ QD + FixedModel.G
    assert np.allclose(out.tau, expected, atol=1e-12, rtol=0)
    assert np.allclose(out.s, ed + 4.0 * e, atol=1e-15)


def test_smc_matches_hand_calculation_and_signs():
    law = SMCLaw(FixedModel(), 15.0, lam=10.0, ks=2.0, eta=0.3, switching='sign')
    out = law.step(TrackingMemory(H), Q, QD, QR, QDR, QDDR)
    e, ed = Q - QR, QD - QDR
    s = ed + 10 * e                           # [0.08, -0.2, 0.05]
    expected = (FixedModel.M @ (QDDR - 10 * ed) + FixedModel.C @ (QDR - 10 * e) + FixedModel.G
                - 2.0 * s - 0.3 * np.sign(s))
    assert np.allclose(out.tau, expected, atol=1e-12, rtol=0)
    # the feedback opposes the error: positive s asks for less torque than the feedforward
    ff = FixedModel.M @ QDDR + FixedModel.C @ QDR + FixedModel.G
    assert np.all(np.sign(out.tau - ff)[np.abs(s) > 0.06] == -np.sign(s)[np.abs(s) > 0.06])


def test_sta_matches_hand_calculation_and_integrates_its_state():
    """tau = M(qdd_d - lam edot - k1 |s|^(1/2) sign(s) + z) + C qd + G, then z <- z - h k2 sign(s)."""
    from delta_control.laws import STALaw
    law = STALaw(FixedModel(), 15.0, lam=10.0, k1=3.0, k2=50.0)
    state = law.new_state()
    state[0] = [0.2, -0.1, 0.05]
    z = state[0].copy()
    out = law.step(TrackingMemory(H), Q, QD, QR, QDR, QDDR, state)
    e, ed = Q - QR, QD - QDR
    s = ed + 10 * e                           # [0.08, -0.2, 0.05]
    u = -3.0 * np.sqrt(np.abs(s)) * np.sign(s) + z
    expected = FixedModel.M @ (QDDR - 10 * ed + u) + FixedModel.C @ QD + FixedModel.G
    assert np.allclose(out.tau, expected, atol=1e-12, rtol=0)
    assert np.allclose(out.s, s, atol=1e-15)
    assert np.allclose(state[0], z - H * 50.0 * np.sign(s), atol=1e-15)


def test_sta_reaches_the_surface_in_finite_time_under_a_ramping_disturbance():
    """The super-twisting property on the model plant: with a matched disturbance whose rate is
    bounded (a ramp), s is driven to a band far below SMC's boundary-layer error and z learns
    M^-1 tau_d (the disturbance is cancelled by the continuous integral, not by switching)."""
    ref = sample_grid(ROBOT, 'spiral1', duration=3.0)
    ramp = lambda t: np.array([0.05, -0.04, 0.03]) * min(t, 1.5)          # N m, rate 0.05 N m/s
    plant = ModelPlant(DeltaDynamics(ROBOT), disturbance=ramp)
    law = make_law('sta', make_model(ROBOT), ROBOT.effort_limit)
    res = closed_loop(plant, law, TrackingMemory(H), ref)
    assert np.all(np.isfinite(res.tau))
    assert np.abs(res.s[-1000:]).max() < 2e-3
    assert np.abs(res.q - res.q_d)[-1000:].max() < 2e-4


def test_fosmc_uses_fractional_terms_of_memory():
    law = FOSMCLaw(FixedModel(), 15.0, kp=50.0, alpha=0.3, ks=1.5, eta=0.0)
    mem = TrackingMemory(H, alpha=0.3, operator='gl')
    for k in range(5):                        # build some history
        law.step(mem, Q, QD, QR + 0.001 * k, QDR, QDDR)
    out = law.step(mem, Q, QD, QR, QDR, QDDR)
    e, ed = Q - QR, QD - QDR
    fr, dfr = mem.frac, mem.dfrac
    s = ed + fr + 50 * e
    expected = (FixedModel.M @ (QDDR - dfr - 50 * ed) + FixedModel.C @ (QDR - fr - 50 * e) + FixedModel.G
                - 1.5 * s)
    assert np.allclose(out.tau, expected, atol=1e-12, rtol=0)
    assert np.allclose(out.s, s) and np.any(np.abs(fr) > 1e-4)


def test_saturation_is_flagged():
    law = PDLaw(FixedModel(), 0.1, kp=80.0, kd=20.0)
    out = law.step(TrackingMemory(H), Q, QD, QR, QDR, QDDR)
    assert np.all(np.abs(out.tau) <= 0.1)
    assert np.array_equal(out.saturated, np.abs(out.tau_raw) > 0.1) and out.saturated.any()


def disturbance(t):
    return 0.15 * np.array([np.sin(7 * t), np.cos(5 * t), np.sin(3 * t + 1)])


@pytest.mark.parametrize('kind', ['pd', 'smc', 'fosmc', 'sta'])
@pytest.mark.parametrize('disturbed', [False, True])
def test_closed_loop_convergence_on_model_plant(kind, disturbed):
    ref = sample_grid(ROBOT, 'spiral3', duration=3.0)
    plant = ModelPlant(DeltaDynamics(ROBOT), disturbance=disturbance if disturbed else None)
    gains = {} if kind in ('pd', 'sta') else {'eta': 0.3, 'switching': 'sat', 'boundary': 0.005}
    law = make_law(kind, make_model(ROBOT), ROBOT.effort_limit, **gains)
    res = closed_loop(plant, law, TrackingMemory(H, alpha=0.2327), ref)
    err = np.abs(res.q - res.q_d)
    assert np.all(np.isfinite(res.tau))
    # start: the reference moves while the robot is at rest; end: errors settle. PD does not
    # reject a matched disturbance: e ~ |M^-1 d| / kp ~ (0.15 / 0.04) / 82 = 0.05 rad; the
    # sliding laws with eta > |d| must hold the error near the boundary layer.
    # super-twisting's integral learns the (constant) disturbance: no boundary layer, no offset
    bound = {'pd': 0.06, 'smc': 2e-3, 'fosmc': 1e-3, 'sta': 1e-3}[kind] if disturbed else 1e-4
    assert err[-1000:].max() < bound, err[-1000:].max()


def test_reaching_condition_off_the_surface():
    """V = s'Ms/2 decreases wherever s is outside the boundary layer (matched |d| < eta)."""
    ref = sample_grid(ROBOT, 'spiral1', duration=1.0)
    dyn = DeltaDynamics(ROBOT)
    plant = ModelPlant(dyn, disturbance=disturbance)
    law = FOSMCLaw(make_model(ROBOT), ROBOT.effort_limit, kp=30.0, alpha=0.5, ks=1.0, eta=0.3,
                   switching='sign')
    mem = TrackingMemory(H, alpha=0.5)
    plant.reset(ref.q[0] + np.array([0.03, -0.02, 0.01]), np.zeros(3))
    q, qd = plant.q.copy(), plant.qd.copy()
    V, S = [], []
    for k in range(len(ref)):
        out = law.step(mem, q, qd, ref.q[k], ref.qd[k], ref.qdd[k])
        M = np.array(dyn.terms(q, qd).M)
        V.append(0.5 * out.s @ M @ out.s)
        S.append(np.linalg.norm(out.s))
        q, qd = plant.step(out.tau)
    V, S = np.array(V), np.array(S)
    off = S[:-1] > 0.05
    assert off.sum() > 20                                   # the test visits the reaching phase
    assert np.all(np.diff(V)[off] < 0)
    assert S[-1] < 0.05


def test_fosmc_limits_alpha_to_zero_and_one():
    ref = sample_grid(ROBOT, 'spiral2', duration=1.5)
    model = make_model(ROBOT)

    def run(alpha):
        law = FOSMCLaw(model, ROBOT.effort_limit, kp=20.0, alpha=alpha, ks=1.0, eta=0.0)
        mem = TrackingMemory(H, alpha=alpha, operator='gl')
        fr, e, ed = [], [], []
        plant = ModelPlant(DeltaDynamics(ROBOT))
        plant.reset(ref.q[0], np.zeros(3))
        q, qd = plant.q.copy(), plant.qd.copy()
        for k in range(len(ref)):
            out = law.step(mem, q, qd, ref.q[k], ref.qd[k], ref.qdd[k])
            fr.append(out.frac), e.append(out.e), ed.append(out.edot)
            q, qd = plant.step(out.tau)
        return np.array(fr), np.array(e), np.array(ed)

    fr, e, _ = run(1e-3)           # D^0 e = e - e(0), and e(0) = 0 here
    assert np.max(np.abs(fr - e)) < 0.02 * np.max(np.abs(e))
    fr, _, ed = run(0.999)         # D^1 e = e_dot
    assert np.max(np.abs(fr[50:] - ed[50:])) < 0.05 * np.max(np.abs(ed))
    # and at alpha -> 0, FOSMC(kp) tracks like SMC(lambda = kp + 1)
    smc = closed_loop(ModelPlant(DeltaDynamics(ROBOT)), SMCLaw(model, ROBOT.effort_limit, lam=21.0, ks=1.0, eta=0.0),
                      TrackingMemory(H), ref)
    fos = closed_loop(ModelPlant(DeltaDynamics(ROBOT)),
                      FOSMCLaw(model, ROBOT.effort_limit, kp=20.0, alpha=1e-3, ks=1.0, eta=0.0),
                      TrackingMemory(H, alpha=1e-3, operator='gl'), ref)
    assert np.max(np.abs(smc.q - fos.q)) < 0.02 * np.max(np.abs(smc.q - smc.q_d))


def test_bumpless_switch_carries_fractional_memory():
    ref = sample_grid(ROBOT, 'spiral1', duration=1.0)
    model = make_model(ROBOT)
    pd = PDLaw(model, ROBOT.effort_limit)
    fos = FOSMCLaw(model, ROBOT.effort_limit)
    switch_at = 400
    plant = ModelPlant(DeltaDynamics(ROBOT))
    res = closed_loop(plant, pd, TrackingMemory(H, alpha=fos.alpha), ref,
                      law_for_tick=lambda k: pd if k < switch_at else fos)
    # a FOSMC that had watched the same signals from t = 0 demands the same torque at the switch
    shadow = TrackingMemory(H, alpha=fos.alpha)
    for k in range(switch_at + 5):
        out = fos.step(shadow, res.q[k], res.qd[k], ref.q[k], ref.qd[k], ref.qdd[k])
        if k >= switch_at:
            assert np.allclose(out.tau, res.tau[k], atol=1e-12)


def test_gain_refusals_say_why():
    model = make_model(ROBOT)
    with pytest.raises(GainError, match='valid: pd, smc, fosmc'):
        make_law('lqr', model, 15.0)
    with pytest.raises(GainError, match='alpha'):
        make_law('fosmc', model, 15.0, alpha=1.2)
    with pytest.raises(GainError, match='kp'):
        make_law('pd', model, 15.0, kp=-1.0)
    with pytest.raises(GainError, match='unknown gain'):
        make_law('smc', model, 15.0, alpha=0.5)
    with pytest.raises(GainError, match='switching'):
        make_law('smc', model, 15.0, switching='relay')


def test_paper_model_interface():
    X = np.zeros(14)
    X[0], X[4] = 0.0417, -0.25
    m = PaperRegressionModel(ROBOT, X)
    M, C, G = m.mcg([0.2, 0.3, 0.4], [0.0, 0.0, 0.0])
    assert np.allclose(M, 0.0417 * np.eye(3)) and not C.any()
    assert np.allclose(G, -0.25 * np.cos([0.2, 0.3, 0.4]))
    nominal = LumpedModel(ROBOT)
    assert np.asarray(nominal.mcg([0.2, 0.3, 0.4], [0, 0, 0])[0]).shape == (3, 3)
    with pytest.raises(ValueError, match='parameter file'):
        make_model(ROBOT, 'identified')


def test_resync_offset_hermite_basis_and_derivatives():
    """H0, H1 have the stated end values (module docstring of delta_control.resync), and the
    offset's velocity and acceleration are its finite differences."""
    from delta_control.resync import ReferenceResync, hermite
    (h0, h0d, h0dd), (h1, h1d, h1dd) = hermite(0.0)
    assert (h0, h0d, h0dd, h1, h1d, h1dd) == (1, 0, 0, 0, 1, 0)
    for v in (*hermite(1.0)[0], *hermite(1.0)[1]):
        assert abs(v) < 1e-12
    sync = ReferenceResync(0.4)
    zero = np.zeros(3)
    sync.start(1_000_000_000, Q, QD, QR, QDR)
    ts = 1_000_000_000 + np.arange(0, 400_000_000, 1_000_000)
    d = np.array([sync.apply(int(t), zero, zero, zero)[0] for t in ts])
    sync.start(1_000_000_000, Q, QD, QR, QDR)
    dd = np.array([sync.apply(int(t), zero, zero, zero)[1] for t in ts])
    sync.start(1_000_000_000, Q, QD, QR, QDR)
    ddd = np.array([sync.apply(int(t), zero, zero, zero)[2] for t in ts])
    np.testing.assert_allclose(d[0], Q - QR, atol=1e-15)
    np.testing.assert_allclose(dd[0], QD - QDR, atol=1e-15)
    np.testing.assert_allclose(np.gradient(d, 1e-3, axis=0)[1:-1], dd[1:-1], atol=2e-5)
    np.testing.assert_allclose(np.gradient(dd, 1e-3, axis=0)[1:-1], ddd[1:-1], atol=2e-3)
    assert sync.apply(1_400_000_000, QR, QDR, QDDR) == (QR, QDR, QDDR) and not sync.active


@pytest.mark.parametrize('kind', ['pd', 'smc', 'fosmc'])
def test_resynced_first_tick_is_the_models_computed_torque(kind):
    """After re-activation (memory reset, reference re-synced) every law's first torque is
    M qdd_r + C qd + G: no error, no switching, no memory term (the bound of a bumpless restart)."""
    from delta_control.resync import ReferenceResync
    law = make_law(kind, FixedModel(), 10.0)
    memory = TrackingMemory(H, alpha=getattr(law, 'alpha', 0.5))
    for _ in range(50):                        # some history, as in a run
        law.step(memory, Q + 0.05, QD, QR, QDR, QDDR)
    memory.reset()
    sync = ReferenceResync(0.5)
    sync.start(7_000_000, Q, QD, QR + 0.3, QDR - 0.4)      # the plan moved on while the robot was held
    q_d, qd_d, qdd_d = sync.apply(7_000_000, QR + 0.3, QDR - 0.4, QDDR)
    out = law.step(memory, Q, QD, q_d, qd_d, qdd_d)
    np.testing.assert_allclose(out.e, 0, atol=1e-15)
    np.testing.assert_allclose(out.edot, 0, atol=1e-15)
    expected = FixedModel.M @ QDDR + FixedModel.C @ QD + FixedModel.G
    np.testing.assert_allclose(out.tau, expected, atol=1e-12)
