"""Start-up: a 1.5 s lockstep bringup from launch to its first state and to exit, beside the floor.

The floor (benchmarks/discovery.py): two stock rclpy processes launched together, each waiting
until it sees the other, with the middleware's defaults (no profile of the stack, this host
only): what any two ROS processes pay to find each other, interpreter start included. The stack:
``scripts/bringup.py --duration 1.5 --trajectory 3`` (lockstep) from its launch to the plant's
first ground truth and to its exit. $BENCH_STARTUP_RUNS alternated pairs (default 5). Goal: the
bringup's exit within 1.5x of (the floor + the run's own time, its 1,500 samples at its steps per
second), medians.
"""
import os
import pathlib
import statistics
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from discovery import startup  # noqa: E402

GOAL = 1.5


def _spread(values, digits=2) -> str:
    return f'{statistics.median(values):.{digits}f} ({min(values):.{digits}f}-{max(values):.{digits}f})'


def table(times: dict[str, list[float]]) -> list[dict]:
    runs = len(times['floor_s'])
    floor, run_s = statistics.median(times['floor_s']), statistics.median(times['run_s'])
    exit_s = statistics.median(times['exit_s'])
    limit = floor + run_s
    ratios = [e / (f + r) for e, f, r in zip(times['exit_s'], times['floor_s'], times['run_s'])]
    return [
        dict(name=f'floor: two stock rclpy processes see each other ({runs} runs)', value=floor, unit='s',
             target=f'spread {_spread(times["floor_s"])} s', ok=None),
        dict(name=f'bringup 1.5 s lockstep: launch to the first state ({runs} runs)',
             value=statistics.median(times['first_state_s']), unit='s',
             target=f'spread {_spread(times["first_state_s"])} s; '
                    f'{statistics.median(times["first_state_s"]) / floor:.2f}x the floor', ok=None),
        dict(name=f'bringup 1.5 s lockstep: launch to exit / (floor + its run, {run_s:.2f} s) ({runs} runs)',
             value=exit_s / limit, unit='x',
             target=f'<= {GOAL}x; exit {_spread(times["exit_s"])} s; per pair {_spread(ratios)}x',
             ok=exit_s / limit <= GOAL),
    ]


def run():
    return table(startup(int(os.environ.get('BENCH_STARTUP_RUNS', '5')),
                         log=lambda line: print(line, file=sys.stderr, flush=True)))
