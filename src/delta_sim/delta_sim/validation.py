"""Agreement of the plant (either engine) with the delta_description model (no ROS).

Used by the tests and by ``scripts/plant_report.py`` (the figures in docs/plant.md).
"""
from __future__ import annotations

import numpy as np

from delta_description import DeltaDynamics, ikine
from delta_description.trajectories import sample_grid

from .plant import ClosedChainPlant


def plant_response(plant: ClosedChainPlant, q, tau, periods: int = 1) -> np.ndarray:
    """Mean joint acceleration (rad/s^2) of the plant from rest at q under tau over ``periods``.

    One period is exact for a rigid constraint solve (pybullet); MuJoCo's soft loop constraints
    take a few time constants (2 dt each) to carry their load, so its first period
    misreads the statics by up to 0.15 % and 50 periods by < 1e-6 (docs/plant.md).
    """
    plant.reset(q)
    for _ in range(periods):
        plant.step(tau)
    return plant.qd / (periods * plant.period)


def static_holding_torque(plant: ClosedChainPlant, q, guess, delta: float = 0.01,
                          periods: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The plant's own holding torque at q, and its joint-space inertia there.

    The acceleration is affine in the torque (qdd = M^-1 (tau - G)); three
    probes of ``delta`` N m around ``guess`` identify M^-1, and the holding
    torque is guess - M qdd(guess).
    """
    a0 = plant_response(plant, q, guess, periods)
    Minv = np.stack([(plant_response(plant, q, guess + delta * np.eye(3)[k], periods) - a0) / delta
                     for k in range(3)], axis=1)
    M = np.linalg.inv(Minv)
    return guess - M @ a0, M


def inverse_dynamics_residual(plant: ClosedChainPlant, model: DeltaDynamics, run_result) -> np.ndarray:
    """Applied torque minus model torque along a closed-loop run, (N-1, 3) N m.

    The plant integrates qd[k+1] = qd[k] + h qdd[k] under tau[k] (semi-implicit
    Euler), so qdd[k] = (qd[k+1] - qd[k]) / h is its acceleration over step k.
    """
    h = plant.period
    qdd = (run_result.qd[1:] - run_result.qd[:-1]) / h
    return run_result.tau[:-1] - model.rne(run_result.q[:-1], run_result.qd[:-1], qdd)


def spiral_run(plant: ClosedChainPlant, law, memory, name: str, duration: float):
    from delta_control.simulate import closed_loop
    return closed_loop(plant, law, memory, sample_grid(plant.robot, name, duration, plant.period))


HOLD_POINTS = ([0.0, 0.0, -0.285], [0.05, 0.03, -0.30], [-0.06, -0.05, -0.27])


def static_gravity_errors(plant: ClosedChainPlant, model: DeltaDynamics, periods: int = 1) -> list[float]:
    """``max |tau_hold - G| / max |G|`` at the test poses (holding torque probed over ``periods``)."""
    out = []
    for p in HOLD_POINTS:
        q = ikine(plant.robot, p)
        G = model.gravload(q)
        hold, _ = static_holding_torque(plant, q, G, periods=periods)
        out.append(float(np.max(np.abs(hold - G)) / np.max(np.abs(G))))
    return out
