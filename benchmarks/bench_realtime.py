"""Real-time mode at 1 kHz (and 500 Hz): deadline misses and state-to-command latency (bringup --realtime).

Duration: $BENCH_REALTIME_S seconds (default 60, as the issue asks).
"""
import json
import os
import pathlib
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]


def one(period, duration):
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'rt.json'
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--realtime', '--period',
                              str(period), '--duration', str(duration), '--realtime-stats', str(stats)],
                             capture_output=True, text=True, timeout=duration * 3 + 120)
        if not stats.exists():
            raise RuntimeError(f'no realtime statistics (bringup exit {res.returncode}):\n{res.stderr[-2000:]}')
        s = json.loads(stats.read_text())
    rate = f'{1 / period:.0f} Hz'
    miss = s['deadline_misses'] / max(1, s['ticks'])
    completed = res.returncode == 0
    return [
        dict(name=f'realtime {rate}, {duration:.0f} s: run completed', value=float(completed), unit='(1 = yes)',
             target='' if completed else 'plant diverged (see bringup output)', ok=completed),
        dict(name=f'realtime {rate}: ticks without an answer', value=100 * miss, unit='%',
             target=f'{s["deadline_misses"]} of {s["ticks"]} ticks', ok=None),
        dict(name=f'realtime {rate}: state-to-command latency p50', value=s['latency_p50_s'] * 1e6, unit='us',
             target='', ok=None),
        dict(name=f'realtime {rate}: state-to-command latency p99', value=s['latency_p99_s'] * 1e6, unit='us',
             target='< 1000 us', ok=s['latency_p99_s'] < 1e-3),
    ]


def run():
    duration = float(os.environ.get('BENCH_REALTIME_S', '60'))
    return one(1e-3, duration) + one(2e-3, duration)
