"""Stalls of the host itself, as cyclictest measures them: how late a thread that asks to wake
every period wakes, on each CPU (no ROS import).

One probe process per CPU, pinned to it, under ``SCHED_FIFO`` above the stack's loops (priority
90, where permitted) with its memory locked and its garbage collector off, sleeps to the next
period again and again and records each wake-up's lateness. Nothing in the guest at a lower
priority can keep such a thread from running for long, so a wake-up much later than its period
(``stall_s``, default 10 ms) is the CPU itself taken away: a hypervisor that caps the virtual
machine's CPU time and deschedules a virtual CPU until its next accounting period, a host busy
with someone else's work. What such a stall does to the loop it lands on is shown in
docs/performance.md ("When the host takes a CPU away").

``HostStallProbes`` runs the probes beside something else (a test, a benchmark) and returns
every stall with its CLOCK_MONOTONIC start, the clock the stack's period traces use;
``scripts/host_stalls.py`` is the command line, with a latency histogram.
"""
from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import os
import signal
import subprocess
import sys
import time

from .realtime import lock_memory

DEFAULT_PRIORITY = 90           # above the stack's loops (50): the probe sees the CPU, not them
# wake-up lateness histogram: upper edges in microseconds (the last bin is everything above)
HISTOGRAM_EDGES_US = (10, 20, 50, 100, 200, 500, 1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000)


@dataclasses.dataclass(frozen=True)
class Stall:
    cpu: int
    start_ns: int               # CLOCK_MONOTONIC of the wake-up that came late
    duration_ns: int            # how late it came


@dataclasses.dataclass
class ProbeResult:
    cpu: int
    policy: str                 # what the probe ran under ('SCHED_FIFO 90', or SCHED_OTHER and why)
    wakeups: int
    histogram: list[int]        # counts per bin of HISTOGRAM_EDGES_US, one more for above the last edge
    max_late_ns: int
    stalls: list[Stall]

    @property
    def stalled_ns(self) -> int:
        return sum(s.duration_ns for s in self.stalls)


def _bin(late_us: float) -> int:
    for i, edge in enumerate(HISTOGRAM_EDGES_US):
        if late_us <= edge:
            return i
    return len(HISTOGRAM_EDGES_US)


def run_probe(cpu: int, period_s: float, duration_s: float | None, stall_s: float, priority: int,
              ready=None) -> ProbeResult:
    """Probe ``cpu`` from this process until ``duration_s`` has passed (None: until SIGTERM or
    SIGINT). ``ready`` is called once the probe is placed and about to start."""
    os.sched_setaffinity(0, {cpu})
    policy = 'SCHED_OTHER (priority 0 asked)'
    if priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            policy = f'SCHED_FIFO {priority}'
        except PermissionError:
            policy = f'SCHED_OTHER (SCHED_FIFO {priority} not permitted)'
    lock_memory()
    gc.disable()
    stopping = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stopping.append(True))
    period_ns, stall_ns = int(period_s * 1e9), int(stall_s * 1e9)
    histogram = [0] * (len(HISTOGRAM_EDGES_US) + 1)
    stalls, wakeups, max_late = [], 0, 0
    if ready is not None:
        ready()
    clock = time.monotonic_ns
    start = clock()
    end = None if duration_s is None else start + int(duration_s * 1e9)
    due = start + period_ns
    while not stopping and (end is None or due < end):
        now = clock()
        if due > now:
            time.sleep((due - now) * 1e-9)
            now = clock()
        late = now - due
        wakeups += 1
        histogram[_bin(late / 1e3)] += 1
        max_late = max(max_late, late)
        if late >= stall_ns:
            stalls.append(Stall(cpu, due, late))
        # the next period from now: a stall is counted once, not as a burst of late periods after it
        due = due + period_ns if late < period_ns else now + period_ns
    return ProbeResult(cpu, policy, wakeups, histogram, max_late, stalls)


PROC_STAT = '/proc/stat'


def cpu_times(path: str = PROC_STAT) -> dict[str, int] | None:
    """The machine's CPU time so far by kind (the ``cpu`` line of /proc/stat, in clock ticks), or
    None where it cannot be read."""
    names = ('user', 'nice', 'system', 'idle', 'iowait', 'irq', 'softirq', 'steal')
    try:
        with open(path) as fh:
            fields = fh.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != 'cpu':
        return None
    return dict(zip(names, map(int, fields[1:1 + len(names)])))


def steal_share(before: dict | None, after: dict | None) -> float:
    """The share of the machine's CPU time between two :func:`cpu_times` readings that the
    hypervisor gave to someone else (steal), 0-1; NaN where unknown. What a virtual machine loses
    without any process of its own showing it: the hour's noise, measured."""
    if not before or not after:
        return float('nan')
    total = sum(after.values()) - sum(before.values())
    return (after['steal'] - before['steal']) / total if total > 0 else float('nan')


class HostStallProbes:
    """One probe process per CPU while a ``with`` block runs; ``.results`` after it (or after
    :meth:`stop`). The probes are ready when ``__enter__`` returns (each says so on its stdout)."""

    def __init__(self, cpus=None, period_s: float = 1e-3, stall_s: float = 0.01, priority: int = DEFAULT_PRIORITY):
        self.cpus = sorted(os.sched_getaffinity(0)) if cpus is None else list(cpus)
        self.args = ['--period', str(period_s), '--stall', str(stall_s), '--priority', str(priority)]
        self.procs: list[subprocess.Popen] = []
        self.results: list[ProbeResult] = []
        self.stopped = False

    def __enter__(self) -> 'HostStallProbes':
        for cpu in self.cpus:
            self.procs.append(subprocess.Popen([sys.executable, '-m', __name__, '--cpu', str(cpu), *self.args],
                                               stdout=subprocess.PIPE, text=True))
        for proc in self.procs:
            line = proc.stdout.readline()
            if line.strip() != 'ready':
                self.stop()
                raise RuntimeError(f'a host stall probe did not start (exit {proc.poll()}): {line.strip()!r}')
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self) -> list[ProbeResult]:
        """Stop the probes (once) and return what each found; a probe that failed has no result."""
        if self.stopped:
            return self.results
        self.stopped = True
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in self.procs:
            out, _ = proc.communicate(timeout=60)
            if proc.returncode == 0 and out.strip():
                self.results.append(result_from_json(out.strip().splitlines()[-1]))
        return self.results

    @property
    def stalls(self) -> list[Stall]:
        return sorted((s for r in self.stop() for s in r.stalls), key=lambda s: s.start_ns)


def result_to_json(result: ProbeResult) -> str:
    return json.dumps(dataclasses.asdict(result))


def result_from_json(text: str) -> ProbeResult:
    data = json.loads(text)
    data['stalls'] = [Stall(**s) for s in data['stalls']]
    return ProbeResult(**data)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description='One host stall probe (delta_node_common.host_stalls); '
                                             'prints "ready", then its result as one JSON line when it ends.')
    ap.add_argument('--cpu', type=int, required=True)
    ap.add_argument('--period', type=float, default=1e-3, help='s between wake-ups')
    ap.add_argument('--stall', type=float, default=0.01, help='a wake-up at least this late (s) is a stall')
    ap.add_argument('--priority', type=int, default=DEFAULT_PRIORITY, help='SCHED_FIFO priority (0: SCHED_OTHER)')
    ap.add_argument('--duration', type=float, default=None, help='s (default: until SIGTERM or SIGINT)')
    args = ap.parse_args(argv)
    result = run_probe(args.cpu, args.period, args.duration, args.stall, args.priority,
                       ready=lambda: print('ready', flush=True))
    print(result_to_json(result), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
