"""Dynamics against independent references.

The independent reference is a Lagrangian of the same lumped system built
here from scratch: forward kinematics by Newton's method on the loop
constraints (not trilateration), its Jacobian by complex-step differentiation
(exact to rounding), dM/dtheta by a fourth-order central difference, and the
Euler-Lagrange equations assembled by hand.
"""
import numpy as np
import pytest

from delta_description import DeltaDynamics, load_robot, lumped_parameters
from delta_description import kinematics as K
from delta_description import regressors as R
from delta_description.trajectories import sample

ROBOT = load_robot()
MODEL = DeltaDynamics(ROBOT)
RNG = np.random.default_rng(7)


def random_states(n):
    r = 0.08 * np.sqrt(RNG.uniform(size=n))
    ang = RNG.uniform(0, 2 * np.pi, size=n)
    p = np.stack([r * np.cos(ang), r * np.sin(ang), RNG.uniform(-0.32, -0.26, size=n)], axis=1)
    q = K.ikine(ROBOT, p)
    return q, RNG.normal(scale=2.0, size=q.shape), RNG.normal(scale=20.0, size=q.shape)


# ---- independent Lagrangian -------------------------------------------------
PHI = np.asarray(ROBOT.chain_angles)
A_, B_, C_ = ROBOT.upper_arm_length, ROBOT.lower_arm_length, ROBOT.c


def newton_fkine(q):
    """p solving |p - C_i(q_i)| = b, by Newton from below the base; works in complex."""
    q = np.asarray(q)
    centres = np.stack([(C_ + A_ * np.cos(q)) * np.cos(PHI), (C_ + A_ * np.cos(q)) * np.sin(PHI),
                        -A_ * np.sin(q)], axis=1)
    p = np.array([0.0, 0.0, -0.3], dtype=q.dtype)
    for _ in range(40):
        d = p[None, :] - centres
        g = np.sum(d * d, axis=1) - B_ ** 2
        p = p - np.linalg.solve(2.0 * d, g)
    return p


def cs_jacobian(q):
    h = 1e-30
    return np.stack([newton_fkine(q + 1j * h * np.eye(3)[k]).imag / h for k in range(3)], axis=1)


def lagrangian_torque(q, qd, qdd):
    P = lumped_parameters(ROBOT)
    mass_matrix = lambda x: P.arm_inertia * np.eye(3) + P.platform_mass * cs_jacobian(x).T @ cs_jacobian(x)
    h = 1e-3
    dM = []
    for k in range(3):
        e = h * np.eye(3)[k]
        dM.append((-mass_matrix(q + 2 * e) + 8 * mass_matrix(q + e) - 8 * mass_matrix(q - e)
                   + mass_matrix(q - 2 * e)) / (12 * h))
    dM = np.array(dM)                                        # dM[l] = dM/dq_l
    M = mass_matrix(q)
    ddt_dL_dqd = M @ qdd + np.einsum('lij,l,j->i', dM, qd, qd)
    dT_dq = 0.5 * np.einsum('lij,i,j->l', dM, qd, qd)
    # potential: platform mass at z(q), arm moments at -sin(q)
    potential = lambda x: P.platform_mass * P.gravity * newton_fkine(x)[2] - P.gravity_moment * np.sum(np.sin(x))
    dV_dq = np.array([potential(q + 1j * 1e-30 * np.eye(3)[k]).imag / 1e-30 for k in range(3)])
    return ddt_dL_dqd - dT_dq + dV_dq


def test_model_torque_equals_independent_lagrangian():
    q, qd, qdd = random_states(6)
    tau = MODEL.rne(q, qd, qdd)
    for k in range(6):
        assert np.max(np.abs(tau[k] - lagrangian_torque(q[k], qd[k], qdd[k]))) < 1e-9


def test_inertia_symmetric_positive_definite():
    q, _, _ = random_states(200)
    M = MODEL.inertia(q)
    assert np.max(np.abs(M - np.transpose(M, (0, 2, 1)))) < 1e-15
    assert np.min(np.linalg.eigvalsh(M)) >= lumped_parameters(ROBOT).arm_inertia * (1 - 1e-12)


def test_mdot_minus_2c_is_skew_symmetric():
    q, qd, _ = random_states(100)
    h = 1e-6
    Mdot = (MODEL.inertia(q + h * qd) - MODEL.inertia(q - h * qd)) / (2 * h)
    N = Mdot - 2 * MODEL.coriolis(q, qd)
    assert np.max(np.abs(N + np.transpose(N, (0, 2, 1)))) < 1e-8
    # and the property has content: N itself is not zero
    assert np.max(np.abs(N)) > 1e-4


def test_forward_and_inverse_dynamics_are_inverses():
    q, qd, qdd = random_states(100)
    for payload, f_ext in [(0.0, None), (0.5, RNG.normal(size=3))]:
        tau = MODEL.rne(q, qd, qdd, payload=payload, f_ext=f_ext)
        assert np.max(np.abs(MODEL.accel(q, qd, tau, payload=payload, f_ext=f_ext) - qdd)) < 1e-9


def test_rne_is_m_c_g():
    q, qd, qdd = random_states(50)
    tau = (np.einsum('nij,nj->ni', MODEL.inertia(q), qdd) + np.einsum('nij,nj->ni', MODEL.coriolis(q, qd), qd)
           + MODEL.gravload(q))
    assert np.max(np.abs(tau - MODEL.rne(q, qd, qdd))) < 1e-12


def test_multiplier_route_equals_rne_and_multipliers_vary():
    q, qd, qdd = random_states(50)
    f = RNG.normal(size=3)
    assert np.max(np.abs(MODEL.rne_multipliers(q, qd, qdd, 0.3, f) - MODEL.rne(q, qd, qdd, 0.3, f))) < 1e-12
    ref = sample(ROBOT, 'spiral1', np.linspace(0, 10, 501))
    lam = MODEL.lagrange_multipliers(ref.q, ref.qd, ref.qdd)
    # the paper's "constant" multipliers: along spiral 1 they change by tens of percent
    spread = (lam.max(axis=0) - lam.min(axis=0)) / np.abs(lam.mean(axis=0))
    assert np.all(spread > 0.1)


def test_static_gravity_against_virtual_work():
    """G equals the derivative of the potential energy (independent of J)."""
    q, _, _ = random_states(20)
    P = MODEL.params
    V = lambda x: P.platform_mass * P.gravity * K.fkine(ROBOT, x)[..., 2] - P.gravity_moment * np.sum(np.sin(x), axis=-1)
    h = 1e-6
    fd = np.stack([(V(q + h * np.eye(3)[k]) - V(q - h * np.eye(3)[k])) / (2 * h) for k in range(3)], axis=1)
    assert np.max(np.abs(MODEL.gravload(q) - fd)) < 1e-8


def test_scalar_fast_path_matches_batch():
    q, qd, _ = random_states(20)
    for k in range(20):
        T = MODEL.terms(q[k], qd[k])
        assert np.max(np.abs(np.array(T.p) - K.fkine(ROBOT, q[k]))) < 1e-15
        assert np.max(np.abs(np.array(T.J) - K.jacob(ROBOT, q[k]))) < 1e-14
        assert np.max(np.abs(np.array(T.Jdot) - K.jacob_dot(ROBOT, q[k], qd[k]))) < 1e-12
        assert np.max(np.abs(np.array(T.M) - MODEL.inertia(q[k]))) < 1e-15
        assert np.max(np.abs(np.array(T.C) - MODEL.coriolis(q[k], qd[k]))) < 1e-14
        assert np.max(np.abs(np.array(T.G) - MODEL.gravload(q[k]))) < 1e-14


def test_friction_enters_inverse_dynamics():
    robot = ROBOT.replace(viscous_friction=0.02, coulomb_friction=0.05)
    model = DeltaDynamics(robot)
    q, qd, qdd = random_states(10)
    extra = model.rne(q, qd, qdd) - MODEL.rne(q, qd, qdd)
    assert np.allclose(extra, 0.02 * qd + 0.05 * np.sign(qd), atol=1e-14)
    assert np.max(np.abs(model.accel(q, qd, model.rne(q, qd, qdd)) - qdd)) < 1e-9


def test_physical_regressor_reproduces_inverse_dynamics():
    robot = ROBOT.replace(viscous_friction=0.02, coulomb_friction=0.05)
    model = DeltaDynamics(robot)
    q, qd, qdd = random_states(100)
    Y = R.physical_regressor(robot, q, qd, qdd)
    assert np.max(np.abs(Y @ model.params.as_vector() - model.rne(q, qd, qdd))) < 1e-12


def test_paper_regressor_with_instantaneous_multipliers_is_exact():
    q, qd, qdd = random_states(100)
    lam = MODEL.lagrange_multipliers(q, qd, qdd)
    X = R.paper_parameters_from_multipliers(ROBOT, MODEL.params, lam)
    Y = R.paper_regressor(q, qdd, K.fkine(ROBOT, q))
    assert np.max(np.abs(np.einsum('nij,nj->ni', Y, X) - MODEL.rne(q, qd, qdd))) < 1e-12


def test_paper_regressor_structure_matches_eq16():
    q, qdd, p = np.array([0.1, 0.2, 0.3]), np.array([1.0, 2.0, 3.0]), np.array([0.01, 0.02, -0.3])
    Y = R.paper_regressor(q, qdd, p)
    assert Y[0, 0] == 1.0 and Y[1, 0] == 2.0 and Y[2, 0] == 3.0      # y11, y21, y31
    assert Y[1, 7] == pytest.approx(-0.02 * np.sin(0.2))              # y28 corrected: -y sin(theta2)
    assert Y[2, 11] == pytest.approx(-0.02 * np.sin(0.3))             # y312 corrected
    assert np.count_nonzero(Y, axis=1).tolist() == [6, 6, 6]


@pytest.mark.parametrize('bad', [[np.nan, 0.2, 0.2], [0.1, 0.2], [[0.1, 0.2, 0.3, 0.4]]])
def test_dynamics_bad_input(bad):
    with pytest.raises(ValueError):
        MODEL.rne(bad, [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError):
        MODEL.inertia(bad)


def test_scalar_path_refuses_nan():
    with pytest.raises(ValueError):
        MODEL.terms([np.nan, 0.2, 0.2], [0.0, 0.0, 0.0])
