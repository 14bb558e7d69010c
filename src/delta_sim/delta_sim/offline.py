"""The offline runner: plant, sensor, controller core and trajectory stepped in one process.

It performs exactly the computation of the lockstep ROS graph (same objects,
same order: true state -> sensor -> controller -> torque -> plant step), so
that its metrics equal those of a bringup run (tested to 1e-6 relative).
No ROS import.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from delta_control.core import ControllerCore
from delta_control.metrics import Metrics, tracking_metrics
from delta_description import DeltaRobot, load_robot
from delta_description.trajectories import Reference, resolve_name, sample_grid
from delta_sim.plant import ClosedChainPlant, make_plant
from delta_sim.scenarios import Sensor, scenario as make_scenario


@dataclasses.dataclass
class OfflineResult:
    t: np.ndarray            # s, (N,)
    q: np.ndarray            # true joint angles, rad (N, 3)
    qd: np.ndarray           # true joint rates, rad/s
    q_measured: np.ndarray   # what the controller saw
    p: np.ndarray            # true platform position, m
    pd: np.ndarray           # m/s
    tau: np.ndarray          # commanded (= applied) torque, N m
    s: np.ndarray            # sliding surface
    saturated: np.ndarray    # bool
    reference: Reference
    metrics: Metrics


def run_offline(controller_type: str = 'fosmc', trajectory: str = 'spiral1', scenario: str = 'nominal',
                duration: float = 10.0, period: float = 1e-3, seed: int = 0, gains: dict | None = None,
                robot: DeltaRobot | None = None, model=None, plant: ClosedChainPlant | None = None,
                engine: str = 'pybullet', substeps: int = 1, integrator: str = 'Euler') -> OfflineResult:
    """Run one experiment without ROS and return the signals and the Eq. 32-35 metrics.

    ``engine`` (delta_sim.plant.ENGINES), ``substeps`` (physics steps per control period) and
    ``integrator`` (MuJoCo's) choose the plant, unless a ``plant`` is given."""
    robot = robot or load_robot()
    ref = sample_grid(robot, resolve_name(trajectory), duration, period)
    plant_cfg, sensor_cfg = make_scenario(scenario, period, seed)
    plant_cfg = dataclasses.replace(plant_cfg, engine=engine, substeps=substeps, integrator=integrator)
    own_plant = plant is None
    if own_plant:
        plant = make_plant(robot, plant_cfg)
    sensor = Sensor(sensor_cfg, period)
    core = ControllerCore(robot, period, controller_type, gains=gains, model=model)
    n = len(ref) - 1                      # states 0..N-1 are answered; the last grid point ends the run
    rec = {k: np.zeros((n, 3)) for k in ('q', 'qd', 'qm', 'p', 'pd', 'tau', 's')}
    sat = np.zeros((n, 3), dtype=bool)
    try:
        plant.reset(ref.q[0])
        for k in range(n):
            q, qd = plant.q, plant.qd
            p, pd, _ = plant.platform_state()
            qm, qdm = sensor.measure(q, qd)
            out = core.compute(qm, qdm, ref.q[k], ref.qd[k], ref.qdd[k])
            rec['q'][k], rec['qd'][k], rec['qm'][k], rec['p'][k], rec['pd'][k] = q, qd, qm, p, pd
            rec['tau'][k], rec['s'][k], sat[k] = out.tau, out.s, out.saturated
            plant.step(out.tau)
    finally:
        if own_plant:
            plant.close()
    metrics = tracking_metrics(rec['q'], rec['qd'], ref.q[:n], ref.qd[:n], rec['p'], rec['pd'],
                               ref.p[:n], ref.pd[:n], rec['tau'])
    return OfflineResult(ref.t[:n], rec['q'], rec['qd'], rec['qm'], rec['p'], rec['pd'], rec['tau'],
                         rec['s'], sat, ref, metrics)
