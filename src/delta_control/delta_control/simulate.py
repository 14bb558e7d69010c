"""Closed-loop runs without ROS: a plant, a law, a reference, one loop.

A plant is anything with ``reset(q, qd)`` and ``step(tau) -> (q, qd)`` that
advances one control period under a zero-order-hold torque. Two exist: the
:class:`ModelPlant` here (the lumped model integrated by RK4, for control
tests and quick studies) and the pybullet plant of delta_sim.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, Protocol

import numpy as np

from delta_description import DeltaDynamics
from delta_description.trajectories import Reference

from .laws import ComputedTorqueLaw, TrackingMemory


class Plant(Protocol):
    period: float

    def reset(self, q, qd) -> None: ...

    def step(self, tau) -> tuple[np.ndarray, np.ndarray]: ...


class ModelPlant:
    """The lumped model as a plant: RK4 over one period with the torque held.

    disturbance(t) -> (3,) N m is added to the motor torque (a matched
    disturbance); payload (kg) rides on the platform.
    """

    def __init__(self, dynamics: DeltaDynamics, period: float = 1e-3,
                 disturbance: Callable[[float], np.ndarray] | None = None, payload: float = 0.0):
        self.dynamics = dynamics.with_payload(payload) if payload else dynamics
        self.period = float(period)
        self.disturbance = disturbance
        self.t = 0.0
        self.q = np.zeros(3)
        self.qd = np.zeros(3)

    def reset(self, q, qd) -> None:
        self.t = 0.0
        self.q = np.array(q, dtype=float)
        self.qd = np.array(qd, dtype=float)

    def _f(self, q, qd, tau):
        T = self.dynamics.terms(q, qd)
        rhs = tau - np.array(T.C) @ qd - np.array(T.G) - np.array(T.F)
        return np.linalg.solve(np.array(T.M), rhs)

    def step(self, tau):
        h = self.period
        tau = np.asarray(tau, dtype=float)
        if self.disturbance is not None:
            tau = tau + self.disturbance(self.t)
        q, v = self.q, self.qd
        a1 = self._f(q, v, tau)
        a2 = self._f(q + 0.5 * h * v, v + 0.5 * h * a1, tau)
        a3 = self._f(q + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2, tau)
        a4 = self._f(q + h * (v + 0.5 * h * a2), v + h * a3, tau)
        self.q = q + h * v + h * h / 6.0 * (a1 + a2 + a3)
        self.qd = v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        self.t += h
        return self.q.copy(), self.qd.copy()


@dataclasses.dataclass
class RunResult:
    """Samples k = 0..N-1 at t_k: the state the law saw and the torque it sent."""

    t: np.ndarray          # s, (N,)
    q: np.ndarray          # rad, (N, 3) measured joint angles
    qd: np.ndarray         # rad/s
    q_d: np.ndarray        # rad, reference
    qd_d: np.ndarray
    tau: np.ndarray        # N m, applied (saturated)
    s: np.ndarray          # sliding surface
    saturated: np.ndarray  # bool (N, 3)


def closed_loop(plant: Plant, law: ComputedTorqueLaw, memory: TrackingMemory, ref: Reference,
                law_for_tick: Callable[[int], ComputedTorqueLaw] | None = None) -> RunResult:
    """Run ``law`` on ``plant`` along ``ref`` (sampled at the plant period).

    The plant starts at rest at the reference's first pose. ``law_for_tick``
    may pick a different law per tick (switching experiments).
    """
    n = len(ref)
    out = {k: np.zeros((n, 3)) for k in ('q', 'qd', 'tau', 's')}
    sat = np.zeros((n, 3), dtype=bool)
    plant.reset(ref.q[0], np.zeros(3))
    memory.reset()
    q, qd = ref.q[0].copy(), np.zeros(3)
    states: dict[int, np.ndarray] = {}          # each law's own state (by law object), from rest
    for k in range(n):
        active = law if law_for_tick is None else law_for_tick(k)
        state = states.setdefault(id(active), active.new_state())
        o = active.step(memory, q, qd, ref.q[k], ref.qd[k], ref.qdd[k], state)
        out['q'][k], out['qd'][k], out['tau'][k], out['s'][k] = q, qd, o.tau, o.s
        sat[k] = o.saturated
        q, qd = plant.step(o.tau)
    return RunResult(ref.t, out['q'], out['qd'], ref.q, ref.qd, out['tau'], out['s'], sat)
