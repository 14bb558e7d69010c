#!/usr/bin/env python3
"""Soak: the stack in real-time mode with controller switches every few seconds (not part of make test).

    .venv/bin/python benchmarks/soak.py [--duration 600] [--period 0.002] [--switch-every 3]

Reports the resident memory of each process at start, after a warm-up (--warmup s of wall
time: every publisher's history of QOS_DEPTH samples for late joiners is full by then, a
bounded cache by design) and at the end (goal: growth < 10 MB), a timeline per minute,
deadline misses and the state-to-command latency p99 per 10 s of sim time. (Real-time
at 1 kHz is beyond this machine's Python graph, docs/performance.md; the default is 500 Hz.)
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

from delta_control.law_api import law_names
from delta_sim.latency import missed_share

REPO = pathlib.Path(__file__).resolve().parents[1]


def rss_mb(pid):
    try:
        for line in open(f'/proc/{pid}/status'):
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return float('nan')
    return float('nan')


def children(pid):
    from delta_bringup.processes import child_processes
    return {next((m for m in ('plant_node', 'controller_node', 'trajectory_node') if m in cmd), cmd[:30]): p
            for p, cmd in child_processes(pid)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=600.0, help='s of sim time')
    ap.add_argument('--period', type=float, default=0.002)
    ap.add_argument('--switch-every', type=float, default=3.0, help='s of wall time between switches')
    ap.add_argument('--warmup', type=float, default=60.0, help='s of wall time before the warm RSS reading')
    args = ap.parse_args(argv)
    import rclpy

    from delta_node_common.middleware import use_middleware_defaults
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    with tempfile.TemporaryDirectory() as tmp:
        stats = pathlib.Path(tmp) / 'rt.json'
        domain = 100
        proc = subprocess.Popen([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--realtime', '--period',
                                 str(args.period), '--duration', str(args.duration), '--realtime-stats', str(stats),
                                 '--domain-id', str(domain), '--timeout', str(args.duration * 3 + 60)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        context = rclpy.Context()
        use_middleware_defaults()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node('delta_soak', context=context)
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        cli = node.create_client(SetParameters, '/delta_controller/set_parameters')
        cli.wait_for_service(timeout_sec=60)
        kids = children(proc.pid)
        start = {n: rss_mb(p) for n, p in kids.items()}
        t_start = time.monotonic()
        warm = None
        timeline = []            # (wall s, {process: MB}) once a minute
        switches, failed, k = 0, 0, 0
        while proc.poll() is None:
            kind = law_names()[k % len(law_names())]
            k += 1
            req = SetParameters.Request(parameters=[Parameter(name='controller_type', value=ParameterValue(
                type=ParameterType.PARAMETER_STRING, string_value=kind))])
            fut = cli.call_async(req)
            executor.spin_until_future_complete(fut, timeout_sec=5.0)
            if fut.done() and fut.result().results[0].successful:
                switches += 1
            else:
                failed += 1
            end = {n: rss_mb(p) for n, p in kids.items()}
            elapsed = time.monotonic() - t_start
            if warm is None and elapsed >= args.warmup:
                warm = end
            if not timeline or elapsed - timeline[-1][0] >= 60.0:
                timeline.append((elapsed, end))
            t_next = time.monotonic() + args.switch_every
            while time.monotonic() < t_next and proc.poll() is None:
                executor.spin_once(timeout_sec=0.1)
        out, err = proc.communicate()
        executor.remove_node(node)
        node.destroy_node()
        rclpy.shutdown(context=context)
        s = json.loads(stats.read_text()) if stats.exists() else {}
    print(f'soak: bringup exit {proc.returncode}; {switches} switches ({failed} failed)')
    warm = warm or start
    print(f'| process | RSS start (MB) | RSS after {args.warmup:.0f} s (MB) | RSS end (MB) | growth from start (MB) '
          f'| growth after warm-up (MB) |\n|---|---|---|---|---|---|')
    for n in start:
        print(f'| {n} | {start[n]:.1f} | {warm[n]:.1f} | {end[n]:.1f} | {end[n] - start[n]:+.1f} | {end[n] - warm[n]:+.1f} |')
    print('RSS timeline (MB):', '; '.join(f'{t:.0f} s: ' + ', '.join(f'{n} {v:.1f}' for n, v in r.items())
                                         for t, r in timeline))
    if s:
        print(f'ticks {s["ticks"]}, unanswered {s["deadline_misses"]} ({100 * missed_share(s):.1f} %), '
              f'latency p50 {s["latency_p50_s"] * 1e3:.2f} ms, p99 {s["latency_p99_s"] * 1e3:.2f} ms')
        print('p99 latency per 10 s of sim time (ms):', {k: round(v * 1e3, 2) for k, v in s['p99_by_10s_of_sim_time'].items()})
    print('\n'.join(err.splitlines()[-3:]))
    return 0


if __name__ == '__main__':
    sys.exit(main())
