"""Real-time mode at 1 kHz: deadline misses and state-to-command latency (bringup --realtime).

Duration: $BENCH_REALTIME_S seconds (default 60, as the issue asks).
"""
import json
import os
import pathlib
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]


def run():
    duration = float(os.environ.get('BENCH_REALTIME_S', '60'))
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'rt.json'
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--realtime', '--duration',
                              str(duration), '--realtime-stats', str(stats)], capture_output=True, text=True,
                             timeout=duration * 3 + 120)
        if not stats.exists():
            raise RuntimeError(f'no realtime statistics (bringup exit {res.returncode}):\n{res.stderr[-2000:]}')
        s = json.loads(stats.read_text())
    miss = s['deadline_misses'] / max(1, s['ticks'])
    return [
        dict(name=f'realtime {duration:.0f} s: ticks without an answer', value=100 * miss, unit='%',
             target=f'{s["deadline_misses"]} of {s["ticks"]} ticks', ok=None),
        dict(name='realtime state-to-command latency p50', value=s['latency_p50_s'] * 1e6, unit='us', target='',
             ok=None),
        dict(name='realtime state-to-command latency p99', value=s['latency_p99_s'] * 1e6, unit='us',
             target='< 1000 us', ok=s['latency_p99_s'] < 1e-3),
    ]
