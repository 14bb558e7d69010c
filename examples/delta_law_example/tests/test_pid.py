"""The example law on its own: a hand calculation, its integral state, and what the integral buys."""
import numpy as np

from delta_control.laws import TrackingMemory, make_law
from delta_control.models import make_model
from delta_control.simulate import ModelPlant, closed_loop
from delta_description import DeltaDynamics, load_robot
from delta_description.trajectories import sample_grid

from delta_law_example.pid import PIDLaw

H = 1e-3


class FixedModel:
    name = 'fixed'
    M = np.array([[0.04, 0.001, 0.0], [0.001, 0.05, 0.002], [0.0, 0.002, 0.06]])
    C = np.array([[0.0, 0.01, -0.02], [0.03, 0.0, 0.0], [0.0, -0.01, 0.005]])
    G = np.array([-0.2, -0.25, -0.3])

    def mcg(self, q, qd):
        return self.M, self.C, self.G


def test_hand_calculation_and_the_integral_state():
    law = PIDLaw(FixedModel(), 15.0, kp=80.0, kd=20.0, ki=50.0)
    q, qd = np.array([0.3, 0.2, 0.25]), np.array([0.1, -0.2, 0.05])
    q_d, qd_d, qdd_d = np.array([0.29, 0.21, 0.25]), np.array([0.12, -0.1, 0.0]), np.array([1.0, -0.5, 0.2])
    state = law.new_state()
    state[0] = [0.001, -0.002, 0.0]
    e, ed = q - q_d, qd - qd_d
    integral = state[0] + H * e
    out = law.step(TrackingMemory(H), q, qd, q_d, qd_d, qdd_d, state)
    expected = FixedModel.M @ (qdd_d - 20 * ed - 80 * e - 50 * integral) + FixedModel.C @ qd + FixedModel.G
    np.testing.assert_allclose(out.tau, expected, atol=1e-12)
    np.testing.assert_allclose(state[0], integral, atol=1e-15)


def test_the_integral_removes_the_offset_pd_keeps_under_a_constant_disturbance():
    robot = load_robot()
    ref = sample_grid(robot, 'spiral3', duration=4.0)
    push = lambda t: np.array([0.15, -0.1, 0.12])                 # N m, constant
    errors = {}
    for kind in ('pd', 'pid'):
        law = make_law(kind, make_model(robot), robot.effort_limit)
        res = closed_loop(ModelPlant(DeltaDynamics(robot), disturbance=push), law, TrackingMemory(H), ref)
        errors[kind] = np.abs(res.q - res.q_d)[-500:].max()
    assert errors['pd'] > 0.01                                    # |M^-1 d| / kp
    assert errors['pid'] < 0.05 * errors['pd']
