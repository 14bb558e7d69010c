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
    ap.add_argument('--child', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child)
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
