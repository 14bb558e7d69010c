"""Kinematics against independent references: round trips, finite differences."""
import numpy as np
import pytest

from delta_description import kinematics as K
from delta_description import load_robot, trajectories

ROBOT = load_robot()
RNG = np.random.default_rng(20261214)


def random_workspace_points(n):
    """Points in a cylinder around the home pose that the reference robot reaches."""
    r = 0.09 * np.sqrt(RNG.uniform(size=n))
    ang = RNG.uniform(0, 2 * np.pi, size=n)
    z = RNG.uniform(-0.33, -0.25, size=n)
    return np.stack([r * np.cos(ang), r * np.sin(ang), z], axis=1)


@pytest.mark.parametrize('name', ['spiral1', 'spiral2', 'spiral3'])
def test_fkine_inverts_ikine_along_spirals(name):
    t = np.linspace(0.0, 10.0, 2001)
    p = trajectories.TRAJECTORIES[name](t)[0]
    q = K.ikine(ROBOT, p)
    assert np.max(np.abs(K.fkine(ROBOT, q) - p)) < 1e-12
    # the reference robot reaches every spiral well away from singularities
    assert np.max(K.condition_number(ROBOT, q)) < 1.75


def test_round_trips_at_random_points():
    p = random_workspace_points(2000)
    q = K.ikine(ROBOT, p)
    assert np.max(np.abs(K.fkine(ROBOT, q) - p)) < 1e-12
    assert np.max(np.abs(K.ikine(ROBOT, K.fkine(ROBOT, q)) - q)) < 1e-11


def test_home_pose_and_sign_convention():
    q = K.ikine(ROBOT, [0.0, 0.0, -0.285])
    assert np.allclose(q, q[0]) and q[0] > 0           # symmetric, arms below horizontal
    # geometric check: elbow-to-platform-joint distances equal b
    elbows = K.elbow_positions(ROBOT, q)
    u, _ = K.chain_frames(ROBOT)
    joints = np.array([0.0, 0.0, -0.285]) + ROBOT.platform_radius * u
    assert np.allclose(np.linalg.norm(joints - elbows, axis=1), ROBOT.lower_arm_length, atol=1e-14)
    # elbow-out: elbows farther from the z axis than the motors
    assert np.all(np.hypot(elbows[:, 0], elbows[:, 1]) > ROBOT.base_radius)
    # lowering one arm lowers the platform
    assert K.jacob(ROBOT, q)[2, 0] < 0


def test_scalar_and_batch_forms_agree():
    p = random_workspace_points(5)
    qb = K.ikine(ROBOT, p)
    for k in range(5):
        assert np.array_equal(K.ikine(ROBOT, p[k]), qb[k])
        assert K.jacob(ROBOT, qb[k]).shape == (3, 3)


def test_jacobian_against_central_differences():
    q = K.ikine(ROBOT, random_workspace_points(50))
    h = 1e-6
    J = K.jacob(ROBOT, q)
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = h
        fd = (K.fkine(ROBOT, q + dq) - K.fkine(ROBOT, q - dq)) / (2 * h)
        assert np.max(np.abs(J[:, :, k] - fd)) < 1e-8


def test_jacob_dot_against_differences_of_jacobian():
    q = K.ikine(ROBOT, random_workspace_points(50))
    qd = RNG.normal(scale=1.0, size=q.shape)
    h = 1e-6
    fd = (K.jacob(ROBOT, q + h * qd) - K.jacob(ROBOT, q - h * qd)) / (2 * h)
    assert np.max(np.abs(K.jacob_dot(ROBOT, q, qd) - fd)) < 1e-7
    # the J-dot-theta-dot term: second difference of fkine along theta(t) = q + qd t
    f = lambda s: K.fkine(ROBOT, q + s * qd)
    h = 1e-4
    acc = (f(h) - 2 * f(0.0) + f(-h)) / h ** 2
    assert np.max(np.abs(K.jacob_dot_qd(ROBOT, q, qd) - acc)) < 1e-6


def test_unreachable_point_names_point_and_chain():
    with pytest.raises(K.WorkspaceError) as err:
        K.ikine(ROBOT, [0.5, 0.0, -0.3])
    assert err.value.chain in (1, 2, 3)
    assert np.allclose(err.value.point, [0.5, 0.0, -0.3])
    assert 'chain' in str(err.value) and '0.5' in str(err.value)
    # one bad sample in a batch is found and named
    p = random_workspace_points(10)
    p[7] = [0.0, 0.0, -0.6]
    with pytest.raises(K.WorkspaceError) as err:
        K.ikine(ROBOT, p)
    assert np.allclose(err.value.point, p[7])


def test_workspace_boundary_is_refused():
    # upper arm of chain 1 aligned with its lower arm: the outer workspace boundary
    a, b, c = ROBOT.upper_arm_length, ROBOT.lower_arm_length, ROBOT.c
    with pytest.raises(K.WorkspaceError) as err:
        K.ikine(ROBOT, [c + a + b - 1e-9, 0.0, 0.0])
    assert err.value.chain == 1


def test_fkine_refuses_loops_that_cannot_close():
    short = ROBOT.replace(lower_arm_length=0.2)  # b < c + a: stretched-out elbows too far apart
    with pytest.raises(K.WorkspaceError):
        K.fkine(short, [0.0, 0.0, 0.0])


def test_jacobian_refuses_serial_singularity(monkeypatch):
    # walk out along +x until chain 1 is within ~1e-9 of stretched, using a
    # permissive ikine; the default tolerance must then refuse the Jacobian
    robot = ROBOT.replace(joint_lower=-3.0, joint_upper=3.0)
    monkeypatch.setattr(K, 'SINGULAR_TOL', 1e-12)
    lo, hi = 0.0, 0.6
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        try:
            K.ikine(robot, [mid, 0.0, -0.30])
            lo = mid
        except K.WorkspaceError as exc:
            hi, failing_chain = mid, exc.chain
    q = K.ikine(robot, [lo, 0.0, -0.30])
    monkeypatch.undo()
    with pytest.raises(K.SingularityError) as err:
        K.jacob(robot, q)
    assert err.value.chain == failing_chain


@pytest.mark.parametrize('bad', [[np.nan, 0, -0.3], [0, 0], [[0, 0, -0.3, 1]], 'abc'])
def test_bad_input_raises_clearly(bad):
    with pytest.raises(ValueError):
        K.ikine(ROBOT, bad)
    with pytest.raises(ValueError):
        K.fkine(ROBOT, bad)
