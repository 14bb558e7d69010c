"""delta_sim: one plant period; plant + FOSMC offline on the 10 s spirals (real-time factor)."""
import pathlib
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402

from delta_sim.offline import run_offline  # noqa: E402
from delta_description import DeltaDynamics, ikine, load_robot  # noqa: E402
from delta_sim.plant import DeltaPlant  # noqa: E402


def run():
    robot = load_robot()
    plant = DeltaPlant(robot)
    q = ikine(robot, [0.0, 0.0, -0.285])
    G = DeltaDynamics(robot).gravload(q)
    plant.reset(q)
    step = median_seconds(lambda: plant.step(G), repeat=7, number=500)
    plant.close()
    rows = [dict(name='plant period (apply, step, read)', value=step * 1e6, unit='us', target='<= 50 us',
                 ok=step <= 50e-6)]
    # warm-up: loads (or, after a change, compiles) the controller's numba kernel, once per process
    t0 = time.perf_counter()
    run_offline('fosmc', '1', 'nominal', 0.01)
    rows.append(dict(name='first tick of a process (kernel load or compile)', value=time.perf_counter() - t0,
                     unit='s', target='', ok=None))
    for traj in ('1', '2', '3'):
        t0 = time.perf_counter()
        run_offline('fosmc', traj, 'nominal', 10.0)
        factor = 10.0 / (time.perf_counter() - t0)
        rows.append(dict(name=f'plant + FOSMC offline, spiral{traj}, 10 s', value=factor, unit='x real time',
                         target='>= 15x', ok=factor >= 15))
    return rows
