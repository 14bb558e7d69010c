#!/usr/bin/env python3
"""How long a node started beside a running process takes to be seen on the ROS graph.

An observer (an rclpy node in this process, as bringup's supervisor is) waits on a private
domain; a node of the stack is started as a process (``autostart:=false``: nothing runs but
discovery) and the time from its start to its name in the observer's graph is printed. With
``--profile FILE`` the runs alternate between the stack's Fast DDS profile and FILE (both
processes use the profile of the run), one pair at a time. With ``--bringup`` each run is a
whole ``scripts/bringup.py --duration 1.5 --trajectory 3`` (lockstep; it waits for three nodes)
and the time is its wall-clock time from start to exit.

    benchmarks/discovery.py --runs 8
    benchmarks/discovery.py --runs 8 --profile /tmp/old_profile.xml
    benchmarks/discovery.py --runs 5 --bringup --profile /tmp/old_profile.xml
    benchmarks/discovery.py --runs 5 --startup

With ``--startup`` each run is a pair, alternated: the floor (two stock rclpy processes started
together, each waiting until it sees the other, with the middleware's defaults: no profile of
the stack, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) and the same short bringup, timed from its
launch to the run's first ground truth (its publication time, in --metrics-json) and to its exit.

What a run waits for: Fast DDS announces a new participant a few times at start
(``initialAnnouncements``) and then every ``leaseAnnouncement``; a node whose start-up
announcements were not answered is seen at the next periodic one.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import pathlib
import time

from delta_bringup.graph import wait_for_nodes
from delta_description.names import CONTROLLER_NODE, PLANT_NODE, TRAJECTORY_NODE
from delta_bringup.processes import reserve_domain_id, ros_environment
from delta_node_common.middleware import PROFILE_ENV, RANGE_ENV, fastdds_profile, middleware_defaults

BRINGUP = [sys.executable, str(pathlib.Path(__file__).resolve().parents[1] / 'scripts' / 'bringup.py'),
           '--duration', '1.5', '--trajectory', '3']
BRINGUP_PERIOD_S = 1e-3         # bringup's default control period
NODES = {'delta_control.trajectory_node': TRAJECTORY_NODE, 'delta_sim.plant_node': PLANT_NODE,
         'delta_control.controller_node': CONTROLLER_NODE}


def profile_env(profile: str | None) -> dict[str, str]:
    env = dict(os.environ)
    if profile is not None:
        env.update({PROFILE_ENV: profile, RANGE_ENV: 'SYSTEM_DEFAULT'})
    return env


def bringup_time(profile: str | None) -> float:
    """Seconds a short lockstep bringup takes from start to exit under ``profile``."""
    start = time.monotonic()
    res = subprocess.run(BRINGUP, env=profile_env(profile), capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        raise RuntimeError(f'bringup exited with {res.returncode}: {res.stderr.strip()[-2000:]}')
    return time.monotonic() - start


# a stock rclpy node that waits until it sees its peer (argv: own name, peer's name, launch time),
# says when, and stays in the graph (spinning) until its stdin closes, so that the peer sees it too
PEER = (
    'import sys, threading, time, rclpy\n'
    'rclpy.init(); node = rclpy.create_node(sys.argv[1])\n'
    'ex = rclpy.executors.SingleThreadedExecutor(); ex.add_node(node)\n'
    'deadline = time.monotonic() + 120\n'
    'while sys.argv[2] not in node.get_node_names() and time.monotonic() < deadline:\n'
    '    ex.spin_once(timeout_sec=0.01)\n'
    'print(time.time() - float(sys.argv[3]), sys.argv[2] in node.get_node_names(), flush=True)\n'
    'done = threading.Event(); threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()\n'
    'while not done.is_set():\n'
    '    ex.spin_once(timeout_sec=0.01)\n'
    'node.destroy_node(); rclpy.shutdown()\n')


def floor_discovery() -> float:
    """Seconds from launching two stock rclpy processes together (the middleware's defaults, this
    host only) until both have seen each other: the floor of a start-up."""
    env = {k: v for k, v in os.environ.items() if k not in (PROFILE_ENV, 'ROS_DOMAIN_ID')}
    env[RANGE_ENV] = 'LOCALHOST'
    with reserve_domain_id() as domain:
        env['ROS_DOMAIN_ID'] = str(domain)
        start = time.time()
        procs = [subprocess.Popen([sys.executable, '-c', PEER, me, peer, repr(start)], env=env, text=True,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
                 for me, peer in (('delta_floor_a', 'delta_floor_b'), ('delta_floor_b', 'delta_floor_a'))]
        try:
            lines = [proc.stdout.readline().split() for proc in procs]      # each says when it saw the other
        finally:
            for proc in procs:
                proc.stdin.close()
            for proc in procs:
                proc.wait(timeout=300)
            errors = [proc.stderr.read() for proc in procs]
        if any(len(f) < 2 or f[-1] != 'True' for f in lines):
            raise RuntimeError(f'the floor\'s peers did not see each other: {lines} {errors[0].strip()[-500:]}')
    return max(float(f[-2]) for f in lines)


def startup_times(profile: str | None = None) -> dict[str, float]:
    """A short lockstep bringup: seconds from its launch to the run's first ground truth and to
    its exit, and the run's own wall time (its samples at its steps per second)."""
    import json
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / 'metrics.json'
        start = time.time()
        res = subprocess.run(BRINGUP + ['--metrics-json', str(out)], env=profile_env(profile), capture_output=True,
                             text=True, timeout=600)
        exit_s = time.time() - start
        if res.returncode != 0:
            raise RuntimeError(f'bringup exited with {res.returncode}: {res.stderr.strip()[-2000:]}')
        m = json.loads(out.read_text())
    return {'first_state_s': m['first_truth_published_unix_s'] - start, 'exit_s': exit_s,
            'run_s': m['duration'] / BRINGUP_PERIOD_S / m['steps_per_second']}


def startup(runs: int, log=lambda *a, **k: None) -> dict[str, list[float]]:
    """``runs`` alternated pairs of the floor and the short bringup (startup_times)."""
    times: dict[str, list[float]] = {'floor_s': [], 'first_state_s': [], 'exit_s': [], 'run_s': []}
    for k in range(runs):
        order = ('floor', 'bringup') if k % 2 == 0 else ('bringup', 'floor')
        for what in order:
            if what == 'floor':
                times['floor_s'].append(floor_discovery())
            else:
                for key, v in startup_times().items():
                    times[key].append(v)
        log(f'startup run {k + 1}: floor {times["floor_s"][-1]:.2f} s, bringup first state '
            f'{times["first_state_s"][-1]:.2f} s, exit {times["exit_s"][-1]:.2f} s (its run {times["run_s"][-1]:.2f} s)')
    return times


def seen_after(module: str, profile: str | None) -> float:
    """Seconds from starting ``module`` to its node in the graph, under ``profile`` (None: the stack's)."""
    env = profile_env(profile)
    # the observer runs in a child of its own, so that each run gets the profile from a fresh process
    res = subprocess.run([sys.executable, __file__, '--child', module], env={**env, **middleware_defaults(env)},
                         capture_output=True, text=True, timeout=300)
    if res.returncode != 0:
        raise RuntimeError(f'{module}: {res.stderr.strip()[-2000:]}')
    return float(res.stdout.split()[-1])


def child(module: str) -> None:
    import rclpy
    with reserve_domain_id() as domain:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node('delta_discovery_observer', context=context)
        start = time.monotonic()
        proc = subprocess.Popen([sys.executable, '-m', module, '--ros-args', '-p', 'autostart:=false'],
                                env=ros_environment(domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True, start_new_session=True)
        try:
            wait_for_nodes(node, [NODES[module]], timeout=120,
                           abort=lambda: f'{module} exited: {proc.stderr.read()[-2000:]}' if proc.poll() is not None
                           else None)
            print(f'{time.monotonic() - start:.3f}')
        finally:
            proc.terminate()
            proc.wait(timeout=60)
            node.destroy_node()
            rclpy.shutdown(context=context)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=8, help='runs per profile')
    ap.add_argument('--node', default='delta_control.trajectory_node', choices=sorted(NODES))
    ap.add_argument('--profile', help='a second Fast DDS profile, alternated with the stack\'s')
    ap.add_argument('--bringup', action='store_true', help='time a whole short bringup instead of one node')
    ap.add_argument('--startup', action='store_true', help='the short bringup beside the floor (two stock rclpy '
                    'processes discovering each other), alternated')
    ap.add_argument('--child', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child)
        return 0
    if args.startup:
        times = startup(args.runs, log=lambda line: print(line, file=sys.stderr, flush=True))
        print(f'{" ".join(["scripts/bringup.py", *BRINGUP[2:]])}, {args.runs} alternated runs beside the floor')
        for key, values in times.items():
            print(f'  {key}: median {statistics.median(values):.2f} s, {min(values):.2f}-{max(values):.2f} s')
        return 0
    profiles = {'stack': None} | ({args.profile: args.profile} if args.profile else {})
    times: dict[str, list[float]] = {name: [] for name in profiles}
    for _ in range(args.runs):
        for name, path in profiles.items():
            times[name].append(bringup_time(path) if args.bringup else seen_after(args.node, path))
    what = (' '.join(['scripts/bringup.py', *BRINGUP[2:]]) + ': seconds from start to exit' if args.bringup
            else f'{args.node}: seconds from its start to its name in the graph')
    print(f'{what}, {args.runs} runs per profile (the stack\'s: {fastdds_profile()})')
    for name, values in times.items():
        print(f'  {name}: median {statistics.median(values):.2f} s, {min(values):.2f}-{max(values):.2f} s; '
              + ', '.join(f'{v:.2f}' for v in values))
    return 0


if __name__ == '__main__':
    sys.exit(main())
