"""What a node's loop thread did with files while active: a check for tests and studies.

With ``DELTA_LOOP_AUDIT_DIR`` set, a managed node records, from activate to deactivate, every
file-system event of its loop thread that Python audits (``open``, a module ``import`` that
loads from disk, directory listings, renames and removals: ``inspect``/``linecache`` reading a
source file shows up as ``open``), and the thread's own read and write system calls and bytes
(``/proc/thread-self/io``: rcutils writing a log file from C shows up there), and writes them to
``<dir>/<node>.json`` when the node closes. Unset, nothing is installed and nothing is measured.
"""
from __future__ import annotations

import json
import os
import sys
import threading

AUDIT_ENV = 'DELTA_LOOP_AUDIT_DIR'
# The audited events that touch the file system (https://docs.python.org/3/library/audit_events.html)
FILE_EVENTS = frozenset({'open', 'import', 'os.listdir', 'os.scandir', 'os.remove', 'os.rename', 'os.mkdir',
                         'os.rmdir', 'os.truncate', 'os.chmod', 'os.chown', 'os.link', 'os.symlink',
                         'os.utime', 'shutil.copyfile', 'shutil.rmtree', 'tempfile.mkstemp'})
IO_FIELDS = ('rchar', 'wchar', 'syscr', 'syscw', 'read_bytes', 'write_bytes')


def thread_io() -> dict[str, int]:
    """The calling thread's I/O counters (Linux /proc/thread-self/io) and, as ``'own'``, the bytes
    this reading itself read (one read call, counted in the next reading); {} where unreadable."""
    try:
        fd = os.open('/proc/thread-self/io', os.O_RDONLY)
        try:
            data = os.read(fd, 4096)        # one call: the whole file (about 100 bytes)
        finally:
            os.close(fd)
    except OSError:
        return {}
    rows = dict(line.split(':', 1) for line in data.decode().splitlines() if ':' in line)
    return {**{k: int(rows[k]) for k in IO_FIELDS if k in rows}, 'own': len(data)}


def _stack_site() -> str:
    """Where the stack's own code made the call: the innermost frame of a delta_ package."""
    frame = sys._getframe(2)
    while frame is not None:
        path = frame.f_code.co_filename
        if '/delta_' in path and 'loop_audit' not in path:
            return f'{path.rsplit("/", 2)[-2]}/{path.rsplit("/", 1)[-1]}:{frame.f_lineno} ({frame.f_code.co_name})'
        frame = frame.f_back
    return '?'


class LoopAudit:
    """Arm in the loop thread (at the end of activate), disarm there (at the start of deactivate);
    ``report()`` is what the window saw. Only events of the arming thread are kept."""

    def __init__(self, node_name: str, directory: str, log_lines=lambda: 0):
        self._log_lines = log_lines         # lines the node's log relay took so far
        self.logged = 0                     # of them, inside the windows
        self.path = os.path.join(directory, f'{node_name}.json')
        self.node = node_name
        self.events: list[list[str]] = []
        self.io: dict[str, int] = {f: 0 for f in IO_FIELDS}
        self.windows = 0
        self._thread: int | None = None
        self._before: dict[str, int] = {}
        sys.addaudithook(self._hook)        # permanent: armed only inside a window

    def _hook(self, event: str, args) -> None:
        if self._thread is not None and event in FILE_EVENTS and threading.get_ident() == self._thread:
            self.events.append([event, repr(args[0]) if args else '', _stack_site()])

    def arm(self) -> None:
        self._before = thread_io()          # read before arming: not counted
        self._logged_before = self._log_lines()
        self._thread = threading.get_ident()

    def disarm(self) -> None:
        if self._thread is None:
            return
        self._thread = None                 # first: reading the counters is not the loop's I/O
        after = thread_io()
        # the reading at arm() was itself one read call of its 'own' bytes, counted in this one
        own = {'syscr': 1, 'rchar': self._before.get('own', 0)}
        for k in IO_FIELDS:
            if k in after:
                self.io[k] += after[k] - self._before.get(k, after[k]) - own.get(k, 0)
        self.logged += self._log_lines() - self._logged_before
        self.windows += 1

    def write(self) -> None:
        self.disarm()
        with open(self.path, 'w') as f:
            json.dump({'node': self.node, 'windows': self.windows, 'events': self.events, 'io': self.io,
                       'log_lines': self.logged}, f)


def from_environment(node_name: str, log_lines=lambda: 0) -> LoopAudit | None:
    """A LoopAudit when ``DELTA_LOOP_AUDIT_DIR`` is set, else None; ``log_lines()``: how many
    lines the node's log relay has taken so far (the record says how many the windows logged)."""
    directory = os.environ.get(AUDIT_ENV)
    return LoopAudit(node_name, directory, log_lines) if directory else None


__all__ = ['AUDIT_ENV', 'LoopAudit', 'from_environment', 'thread_io']
