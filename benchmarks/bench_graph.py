"""The ROS graph: lockstep control steps per second of wall clock (bringup, 5 s of sim time),
with the default CPU placement (plant and controller on one CPU) and without pinning; the
median of RUNS runs each (on a shared VM a run now and then lands in a slow spell).
"""
import json
import statistics
import pathlib
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]
RUNS = 3


def rate(*extra) -> float:
    return statistics.median(one(*extra) for _ in range(RUNS))


def one(*extra) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / 'm.json'
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--duration', '5',
                              '--metrics-json', str(out), *extra], capture_output=True, text=True, timeout=300)
        if res.returncode != 0:
            raise RuntimeError(f'bringup failed:\n{res.stderr[-2000:]}')
        return json.loads(out.read_text())['steps_per_second']


def run():
    loop, spread = rate(), rate('--cpus', 'none')
    return [dict(name=f'lockstep through the ROS graph (fosmc, spiral1), median of {RUNS}', value=loop, unit='steps/s',
                 target='>= 1500 steps/s', ok=loop >= 1500),
            dict(name='  the same with --cpus none (no pinning)', value=spread, unit='steps/s', ok=None),
            dict(name='  ratio: loop on one CPU / no pinning', value=loop / spread, unit='x', ok=None)]
