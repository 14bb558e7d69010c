"""Crash consistency of recordings: the recorder killed at random instants, its disk filled at random
sizes, the whole bringup killed; every bag opens or is recovered, holds every message up to its
last flush, and none twice or damaged.

Each case is a lockstep ``bringup --record`` run (its recorder listens before the run starts, so
nothing is missed at the start). Its recorder is SIGKILLed at a random instant after its first
flush, or given a random file-size limit as soon as it exists (``prlimit``: the write then fails
with EFBIG as it fails with ENOSPC on a full disk), or bringup itself is SIGKILLed (its children
then get SIGTERM, their parent-death signal, so the recorder closes its bag). The bag must open
as it is when it has its metadata, and is rebuilt with :func:`delta_ident.bags.recover_bag` when
it has none. Then, per topic of the stack with a stamp, the stamps must rise by the topic's one
step from the first message to the last (the plant's states 1 ms apart, the chunks a chunk
apart, the clock 10 ms): a gap, a repeat or a damaged message breaks it. The tail lost to a kill
is bounded: the last joint state kept was received at most ``2 CHECKPOINT_S + 1 s`` before the
kill.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
import random
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np


NS = 1_000_000_000
STAMPED = ('/joint_states', '/delta/reference', '/delta/ground_truth', '/delta/controller_state', '/clock')
CHUNKED = ('/delta/reference', '/delta/ground_truth')
# the stamp steps of the other stamped topics at bringup's defaults (1 ms period, a clock every 10)
STEP_NS = {'/joint_states': 1_000_000, '/delta/controller_state': 1_000_000, '/clock': 10_000_000}
RESENT = ('/joint_states', '/clock')
TAIL_S = 3.0                    # 2 x the recorder's CHECKPOINT_S (1 s) + 1 s for a busy machine


@dataclasses.dataclass
class CrashCase:
    how: str                    # 'sigkill', 'disk full', 'bringup killed'
    at: float                   # s into the recording (kill) or bytes (file-size limit)
    recovered: bool             # False: the bag opened as it was
    messages: dict[str, int]
    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems


def check_bag(folder: pathlib.Path, killed_at_ns: int | None,
              recording_since_ns: int | None = None) -> tuple[bool, dict[str, int], list[str]]:
    """Open ``folder`` (or recover it); (recovered, messages per topic, problems found). After a kill
    at ``killed_at_ns`` of a recorder that took its first joint state at ``recording_since_ns``, the
    tail lost is bounded by TAIL_S (all of it, when the kill came sooner than that)."""
    from delta_description.names import JOINT_STATES
    from delta_ident.bags import BagError, read_bag, recover_bag
    # a bag with its metadata must open as it is (a message that does not deserialize is damage);
    # only a bag without (a killed recording) is rebuilt
    recovered, problems = not (folder / 'metadata.yaml').is_file(), []
    try:
        if recovered:
            damaged = recover_bag(folder, folder.parent / f'{folder.name}_recovered').damaged
            # a kill cuts a file short; it never leaves a record that is whole but does not parse
            problems += [f'a damaged record in {f} at byte {o}: {why}' for f, o, why in damaged]
        data = read_bag(folder.parent / f'{folder.name}_recovered' if recovered else folder)
    except BagError as exc:
        return recovered, {}, [f'cannot be {"recovered" if recovered else "read"}: {exc}']
    counts = {t: len(d.messages) for t, d in data.items()}
    for topic in STAMPED:
        d = data.get(topic)
        if d is None or len(d.messages) < 2:
            continue
        if topic == '/clock':
            stamps = np.array([m.clock.sec * NS + m.clock.nanosec for m in d.messages])
        else:
            stamps = np.array([m.header.stamp.sec * NS + m.header.stamp.nanosec for m in d.messages])
        steps = np.diff(stamps)
        if topic in CHUNKED:
            # a chunk's next one starts where its samples end (chunks may be shorter at a flush)
            expected = np.array([len(m.joint_position) // 3 * (m.period.sec * NS + m.period.nanosec)
                                 for m in d.messages[:-1]])
        else:
            expected = np.full(len(steps), STEP_NS[topic])
        ok = steps == expected
        if topic in RESENT:
            # the lockstep plant re-sends an unanswered state (and the clock) after resend_timeout:
            # the same stamp again, or for the clock the state's own stamp off its 10 ms grid
            raw = [bytes(m.__class__.__name__, 'ascii') + repr(m).encode() for m in d.messages]
            ok |= (steps == 0) & np.array([raw[i] == raw[i + 1] for i in range(len(steps))])
            if topic == '/clock':
                ok |= (steps >= 0) & (steps < expected)
        if np.any(expected <= 0) or not np.all(ok):
            bad = int(np.flatnonzero(~ok | (expected <= 0))[0])
            problems.append(f'{topic}: message {bad + 2} of {len(stamps)} is stamped {int(steps[bad])} ns after the '
                            f'one before, not {int(expected[bad])} ns: a gap, a repeat or a damaged message')
    if killed_at_ns is not None:
        d = data.get(JOINT_STATES)
        last = int(d.recv_ns[-1]) if d is not None and len(d.recv_ns) else None
        since = recording_since_ns if recording_since_ns is not None else killed_at_ns - TAIL_S * NS - 1
        if last is None:
            if killed_at_ns - since > TAIL_S * NS:
                problems.append(f'no joint state kept, {(killed_at_ns - since) / NS:.2f} s into the recording')
        elif killed_at_ns - last > TAIL_S * NS:
            problems.append(f'the last joint state kept was received {(killed_at_ns - last) / NS:.2f} s before the '
                            f'kill (at most {TAIL_S} s: the recorder flushes every second)')
    return recovered, counts, problems


def _pid_of_recorder(out: pathlib.Path) -> int | None:
    res = subprocess.run(['pgrep', '-f', f'output:={out}'], capture_output=True, text=True)
    pids = [int(p) for p in res.stdout.split()]
    return pids[0] if pids else None


def _checkpointed(out: pathlib.Path) -> bool:
    """The recorder's own progress: its first checkpoint is on disk (the run is under way)."""
    return sum(f.stat().st_size for f in out.glob('*.mcap')) >= 65536 if out.is_dir() else False


def recorder_case(tmp: pathlib.Path, i: int, how: str, at: float) -> CrashCase:
    """``bringup --record`` (its recorder listens before the run starts: nothing is missed at the
    start), then its recorder SIGKILLed ``at`` s after its first checkpoint, or given a file-size
    limit of ``at`` bytes as soon as it exists (``prlimit``)."""
    out = tmp / f'bag_{i}'
    stack = subprocess.Popen([sys.executable, '-m', 'delta_bringup.bringup', '--duration', '120', '--record',
                              str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    killed_at = since = None
    pid = None
    try:
        deadline = time.monotonic() + 180
        while pid is None and stack.poll() is None and time.monotonic() < deadline:
            pid = _pid_of_recorder(out)
            time.sleep(0.02)    # polling for the recorder's process to exist
        if pid is None:
            return CrashCase(how, at, False, {}, [f'bringup ended (exit {stack.returncode}) before its recorder ran'])
        if how == 'disk full':
            subprocess.run(['prlimit', f'--pid={pid}', f'--fsize={int(at)}'], check=True, capture_output=True)
        while stack.poll() is None and not _checkpointed(out) and time.monotonic() < deadline:
            time.sleep(0.02)    # polling for the recorder's own progress (its first flush)
        since = time.time_ns()
        if how == 'sigkill':
            time.sleep(at)      # the random instant of the kill is the experiment, not a wait
            killed_at = time.time_ns()
            os.kill(pid, signal.SIGKILL)
        else:
            deadline = time.monotonic() + 60
            while _pid_of_recorder(out) is not None and time.monotonic() < deadline:
                time.sleep(0.05)    # the recorder ends itself at the limit (WRITE_FAILED)
    finally:
        if stack.poll() is None:
            stack.send_signal(signal.SIGINT)
        try:
            stack.wait(timeout=120)
        except subprocess.TimeoutExpired:
            stack.kill()
            stack.wait()
        subprocess.run(['pkill', '-9', '-f', f'output:={out}'], capture_output=True)
    if not out.exists():
        return CrashCase(how, at, False, {}, ['no bag folder'])
    recovered, counts, problems = check_bag(out, killed_at, since)
    return CrashCase(how, at, recovered, counts, problems)


def recorder_cases(kills: int, disk_fulls: int, seed: int, log=print) -> list[CrashCase]:
    """``kills`` recorders of ``bringup --record`` runs SIGKILLed, ``disk_fulls`` given a random
    file-size limit."""
    rng = random.Random(seed)
    plan = [('sigkill', rng.uniform(0.1, 6.0)) for _ in range(kills)] + \
           [('disk full', float(rng.randint(200_000, 5_000_000))) for _ in range(disk_fulls)]
    cases = []
    with tempfile.TemporaryDirectory() as tmpdir:
        for i, (how, at) in enumerate(plan):
            case = recorder_case(pathlib.Path(tmpdir), i, how, at)
            cases.append(case)
            log(f'[crash] {how} at {at:.4g}: {"recovered" if case.recovered else "opened"}, '
                f'{sum(case.messages.values())} messages, {"ok" if case.ok else case.problems}',
                file=sys.stderr, flush=True)
    return cases


def bringup_cases(n: int, seed: int, log=print) -> list[CrashCase]:
    """bringup --record killed with SIGKILL at a random instant of its run, ``n`` times."""
    rng = random.Random(seed + 1)
    cases = []
    with tempfile.TemporaryDirectory() as tmpdir:
        for i in range(n):
            out = pathlib.Path(tmpdir) / f'bag_{i}'
            proc = subprocess.Popen([sys.executable, '-m', 'delta_bringup.bringup', '--duration', '60',
                                     '--record', str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 120
            # the recorder's own progress: its first checkpoint on disk (the run has started)
            while time.monotonic() < deadline and proc.poll() is None and \
                    sum(f.stat().st_size for f in out.glob('*.mcap')) < 65536:
                time.sleep(0.05)
            at = rng.uniform(0.0, 2.0)
            time.sleep(at)              # the random instant of the kill is the experiment, not a wait
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=60)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and subprocess.run(
                    ['pgrep', '-f', f'output:={out}'], capture_output=True).returncode == 0:
                time.sleep(0.1)         # the recorder drains and closes after its parent-death SIGTERM
            recovered, counts, problems = check_bag(out, None) if out.exists() else (False, {}, ['no bag folder'])
            if recovered:               # the recorder's parent-death SIGTERM must close the bag
                problems.append('the bag was not closed (no metadata.yaml) after bringup was killed')
            subprocess.run(['pkill', '-9', '-f', f'output:={out}'], capture_output=True)
            cases.append(CrashCase('bringup killed', at, recovered, counts, problems))
            log(f'[crash] bringup killed {at:.2f} s after the first checkpoint: '
                f'{"recovered" if recovered else "opened"}, {sum(counts.values())} messages, '
                f'{"ok" if not problems else problems}', file=sys.stderr, flush=True)
    return cases


def report(cases: list[CrashCase], command: str, stamp: str) -> str:
    lines = ['# Crash consistency of recordings', '', f'Generated by `{command}` ({stamp}). delta_experiments.crash: '
             'lockstep bringup --record runs whose recorder is SIGKILLed at a random instant after its first flush '
             'or given a random file-size limit (a full disk: writes fail with EFBIG), and bringup --record '
             'itself SIGKILLed. Each bag is opened, or recovered with scripts/recover_bag.py\'s function when it '
             'has no metadata; then every message must deserialize and each stamped topic\'s stamps must rise by '
             'one step from first to last (no gap, no repeat, nothing damaged), and after a kill the last joint '
             f'state kept must be within {TAIL_S:.0f} s of the kill.', '',
             '| case | runs | opened as is | recovered | messages kept (median) | failed |', '|---|---|---|---|---|---|']
    for how in ('sigkill', 'disk full', 'bringup killed'):
        mine = [c for c in cases if c.how == how]
        if mine:
            kept = [sum(c.messages.values()) for c in mine]
            lines.append(f'| {how} | {len(mine)} | {sum(not c.recovered for c in mine)} | '
                         f'{sum(c.recovered for c in mine)} | {int(np.median(kept)):,} | {sum(not c.ok for c in mine)} |')
    bad = [c for c in cases if not c.ok]
    lines += ['', f'{len(cases)} cases, {len(bad)} failed.', '']
    lines += [f'- {c.how} at {c.at:.4g}: {"; ".join(c.problems)}' for c in bad]
    return '\n'.join(lines) + '\n'
