"""The ROS graph: lockstep control steps per second of wall clock (bringup, 5 s of sim time),
with the default CPU placement (plant and controller on one CPU), without pinning, and with the
network profile (--network: Fast DDS's own transports) instead of the default loopback one.

RUNS runs each, median, slowest and fastest: on the shared VM this project is developed on,
single runs fall into one of two modes (docs/performance.md, "What is left").
"""
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]
RUNS = 5


def one(*extra) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / 'm.json'
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--duration', '5',
                              '--metrics-json', str(out), *extra], capture_output=True, text=True, timeout=300)
        if res.returncode != 0:
            raise RuntimeError(f'bringup failed:\n{res.stderr[-2000:]}')
        return json.loads(out.read_text())['steps_per_second']


def run():
    loop = [one() for _ in range(RUNS)]
    spread = [one('--cpus', 'none') for _ in range(RUNS)]
    network = [one('--network') for _ in range(RUNS)]
    median = statistics.median(loop)
    return [dict(name=f'lockstep through the ROS graph (fosmc, spiral1), median of {RUNS}', value=median,
                 unit='steps/s', target='>= 1500 steps/s', ok=median >= 1500),
            dict(name='  slowest / fastest of those runs', value=min(loop), unit='steps/s',
                 target=f'fastest {max(loop):.0f} steps/s', ok=None),
            dict(name=f'  the same with --cpus none (no pinning), median of {RUNS}', value=statistics.median(spread),
                 unit='steps/s', target=f'{min(spread):.0f}-{max(spread):.0f} steps/s', ok=None),
            dict(name='  ratio of the medians: loop on one CPU / no pinning', value=median / statistics.median(spread),
                 unit='x', ok=None),
            dict(name=f'  the same with --network (open profile), median of {RUNS}', value=statistics.median(network),
                 unit='steps/s', target=f'loopback / network: {median / statistics.median(network):.2f}x', ok=None)]
