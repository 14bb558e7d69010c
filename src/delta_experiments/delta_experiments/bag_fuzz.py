"""Bag readers fuzzed: truncated, bit-flipped and mislabelled bags into every script that reads one.

One good bag (a 1 s lockstep run recorded by bringup) is damaged in a seeded random way per
case, and each reader is run on it as a user would run it (its own process, a time limit):
``analyze_bag.py``, ``identify.py``, ``play_bag.py``, ``replay_compare.py``, ``recover_bag.py``.
The property: the reader either reads the bag (exit 0: a flipped bit inside a float is a valid
bag with another number) or says what is wrong in its last line and exits non-zero; never a
traceback, never a hang.
"""
from __future__ import annotations

import dataclasses
import pathlib
import random
import shutil
import subprocess
import sys
import tempfile

import yaml

# the checkout's own scripts (a developer tool of the repo, as delta_experiments.faults)
REPO = pathlib.Path(__file__).resolve().parents[3]
TIMEOUT_S = 180
# reader -> its arguments for a bag and a scratch folder (short and quiet: the property is the exit)
READERS = {
    'analyze_bag.py': lambda bag, tmp: [bag],
    'identify.py': lambda bag, tmp: [bag, '--out-dir', f'{tmp}/ident', '--particles', '4', '--iterations', '2'],
    'play_bag.py': lambda bag, tmp: [bag, '--rate', '50'],
    'replay_compare.py': lambda bag, tmp: [bag],
    'recover_bag.py': lambda bag, tmp: [bag, f'{tmp}/recovered'],
}
DAMAGES = ('truncated', 'bit_flips', 'overwritten_block', 'storage_mislabelled', 'metadata_garbled',
           'metadata_type_mislabelled', 'metadata_missing', 'storage_file_empty', 'a_file_not_a_folder')


def record_good_bag(folder: pathlib.Path) -> pathlib.Path:
    """A short lockstep run recorded by bringup (every topic the readers need)."""
    bag = folder / 'good'
    res = subprocess.run([sys.executable, '-m', 'delta_bringup.bringup', '--duration', '1.0', '--record', str(bag)],
                         capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        raise RuntimeError(f'recording the good bag failed (exit {res.returncode}): {res.stderr.strip()[-500:]}')
    return bag


def _storage(bag: pathlib.Path) -> list[pathlib.Path]:
    return sorted(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def damage(good: pathlib.Path, kind: str, rng: random.Random, out: pathlib.Path) -> pathlib.Path:
    """A copy of ``good`` damaged as ``kind`` says, at places drawn from ``rng``."""
    if kind == 'a_file_not_a_folder':
        out.write_bytes(_storage(good)[0].read_bytes()[:4096])
        return out
    shutil.copytree(good, out)
    data_file = _storage(out)[0]
    data = bytearray(data_file.read_bytes())
    meta = out / 'metadata.yaml'
    if kind == 'truncated':
        data_file.write_bytes(bytes(data[:rng.randrange(len(data))]))
    elif kind == 'bit_flips':
        for _ in range(rng.randint(1, 64)):
            i = rng.randrange(len(data))
            data[i] ^= 1 << rng.randrange(8)
        data_file.write_bytes(bytes(data))
    elif kind == 'overwritten_block':
        start = rng.randrange(len(data))
        n = min(rng.randint(1, 4096), len(data) - start)
        data[start:start + n] = bytes(rng.randrange(256) for _ in range(n))
        data_file.write_bytes(bytes(data))
    elif kind == 'storage_mislabelled':
        text = meta.read_text()
        meta.write_text(text.replace('mcap', 'sqlite3') if 'mcap' in text else text.replace('sqlite3', 'mcap'))
    elif kind == 'metadata_garbled':
        text = meta.read_text()
        cut = rng.randrange(len(text))
        meta.write_text(text[:cut] + rng.choice(['\x00', ': : :', '\n  - [', '{{', '\t']) + text[cut + 1:])
    elif kind == 'metadata_type_mislabelled':
        info = yaml.safe_load(meta.read_text())
        topics = info['rosbag2_bagfile_information']['topics_with_message_count']
        victim = rng.choice(topics)['topic_metadata']
        victim['type'] = rng.choice(['std_msgs/msg/String', 'sensor_msgs/msg/JointState', 'nope/msg/Nothing',
                                     'delta_msgs/msg/ControllerState'])
        meta.write_text(yaml.safe_dump(info))
    elif kind == 'metadata_missing':
        meta.unlink()
    elif kind == 'storage_file_empty':
        data_file.write_bytes(b'')
    else:
        raise ValueError(f'unknown damage {kind!r}: one of {DAMAGES}')
    return out


@dataclasses.dataclass
class Case:
    reader: str
    damage: str
    case_seed: int
    exit: int | None            # None: timed out
    last_line: str
    traceback: bool

    @property
    def ok(self) -> bool:
        # a negative exit is a signal (a segfault): never a refusal, whatever was printed before
        return self.exit is not None and not self.traceback and (self.exit == 0 or (self.exit > 0 and bool(self.last_line)))


def run_reader(reader: str, bag: pathlib.Path, tmp: pathlib.Path, env=None) -> tuple[int | None, str, bool]:
    """(exit status or None on a hang, the last line of stderr, whether a traceback was printed)."""
    cmd = [sys.executable, str(REPO / 'scripts' / reader), *READERS[reader](str(bag), str(tmp))]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    except subprocess.TimeoutExpired:
        return None, f'no end within {TIMEOUT_S} s', False
    lines = [line for line in res.stderr.strip().splitlines() if line.strip()]
    return res.returncode, lines[-1] if lines else '', 'Traceback (most recent call last)' in res.stderr


def fuzz_readers(cases_per_damage: int, seed: int, readers=None, good: pathlib.Path | None = None,
                 log=print) -> list[Case]:
    """Every reader on ``cases_per_damage`` damaged bags of every kind; the cases."""
    import os

    from delta_bringup.processes import reserve_domain_id
    readers = readers or list(READERS)
    out = []
    with tempfile.TemporaryDirectory() as tmpdir, reserve_domain_id() as domain:
        tmp = pathlib.Path(tmpdir)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))     # play_bag publishes: on a domain of its own
        good = good or record_good_bag(tmp)
        rng = random.Random(seed)
        for kind in DAMAGES:
            for n in range(cases_per_damage):
                case_seed = rng.randrange(2 ** 32)
                bag = damage(good, kind, random.Random(case_seed), tmp / f'{kind}_{n}')
                for reader in readers:
                    scratch = tmp / f'scratch_{kind}_{n}_{reader}'
                    scratch.mkdir()
                    code, line, tb = run_reader(reader, bag, scratch, env)
                    out.append(Case(reader, kind, case_seed, code, line, tb))
                    log(f'[bag fuzz] {kind} #{n} {reader}: exit {code}{" TRACEBACK" if tb else ""}: {line[:120]}',
                        file=sys.stderr, flush=True)
    return out


def report(cases: list[Case], command: str, stamp: str) -> str:
    lines = ['## Bag readers', '', f'`{command}` ({stamp}): one good bag (a 1 s lockstep run recorded by bringup), '
             'damaged at seeded random places, into each reader; a case passes when the reader reads the bag (exit 0) '
             'or names the problem in its last line with a non-zero exit, with no traceback and within '
             f'{TIMEOUT_S} s.', '', '| damage | reader | cases | read (exit 0) | refused in one line | traceback | hang |',
             '|---|---|---|---|---|---|---|']
    for kind in DAMAGES:
        for reader in READERS:
            mine = [c for c in cases if c.damage == kind and c.reader == reader]
            if not mine:
                continue
            lines.append(f'| {kind} | {reader} | {len(mine)} | {sum(c.exit == 0 for c in mine)} | '
                         f'{sum(c.exit not in (0, None) and not c.traceback for c in mine)} | '
                         f'{sum(c.traceback for c in mine)} | {sum(c.exit is None for c in mine)} |')
    bad = [c for c in cases if not c.ok]
    lines += ['', f'{len(cases)} cases, {len(bad)} failed.', '']
    if bad:
        lines += ['Failed (reader, damage, case seed: last line):', '']
        lines += [f'- {c.reader}, {c.damage}, {c.case_seed}: exit {c.exit}: {c.last_line[:200]}' for c in bad]
        lines.append('')
    return '\n'.join(lines)
