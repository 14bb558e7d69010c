"""delta_sim: one plant period; plant + FOSMC offline on the 10 s spirals (real-time factor), and
a closed-loop offline period (the loop alone: plant wrapper, sensor, controller tick, record) as a
ratio to the engine's own step in the same run (each ``stepSimulation`` of it timed; goal <= 1.5x). The same for the MuJoCo plant (bare mj_step; plant period goal <= 25 us;
offline at 1 ms >= 10x real time)."""
import contextlib
import pathlib
import sys
import time
import types


sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402

from delta_sim.offline import run_offline  # noqa: E402
from delta_description import DeltaDynamics, ikine, load_robot  # noqa: E402
from delta_sim.engines import make_plant  # noqa: E402
from delta_sim.plant import DeltaPlant, PlantConfig  # noqa: E402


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
    import delta_sim.plant
    for traj in ('1', '2', '3'):
        rows += offline_rows(f'spiral{traj}', traj, delta_sim.plant, 'stepSimulation', 'pybullet')
    return rows + mujoco_rows(robot, q, G)


@contextlib.contextmanager
def timed_engine_step(module, name):
    """Time every call of ``module``'s engine (its attribute ``pybullet`` or ``mujoco``) function
    ``name`` while inside; yields [seconds, calls]."""
    attr = 'pybullet' if hasattr(module, 'pybullet') else 'mujoco'
    engine = getattr(module, attr)
    real, total = getattr(engine, name), [0.0, 0]

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        real(*args, **kwargs)
        total[0] += time.perf_counter() - t0
        total[1] += 1

    # the engine module with that one function timed; a plain namespace, so that every other
    # attribute costs the plant what the module's would
    setattr(module, attr, types.SimpleNamespace(**{**vars(engine), name: timed}))
    try:
        yield total
    finally:
        setattr(module, attr, engine)


def offline_rows(label, traj, plant_module, step_name, engine, prefix=''):
    """A 10 s FOSMC run end to end (real-time factor), then a second run whose period loop is timed
    beside every engine step in it (the same run: the host's speed moves between runs; the
    timing of the steps, ~0.4 us a call, is counted in the loop: the ratio errs high)."""
    t0 = time.perf_counter()
    run_offline('fosmc', traj, 'nominal', 10.0, engine=engine)
    elapsed = time.perf_counter() - t0
    with timed_engine_step(plant_module, step_name) as engine_step:
        result = run_offline('fosmc', traj, 'nominal', 10.0, engine=engine)
    periods = len(result.t)
    step = engine_step[0] / engine_step[1]
    period = result.loop_seconds / periods
    return [dict(name=f'{prefix}plant + FOSMC offline, {label}, 10 s', value=10.0 / elapsed, unit='x real time',
                 target='end to end (set-up and metrics included)', ok=None),
            dict(name=f'{prefix}  a closed-loop period / the {step_name} in it', value=period / step, unit='x',
                 target=f'{period * 1e6:.1f} us / {step * 1e6:.1f} us' + (' (<= 1.5x)' if not prefix else ''),
                 ok=(period <= 1.5 * step) if not prefix else None)]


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
    import delta_sim.mujoco_plant
    offline = offline_rows('spiral1', '1', delta_sim.mujoco_plant, 'mj_step', 'mujoco', prefix='MuJoCo: ')
    offline[0]['target'] += ' (>= 10x real time)'
    offline[0]['ok'] = offline[0]['value'] >= 10.0
    return rows + offline
