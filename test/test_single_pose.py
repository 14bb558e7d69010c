"""One pose (shape (3,)) takes the scalar path; a batch (N, 3) the numpy one: same numbers to
1e-12, same exceptions (the batch of one row below is the reference)."""
import numpy as np
import pytest

from delta_description import DeltaDynamics, WorkspaceError, fkine, ikine, jacob, jacob_dot, load_robot
from delta_description import kinematics as K

ROBOT = load_robot()
MODEL = DeltaDynamics(ROBOT)
RNG = np.random.default_rng(7)


def poses(n=25):
    r = 0.09 * np.sqrt(RNG.uniform(size=n))
    ang = RNG.uniform(0, 2 * np.pi, size=n)
    p = np.stack([r * np.cos(ang), r * np.sin(ang), RNG.uniform(-0.33, -0.25, n)], axis=1)
    return p, ikine(ROBOT, p), RNG.normal(size=(n, 3)), RNG.normal(size=(n, 3)), RNG.normal(size=(n, 3))


def test_the_dispatch_tells_one_pose_from_a_batch():
    assert K.one_pose([0.0, 0.1, 0.2]) and K.one_pose(np.zeros(3)) and K.one_pose((1, 2, 3))
    assert not K.one_pose(np.zeros((1, 3))) and not K.one_pose([[0.0, 0.1, 0.2]])


@pytest.mark.parametrize('as_list', [False, True])
def test_every_function_on_one_pose_equals_the_batch_path(as_list):
    p, q, qd, qdd, f = poses()
    for i in range(len(q)):
        one = (lambda x: x.tolist()) if as_list else (lambda x: x)
        pi, qi, qdi, qddi, fi = (one(x[i]) for x in (p, q, qd, qdd, f))
        row = lambda x, i=i: x[i:i + 1]
        pairs = [
            (ikine(ROBOT, pi), ikine(ROBOT, row(p))[0]),
            (fkine(ROBOT, qi), fkine(ROBOT, row(q))[0]),
            (jacob(ROBOT, qi), jacob(ROBOT, row(q))[0]),
            (jacob_dot(ROBOT, qi, qdi), jacob_dot(ROBOT, row(q), row(qd))[0]),
            (MODEL.inertia(qi), MODEL.inertia(row(q))[0]),
            (MODEL.coriolis(qi, qdi), MODEL.coriolis(row(q), row(qd))[0]),
            (MODEL.gravload(qi), MODEL.gravload(row(q))[0]),
            (MODEL.rne(qi, qdi, qddi), MODEL.rne(row(q), row(qd), row(qdd))[0]),
            (MODEL.rne(qi, qdi, qddi, payload=0.3, f_ext=fi), MODEL.rne(row(q), row(qd), row(qdd), 0.3, row(f))[0]),
            (MODEL.accel(qi, qdi, qddi), MODEL.accel(row(q), row(qd), row(qdd))[0]),
            (MODEL.accel(qi, qdi, qddi, 0.2, fi), MODEL.accel(row(q), row(qd), row(qdd), 0.2, row(f))[0]),
        ]
        for k, (single, batch) in enumerate(pairs):
            assert isinstance(single, np.ndarray) and single.shape == batch.shape, k
            assert np.allclose(single, batch, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(batch)))), (k, i)


def test_the_scalar_path_raises_what_the_batch_path_raises():
    far = [0.5, 0.0, -0.2]
    for fn in (lambda x: ikine(ROBOT, x),):
        with pytest.raises(WorkspaceError) as one:
            fn(far)
        with pytest.raises(WorkspaceError) as batch:
            fn([far])
        assert str(one.value) == str(batch.value) and one.value.chain == batch.value.chain
    straight = [0.0, 0.0, 0.0]       # upper arms horizontal: still a pose, not singular
    assert np.allclose(jacob(ROBOT, straight), jacob(ROBOT, [straight])[0], atol=1e-12)
    for bad in ([np.nan, 0.0, 0.0], [0.1, 0.2]):
        for fn in (lambda x: fkine(ROBOT, x), lambda x: MODEL.gravload(x), lambda x: ikine(ROBOT, x)):
            with pytest.raises(ValueError):
                fn(bad)
    # poses where the batch path refuses (no closure, a singularity): the scalar path refuses the same way
    refused = 0
    grid = np.linspace(-3.0, 3.0, 9)      # beyond the joint limits: fkine and jacob do not check them
    for q in np.array(np.meshgrid(grid, grid, grid)).reshape(3, -1).T:
        for fn in (lambda x: fkine(ROBOT, x), lambda x: jacob(ROBOT, x), lambda x: MODEL.inertia(x)):
            try:
                expected = fn(q[None])[0]
            except WorkspaceError as exc:
                refused += 1
                with pytest.raises(type(exc)):
                    fn(q)
            else:
                assert np.allclose(fn(q), expected, atol=1e-12)
    assert refused > 0
