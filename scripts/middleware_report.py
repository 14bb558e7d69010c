#!/usr/bin/env python3
"""The stack's Fast DDS profile against Fast DDS's defaults, in a lockstep bringup run.

    scripts/middleware_report.py [--duration 5]

For each profile: the wake-ups per second of the plant's middleware event thread
(voluntary context switches of its `dds.ev.*` thread, read from /proc during the
run), the lockstep rate, and the CPU time of all processes per control step
(user + system of bringup and its children). The figures quoted in
src/delta_node_common/config/fastdds_network.xml (and fastdds_loopback.xml) and the README come from here.
"""
import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
from delta_bringup.processes import child_processes
from delta_node_common.middleware import fastdds_profile

DEFAULTS = '<?xml version="1.0" encoding="UTF-8" ?>\n<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"/>\n'


def event_thread_switches(pid):
    total = 0
    try:
        tasks = list(pathlib.Path(f'/proc/{pid}/task').iterdir())
    except OSError:             # the run just ended
        return 0
    for task in tasks:
        try:
            if (task / 'comm').read_text().startswith('dds.ev'):
                for line in (task / 'status').read_text().splitlines():
                    if line.startswith('voluntary_ctxt_switches'):
                        total += int(line.split()[1])
        except OSError:
            pass
    return total


def one(profile: pathlib.Path, duration: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / 'm.json'
        env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=str(profile))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.Popen([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--duration', str(duration),
                                 '--metrics-json', str(out)], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rates = []
        while proc.poll() is None:
            plant = next((p for p, cmd in child_processes(proc.pid) if 'plant_node' in cmd), None)
            if plant is not None:
                s0, t0 = event_thread_switches(plant), time.monotonic()
                time.sleep(1.0)
                s1, t1 = event_thread_switches(plant), time.monotonic()
                if s1 >= s0 > 0:
                    rates.append((s1 - s0) / (t1 - t0))
            else:
                time.sleep(0.1)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f'bringup failed with {profile}')
        metrics = json.loads(out.read_text())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    steps = duration / 1e-3
    return {'event_thread_wakeups_per_s': max(rates) if rates else float('nan'),
            'steps_per_s': metrics['steps_per_second'], 'cpu_us_per_step': cpu / steps * 1e6}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=5.0)
    args = ap.parse_args(argv)
    with tempfile.NamedTemporaryFile('w', suffix='.xml', delete=False) as fh:
        fh.write(DEFAULTS)
        defaults = pathlib.Path(fh.name)
    try:
        rows = {'Fast DDS defaults': one(defaults, args.duration), 'stack profile': one(fastdds_profile(), args.duration)}
    finally:
        defaults.unlink()
    print('| profile | plant event-thread wake-ups per s | lockstep steps/s | CPU per step, all processes (us) |')
    print('|---|---|---|---|')
    for name, r in rows.items():
        print(f'| {name} | {r["event_thread_wakeups_per_s"]:.0f} | {r["steps_per_s"]:.0f} | {r["cpu_us_per_step"]:.0f} |')
    print('(CPU per step includes start-up of every process: compare the two rows, not absolute values)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
