"""The offline runner: plant, sensor, controller core and trajectory stepped in one process.

It performs exactly the computation of the lockstep ROS graph (same objects,
same order: true state -> sensor -> controller -> torque -> plant step), so
that its metrics equal those of a bringup run (tested to 1e-6 relative).
No ROS import.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from delta_control.core import ControllerCore
from delta_control.law_api import DEFAULT_LAW
from delta_control.metrics import Metrics, tracking_metrics
from delta_description import DeltaRobot, load_robot
from delta_description.trajectories import Reference, resolve_name, sample_grid
from delta_sim import offline_kernel
from delta_sim.engines import make_plant
from delta_sim.plant import ClosedChainPlant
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
    loop_seconds: float = 0.0  # wall clock of the period loop alone (no set-up, no metrics): make bench


def run_offline(controller_type: str = DEFAULT_LAW, trajectory: str = 'spiral1', scenario: str = 'nominal',
                duration: float = 10.0, period: float = 1e-3, seed: int = 0, gains: dict | None = None,
                robot: DeltaRobot | None = None, model=None, plant: ClosedChainPlant | None = None,
                engine: str = 'pybullet', substeps: int = 1, integrator: str = 'Euler',
                fused: bool = True, reference: Reference | None = None, events=()) -> OfflineResult:
    """Run one experiment without ROS and return the signals and the Eq. 32-35 metrics.

    ``engine`` (delta_sim.plant.ENGINES), ``substeps`` (physics steps per control period) and
    ``integrator`` (MuJoCo's) choose the plant, unless a ``plant`` is given.

    The loop runs fused (:mod:`delta_sim.offline_kernel`: measurement, controller tick and record
    in one compiled call per period) whenever the controller's law runs compiled (the lumped
    model and an Oustaloup memory) and the sensor adds only position noise; else, or with
    ``fused=False``, each object's own method per period: the definition the fused loop is tested
    against (bitwise equal). Both raise the same errors.

    ``reference``: follow this one (on the control grid from t = 0; e.g. a pick-and-place
    cycle, delta_control.timing) instead of ``trajectory`` for ``duration``.

    ``events``: (period k, fn) pairs, k ascending; ``fn(plant)`` runs at the start of period k,
    before the state is measured (a gripper taking an object: ``plant.set_payload``)."""
    robot = robot or load_robot()
    ref = reference if reference is not None else sample_grid(robot, resolve_name(trajectory), duration, period)
    plant_cfg, sensor_cfg = make_scenario(scenario, period, seed)
    plant_cfg = dataclasses.replace(plant_cfg, engine=engine, substeps=substeps, integrator=integrator)
    own_plant = plant is None
    if own_plant:
        plant = make_plant(robot, plant_cfg)
    sensor = Sensor(sensor_cfg, period)
    core = ControllerCore(robot, period, controller_type, gains=gains, model=model)
    n = len(ref) - 1                      # states 0..N-1 are answered; the last grid point ends the run
    for k, _fn in events:
        if not (isinstance(k, (int, np.integer)) and 0 <= k < n):
            raise ValueError(f'an event at period {k!r} is outside the run (periods 0..{n - 1})')
    record = np.zeros((offline_kernel.ROWS, n, 3))
    try:
        plant.reset(ref.q[0])
        started = time.perf_counter()
        if fused and core.law.runs_compiled_offline(core.memory) and not sensor_cfg.velocity_from_position:
            _fused_loop(plant, sensor, core, ref, record, events)
        else:
            _object_loop(plant, sensor, core, ref, record, events)
        loop_seconds = time.perf_counter() - started
    finally:
        if own_plant:
            plant.close()
    R = offline_kernel
    q, qd, qm, p, pd, tau, s = (record[row] for row in (R.Q, R.QD, R.Q_MEASURED, R.P, R.PD, R.TAU_ROW, R.S_ROW))
    metrics = tracking_metrics(q, qd, ref.q[:n], ref.qd[:n], p, pd, ref.p[:n], ref.pd[:n], tau)
    return OfflineResult(ref.t[:n], q, qd, qm, p, pd, tau, s, record[R.SATURATED_ROW] > 0.5, ref, metrics,
                         loop_seconds)


def _event_queue(events):
    queue = sorted(events, key=lambda e: e[0])
    return queue, (queue[0][0] if queue else -1)


def _fire(queue, k, plant):
    """Run the events of period k; the period of the next one (-1: none)."""
    while queue and queue[0][0] <= k:
        queue.pop(0)[1](plant)
    return queue[0][0] if queue else -1


def _object_loop(plant: ClosedChainPlant, sensor: Sensor, core: ControllerCore, ref: Reference,
                 record: np.ndarray, events=()) -> None:
    """One period at a time through the plant's, the sensor's and the controller's own methods."""
    R = offline_kernel
    queue, next_event = _event_queue(events)
    for k in range(record.shape[1]):
        if k == next_event:
            next_event = _fire(queue, k, plant)
        q, qd = plant.q, plant.qd
        p, pd, _ = plant.platform_state()
        qm, qdm = sensor.measure(q, qd)
        out = core.compute(qm, qdm, ref.q[k], ref.qd[k], ref.qdd[k])
        record[R.Q, k], record[R.QD, k], record[R.Q_MEASURED, k], record[R.P, k], record[R.PD, k] = q, qd, qm, p, pd
        record[R.TAU_ROW, k], record[R.S_ROW, k], record[R.SATURATED_ROW, k] = out.tau, out.s, out.saturated
        plant.step(out.tau)


def _fused_loop(plant: ClosedChainPlant, sensor: Sensor, core: ControllerCore, ref: Reference,
                record: np.ndarray, events=()) -> None:
    """The same periods with the measurement, the tick and the record in one compiled call each."""
    n = record.shape[1]
    noise = sensor.noise_draws(n)
    kernel_args, memory_arrays = core.law.tick_arguments(core.memory)
    qm, qdm, out = np.empty(3), np.empty(3), np.empty((offline_kernel.OUT_ROWS, 3))
    state = core.states[core.controller_type]
    constants = (noise, ref.q, ref.qd, ref.qdd, record, *kernel_args, *memory_arrays, state, qm, qdm, out)
    control_period, advance, platform_motion = type(core.law).compiled_period, plant.advance, plant.platform_motion
    q, qd = plant.q.tolist(), plant.qd.tolist()
    queue, next_event = _event_queue(events)
    for k in range(n):
        if k == next_event:
            next_event = _fire(queue, k, plant)
        p, pd = platform_motion()
        status, t0, t1, t2 = control_period(k, q[0], q[1], q[2], qd[0], qd[1], qd[2], p[0], p[1], p[2],
                                            pd[0], pd[1], pd[2], *constants)
        if status:
            _raise_as_object_loop(status, core, qm, qdm, ref, k)
        q, qd = advance(t0, t1, t2)
    memory = core.memory
    memory.frac, memory.dfrac = out[offline_kernel.MEM_FRAC].copy(), out[offline_kernel.MEM_DFRAC].copy()
    memory.ticks += n


def _raise_as_object_loop(status: int, core: ControllerCore, qm, qdm, ref: Reference, k: int):
    """Raise what core.compute raises for period k's sample (the fused tick found it bad)."""
    if status == offline_kernel.NON_FINITE_TORQUE:
        raise core.non_finite_torque(qm)        # the memory has moved: no second tick
    core.compute(qm.copy(), qdm.copy(), ref.q[k], ref.qd[k], ref.qdd[k])   # input or pose: raises, memory untouched
    raise AssertionError(f'the fused tick refused period {k} (status {status}) and the controller core did not')
