"""Does a recorded lockstep run hold every message of the run? Judged from the bag alone.

In lockstep the plant publishes state k, the controller answers it with one command and one
controller state, and the plant steps to k + 1; ``/clock`` goes out every ``clock_every``
periods. So a complete recording of a run that reached state K holds joint states stamped at
every period 0..K, a controller state at every period it answered (0..K-1 at least), as many
commands as controller states, a clock message at every ``clock_every``-th period up to K, and
the robot description once. No publisher's own count is needed (bringup compares with those).
"""
from __future__ import annotations

import numpy as np

from delta_description.names import CLOCK, CONTROLLER_STATE, EFFORT_COMMANDS, JOINT_STATES, ROBOT_DESCRIPTION


def _grid(stamps_s: np.ndarray, period: float) -> np.ndarray:
    return np.unique(np.round(np.asarray(stamps_s, float) / period).astype(np.int64))


def _gaps(have: np.ndarray, want: np.ndarray) -> str:
    missing = np.setdiff1d(want, have)
    head = ', '.join(str(int(k)) for k in missing[:5])
    return f'{missing.size} missing (periods {head}{", ..." if missing.size > 5 else ""})'


def lockstep_run_gaps(data: dict, period: float = 1e-3, clock_every: int = 10) -> list[str]:
    """What the bag's ``data`` (delta_ident.bags.read_bag) lacks of a lockstep run; [] if nothing."""
    problems = []
    for topic in (JOINT_STATES, EFFORT_COMMANDS, CONTROLLER_STATE, CLOCK, ROBOT_DESCRIPTION):
        if topic not in data or not len(data[topic].messages):
            problems.append(f'{topic}: no messages')
    if problems:
        return problems
    states = _grid(data[JOINT_STATES].stamp, period)
    last = int(states.max())
    if states.size != last + 1:
        problems.append(f'{JOINT_STATES}: {_gaps(states, np.arange(last + 1))}')
    answered = _grid(data[CONTROLLER_STATE].stamp, period)
    if answered.size < last or np.setdiff1d(np.arange(last), answered).size:
        problems.append(f'{CONTROLLER_STATE}: {_gaps(answered, np.arange(last))}')
    n_cmd, n_st = len(data[EFFORT_COMMANDS].messages), len(data[CONTROLLER_STATE].messages)
    if n_cmd != n_st:
        problems.append(f'{EFFORT_COMMANDS}: {n_cmd} commands for {n_st} controller states')
    clock = _grid([m.clock.sec + 1e-9 * m.clock.nanosec for m in data[CLOCK].messages], period)
    want = np.arange(0, last + 1, clock_every)
    if np.setdiff1d(want, clock).size:
        problems.append(f'{CLOCK}: {_gaps(clock, want)}')
    if len(data[ROBOT_DESCRIPTION].messages) != 1:
        problems.append(f'{ROBOT_DESCRIPTION}: {len(data[ROBOT_DESCRIPTION].messages)} messages, expected 1')
    return problems
