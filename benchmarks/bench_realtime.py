"""Real-time mode at 1 kHz and 500 Hz beside its floor, measured in the same run.

The floor (benchmarks/floor_loop.py): a JointState on a 1 kHz rclpy timer answered by a
Float64MultiArray from a second process, with the stack's QoS, middleware profile and the
CPU placement bringup uses in realtime (the ticker where the plant runs, the echo where the
controller runs): what the middleware and Python cost with no physics
and no control. The stack: ``bringup.py --realtime``. Reported: the share of periods left
unanswered (deadline misses) and the state-to-command latency p99, each as a ratio to the
floor's (goals at 1 kHz: misses <= 2x, p99 <= 1.5x).

Duration: $BENCH_REALTIME_S seconds per run (default 60).
"""
import json
import os
import pathlib
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]
FLOOR = pathlib.Path(__file__).resolve().parent / 'floor_loop.py'


def stack(period, duration, cpus=()):
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'rt.json'
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--realtime', '--period',
                              str(period), '--duration', str(duration), '--realtime-stats', str(stats), *cpus],
                             capture_output=True, text=True, timeout=duration * 3 + 120)
        if not stats.exists():
            raise RuntimeError(f'no realtime statistics (bringup exit {res.returncode}):\n{res.stderr[-2000:]}')
        return json.loads(stats.read_text()), res.returncode == 0


def floor(period, duration):
    from delta_bringup.bringup import default_cpus, parse_args
    from delta_bringup.processes import ProcessGroup, cpu_plan, reserve_domain_id
    plan = cpu_plan(default_cpus(parse_args(['--realtime'])))
    with tempfile.TemporaryDirectory() as tmp, reserve_domain_id() as domain:
        stats = pathlib.Path(tmp) / 'floor.json'
        group = ProcessGroup(domain, tmp)
        try:
            group.start('echo', [sys.executable, str(FLOOR), 'echo'], cpus=plan.controller)
            ticker = group.start('ticker', [sys.executable, str(FLOOR), 'ticker', str(period), str(duration),
                                            str(stats)], cpus=plan.plant)
            ticker.popen.wait(timeout=duration * 3 + 120)
        finally:
            group.stop_all()
        if not stats.exists():
            raise RuntimeError(f'no floor statistics:\n{ticker.log_tail()}')
        return json.loads(stats.read_text())


def one(period, duration):
    rate = f'{1 / period:.0f} Hz'
    f = floor(period, duration)
    s, completed = stack(period, duration)
    f_miss, s_miss = f['deadline_misses'] / max(1, f['ticks']), s['deadline_misses'] / max(1, s['ticks'])
    miss_ratio = s_miss / f_miss if f_miss else float('inf') if s_miss else 1.0
    p99_ratio = s['latency_p99_s'] / f['latency_p99_s']
    goals = period == 1e-3
    others = []
    if goals:       # the placement realtime does not use by default, for the choice of the default
        o, _ = stack(period, duration, ['--cpus', 'none'])
        o_miss = o['deadline_misses'] / max(1, o['ticks'])
        others.append(dict(name=f'stack {rate} with --cpus none: unanswered / p99', value=100 * o_miss, unit='%',
                           target=f'p99 {o["latency_p99_s"] * 1e6:.0f} us; default placement: {100 * s_miss:.1f} %, '
                                  f'{s["latency_p99_s"] * 1e6:.0f} us', ok=None))
    return [
        dict(name=f'realtime {rate}, {duration:.0f} s: run completed', value=float(completed), unit='(1 = yes)',
             target='' if completed else 'plant diverged (see bringup output)', ok=completed),
        dict(name=f'floor {rate}: ticks without an answer', value=100 * f_miss, unit='%',
             target=f'{f["deadline_misses"]} of {f["ticks"]} ticks', ok=None),
        dict(name=f'floor {rate}: latency p50 / p99', value=f['latency_p99_s'] * 1e6, unit='us (p99)',
             target=f'p50 {f["latency_p50_s"] * 1e6:.0f} us', ok=None),
        dict(name=f'stack {rate}: ticks without an answer', value=100 * s_miss, unit='%',
             target=f'{miss_ratio:.2f}x the floor' + (' (<= 2x)' if goals else ''),
             ok=miss_ratio <= 2.0 if goals else None),
        dict(name=f'stack {rate}: latency p50 / p99', value=s['latency_p99_s'] * 1e6, unit='us (p99)',
             target=f'{p99_ratio:.2f}x the floor' + (' (<= 1.5x)' if goals else '')
             + f'; p50 {s["latency_p50_s"] * 1e6:.0f} us', ok=p99_ratio <= 1.5 if goals else None),
    ] + others


def run():
    duration = float(os.environ.get('BENCH_REALTIME_S', '60'))
    return one(1e-3, duration) + one(2e-3, duration)
