"""Where a realtime period's time goes: time stamps of the loop's events, for a developer.

With ``DELTA_TRACE_DIR`` set, the plant and the controller node record (event, grid index k,
CLOCK_MONOTONIC ns) at each step of the state -> command path into a preallocated array and
write it as ``<dir>/<node>.npy`` when the process exits; ``scripts/period_trace.py`` runs a
realtime bringup so and prints each hop's percentiles. CLOCK_MONOTONIC is one clock for every
process on the host, so stamps of two processes subtract. Unset (the default), nodes hold
``None`` and pay one ``if`` per event.
"""
from __future__ import annotations

import atexit
import os
import pathlib
import time

import numpy as np

TRACE_DIR_ENV = 'DELTA_TRACE_DIR'

# the events, in the order they happen within a period
TICK = 0             # plant: its realtime timer callback starts
STATE_SENT = 1       # plant: the state of period k is published
STATE_TAKEN = 2      # controller: state k taken (its callback starts)
COMMAND_SENT = 3     # controller: the command answering k is published
COMMAND_TAKEN = 4    # plant: a command taken (k: the newest state published then)
EVENTS = {TICK: 'tick', STATE_SENT: 'state sent', STATE_TAKEN: 'state taken', COMMAND_SENT: 'command sent',
          COMMAND_TAKEN: 'command taken'}


class PeriodTrace:
    """Up to ``capacity`` events (later ones are not kept), saved to ``path`` (.npy, rows
    event, k, t_ns) by :meth:`PeriodTrace.save` or at exit."""

    def __init__(self, path, capacity: int = 2_000_000):
        self.path = pathlib.Path(path)
        self.rows = np.zeros((capacity, 3), dtype=np.int64)
        self.n = 0
        self._clock = time.monotonic_ns

    @classmethod
    def from_env(cls, node_name: str) -> 'PeriodTrace | None':
        folder = os.environ.get(TRACE_DIR_ENV)
        if not folder:
            return None
        trace = cls(pathlib.Path(folder) / f'{node_name}.npy')
        atexit.register(trace.save)
        return trace

    def mark(self, event: int, k: int) -> None:
        n = self.n
        if n < self.rows.shape[0]:
            row = self.rows[n]
            row[0], row[1], row[2] = event, k, self._clock()
            self.n = n + 1

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        np.save(self.path, self.rows[:self.n])


__all__ = ['PeriodTrace', 'EVENTS', 'TRACE_DIR_ENV', 'TICK', 'STATE_SENT', 'STATE_TAKEN', 'COMMAND_SENT',
           'COMMAND_TAKEN', 'period_segments', 'trace_misses']


SEGMENTS = ('tick -> state sent', 'state sent -> taken', 'controller: taken -> command sent',
            'command sent -> taken', 'state sent -> command taken', 'tick interval')


def period_segments(plant: np.ndarray, controller: np.ndarray) -> dict[str, np.ndarray]:
    """Each period's segments (s) from the two nodes' traces (rows event, k, t_ns): the plant's work
    before the state goes out, the hop to the controller, the controller's work, the hop back
    (a command sent is taken by the plant's first command event after it: one topic, in order),
    the whole answer, and the interval between plant ticks. Periods missing an event are left out."""
    def first_by_k(rows, event, last=False):
        sel = rows[rows[:, 0] == event]
        if last:
            sel = sel[::-1]
        ks, idx = np.unique(sel[:, 1], return_index=True)       # the first (last) event of each k
        return dict(zip(ks.tolist(), sel[idx, 2].tolist()))
    # the tick that stepped from k - 1 to k is the last one at k - 1 (before the first command the
    # plant's ticks repeat the start state without stepping)
    tick, sent = first_by_k(plant, TICK, last=True), first_by_k(plant, STATE_SENT)
    taken, answered = first_by_k(controller, STATE_TAKEN), first_by_k(controller, COMMAND_SENT)
    commands = np.sort(plant[plant[:, 0] == COMMAND_TAKEN, 2])
    rows = []
    for k, t_sent in sent.items():
        if k in taken and k in answered:
            i = np.searchsorted(commands, answered[k])
            if i < commands.size:
                t_tick = tick.get(k - 1)    # the tick that stepped to state k
                rows.append((t_sent - t_tick if t_tick is not None else np.nan, taken[k] - t_sent,
                             answered[k] - taken[k], commands[i] - answered[k], commands[i] - t_sent))
    table = np.array(rows, dtype=float).reshape(-1, 5) * 1e-9
    out = {name: table[:, j] for j, name in enumerate(SEGMENTS[:5])}
    out['tick interval'] = np.diff(np.sort(plant[plant[:, 0] == TICK, 2])) * 1e-9
    return out


def trace_misses(plant: np.ndarray, controller: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each period judged from the two traces alone, as delta_sim.latency.AnswerMatcher judges it
    (a second method beside the plant's count): (grid indices k, missed). State k's deadline is the
    plant's first tick after it went out; it is missed when no command answered it (the controller
    sent none for k) or the first command the plant took after the controller sent it came after
    that deadline. Periods after the last answered one are not judged."""
    sent = plant[plant[:, 0] == STATE_SENT]
    ks, idx = np.unique(sent[:, 1], return_index=True)
    t_sent = sent[idx, 2]
    ticks = np.sort(plant[plant[:, 0] == TICK, 2])
    commands = np.sort(plant[plant[:, 0] == COMMAND_TAKEN, 2])
    answered = controller[controller[:, 0] == COMMAND_SENT]
    a_ks, a_idx = np.unique(answered[:, 1], return_index=True)
    t_answer = dict(zip(a_ks.tolist(), answered[a_idx, 2].tolist()))
    i_tick = np.searchsorted(ticks, t_sent, side='right')
    deadline = np.where(i_tick < ticks.size, ticks[np.minimum(i_tick, ticks.size - 1)], np.iinfo(np.int64).max)
    missed = np.ones(ks.size, dtype=bool)
    for j, k in enumerate(ks.tolist()):
        if k in t_answer:
            i = np.searchsorted(commands, t_answer[k])
            missed[j] = i >= commands.size or commands[i] > deadline[j]
    judged = np.flatnonzero(~missed)
    last = judged[-1] + 1 if judged.size else 0
    return ks[:last], missed[:last]
