"""The ROS graph: lockstep control steps per second of wall clock (bringup, 5 s of sim time)."""
import json
import pathlib
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]


def run():
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / 'm.json'
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--duration', '5',
                              '--metrics-json', str(out)], capture_output=True, text=True, timeout=300)
        if res.returncode != 0:
            raise RuntimeError(f'bringup failed:\n{res.stderr[-2000:]}')
        rate = json.loads(out.read_text())['steps_per_second']
    return [dict(name='lockstep through the ROS graph (fosmc, spiral1)', value=rate, unit='steps/s',
                 target='>= 1500 steps/s', ok=rate >= 1500)]
