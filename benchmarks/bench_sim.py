"""delta_sim: one plant period; plant + FOSMC offline on the 10 s spirals (real-time factor), and
a closed-loop offline step as a ratio to one bare ``stepSimulation`` of the same plant (the
physics engine's own cost, measured in the same run; goal <= 1.5x). The same for the MuJoCo plant
(bare mj_step; plant period goal <= 25 us; offline at 1 ms >= 10x real time)."""
import pathlib
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402

from delta_sim.offline import run_offline  # noqa: E402
from delta_description import DeltaDynamics, ikine, load_robot  # noqa: E402
from delta_sim.plant import DeltaPlant, PlantConfig, make_plant  # noqa: E402


def run():
    robot = load_robot()
    plant = DeltaPlant(robot)
    q = ikine(robot, [0.0, 0.0, -0.285])
    G = DeltaDynamics(robot).gravload(q)
    plant.reset(q)
    step = median_seconds(lambda: plant.step(G), repeat=7, number=500)
    import pybullet
    client = plant._client
    bare = median_seconds(lambda: pybullet.stepSimulation(physicsClientId=client), repeat=7, number=500)
    plant.close()
    rows = [dict(name='bare stepSimulation of the plant', value=bare * 1e6, unit='us', target='(the limit)', ok=None),
            dict(name='plant period (apply, step, read)', value=step * 1e6, unit='us',
                 target=f'{step / bare:.2f}x the bare step (<= 50 us)', ok=step <= 50e-6)]
    # warm-up: loads (or, after a change, compiles) the controller's numba kernel, once per process
    t0 = time.perf_counter()
    run_offline('fosmc', '1', 'nominal', 0.01)
    rows.append(dict(name='first tick of a process (kernel load or compile)', value=time.perf_counter() - t0,
                     unit='s', target='', ok=None))
    for traj in ('1', '2', '3'):
        t0 = time.perf_counter()
        run_offline('fosmc', traj, 'nominal', 10.0)
        elapsed = time.perf_counter() - t0
        factor = 10.0 / elapsed
        per_step = elapsed / 10_000
        rows.append(dict(name=f'plant + FOSMC offline, spiral{traj}, 10 s', value=factor, unit='x real time',
                         target=f'a step {per_step * 1e6:.0f} us = {per_step / bare:.2f}x the bare step (<= 1.5x)',
                         ok=per_step <= 1.5 * bare))
    return rows + mujoco_rows(robot, q, G)


def mujoco_rows(robot, q, G):
    """The MuJoCo plant: bare mj_step, the plant period, an offline run (issue: <= 25 us, >= 10x)."""
    import mujoco
    plant = make_plant(robot, PlantConfig(engine='mujoco'))
    plant.reset(q)
    step = median_seconds(lambda: plant.step(G), repeat=7, number=500)
    model, data = plant.model, plant.data
    bare = median_seconds(lambda: mujoco.mj_step(model, data), repeat=7, number=500)
    plant.close()
    rows = [dict(name='MuJoCo: bare mj_step of the plant', value=bare * 1e6, unit='us', target='(the limit)', ok=None),
            dict(name='MuJoCo: plant period (apply, step, read)', value=step * 1e6, unit='us',
                 target=f'{step / bare:.2f}x the bare step (<= 25 us)', ok=step <= 25e-6)]
    t0 = time.perf_counter()
    run_offline('fosmc', '1', 'nominal', 10.0, engine='mujoco')
    elapsed = time.perf_counter() - t0
    per_step = elapsed / 10_000
    rows.append(dict(name='MuJoCo: plant + FOSMC offline, spiral1, 10 s', value=10.0 / elapsed, unit='x real time',
                     target=f'a step {per_step * 1e6:.0f} us = {per_step / bare:.2f}x the bare mj_step (>= 10x real time)',
                     ok=10.0 / elapsed >= 10.0))
    return rows
