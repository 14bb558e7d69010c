"""Start ROS 2 nodes as child processes on a private domain, and always stop them.

No rclpy import here (graph discovery lives in :mod:`.graph`). Used by
``scripts/bringup.py`` and by the test fixtures.

Isolation: every :class:`ProcessGroup` runs its children with its own
``ROS_DOMAIN_ID`` and on this host only (the loopback Fast DDS profile of
:mod:`delta_node_common.middleware`) unless told otherwise. Domain ids are reserved with a lock file per id so that parallel
runs on one machine never share a domain; the children of a group hold the lock with
their reserver (the file is inherited), so a domain stays taken until the last process on it
has gone, also after its reserver was killed. Children get their own session, so
that a stop reaches everything they spawned (the ROS wheels re-exec Python once
at start-up); only processes this group started are ever signalled.
"""
from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time
from typing import Iterator, Sequence

from delta_node_common.middleware import NETWORK_ENV, middleware_defaults, remove_orphaned_shm

LOCK_DIR = pathlib.Path(tempfile.gettempdir()) / 'delta_ros_domains'
PR_SET_PDEATHSIG = 1   # linux/prctl.h


def _die_with_parent() -> None:
    """In the child, before exec: receive SIGTERM when the parent dies, even by SIGKILL.

    Survives the exec (and the ROS wheels' re-exec); without it, children in their own
    session would outlive a killed bringup. (The signal follows the *thread* that started
    the child: start children from a thread that lives as long as they should.)
    """
    import ctypes
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
DOMAIN_RANGE = range(1, 102)  # 0 is everybody's default; 101 is the last valid id
# domain id -> the open lock file of a reservation held by this process (given to the children)
_reserved: dict[int, object] = {}


@contextlib.contextmanager
def reserve_domain_id(preferred: int | None = None) -> Iterator[int]:
    """Hold an exclusive lock on a ROS_DOMAIN_ID for the duration of the block."""
    LOCK_DIR.mkdir(exist_ok=True)
    candidates = list(DOMAIN_RANGE)
    if preferred is not None:
        if preferred not in range(0, 102):
            raise ValueError(f'ROS_DOMAIN_ID must be in 0..101, got {preferred}')
        candidates = [preferred]
    else:
        start = os.getpid() % len(candidates)
        candidates = candidates[start:] + candidates[:start]
    for domain in candidates:
        fh = open(LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _reserved[domain] = fh
        try:
            yield domain
        finally:
            # closing, not LOCK_UN: an unlock would also free the children's share of the lock
            del _reserved[domain]
            fh.close()
        return
    raise RuntimeError(f'no free ROS_DOMAIN_ID among {candidates[0]}..{candidates[-1]} '
                       f'(locks in {LOCK_DIR})')


def ros_environment(domain_id: int, localhost_only: bool = True) -> dict[str, str]:
    """Environment for a child node: this process's plus the isolation variables and the
    middleware settings of the mode (loopback only by default, the network with
    ``localhost_only=False``; :mod:`delta_node_common.middleware`)."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    if localhost_only:
        env.pop(NETWORK_ENV, None)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    else:
        env[NETWORK_ENV] = '1'
    env.update(middleware_defaults(env))
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


CPU_PLACEMENTS = ('loop', 'split', 'none')      # bringup.py --cpus; docs/performance.md has the measurements
# the placement of each mode when --cpus does not say, the measured best (lockstep: the most steps/s,
# benchmarks/stack_ab.py --this-args "--cpus ..."; realtime: the fewest periods unanswered both quiet
# and with one CPU busy, benchmarks/realtime_matrix.py, results/realtime.md)
DEFAULT_CPUS = {'lockstep': 'loop', 'realtime': 'split'}


@dataclasses.dataclass(frozen=True)
class CpuPlan:
    """Where the stack's processes run: the plant, the controller, everything else (trajectory,
    recorder, bringup itself). None: no pinning."""
    plant: frozenset | None
    controller: frozenset | None
    others: frozenset | None

    @property
    def loop(self) -> frozenset | None:
        """The CPUs of the control loop's two processes together (None if either is unpinned)."""
        if self.plant is None or self.controller is None:
            return None
        return self.plant | self.controller


def cpu_plan(mode: str, allowed=None) -> CpuPlan:
    """The CPU placement ``mode`` (``CPU_PLACEMENTS``) on the ``allowed`` CPUs (default: ours).

    * 'loop' (lockstep's default): plant and controller on the last CPU, the rest on the others.
      The lockstep loop is a strict alternation plant -> controller -> plant: on one CPU each hop
      is a plain context switch; spread over two, every hop wakes a thread on the other (virtual)
      CPU and the processes migrate with cold caches.
    * 'split' (realtime's default): the plant alone on the last CPU, the controller on the first,
      the rest on all but the last. In realtime the plant's work after a state went out (ground
      truth, loop check) then runs beside the controller's answer instead of before it, and no
      other process takes the plant's CPU (or its caches) between its ticks.
    * 'none': no pinning. With the loop's processes under SCHED_FIFO the scheduler runs them on
      whichever CPU is free; pinned, they wait for their own CPU when another process (or the other
      half of the loop, in 'loop') holds it.

    Measured by ``make bench`` (benchmarks/bench_graph.py) and benchmarks/realtime_matrix.py
    (results/realtime.md); with one CPU allowed nothing is pinned.
    """
    if mode not in CPU_PLACEMENTS:
        raise ValueError(f'cpu placement must be one of {", ".join(map(repr, CPU_PLACEMENTS))}, got {mode!r}')
    cpus = sorted(os.sched_getaffinity(0) if allowed is None else allowed)
    if mode == 'none' or len(cpus) < 2:
        return CpuPlan(None, None, None)
    last, first = frozenset(cpus[-1:]), frozenset(cpus[:1])
    rest = frozenset(cpus[:-1])
    if mode == 'split':
        return CpuPlan(last, first, rest)
    return CpuPlan(last, last, rest)


CPU_DMA_LATENCY = '/dev/cpu_dma_latency'


@contextlib.contextmanager
def cpu_latency_qos(path: str = CPU_DMA_LATENCY) -> Iterator[str]:
    """Ask the kernel (PM QoS) to keep CPU wake-up latency at 0 us while the block runs, as
    cyclictest does: idle CPUs then poll instead of entering sleep states, so a woken thread
    runs at once. Released when the file closes (also if this process dies). Yields what
    happened, for a log line; without permission (it needs root or a udev rule) it changes nothing.
    """
    try:
        fd = os.open(path, os.O_WRONLY)
    except OSError as exc:
        yield f'CPU idle states unchanged ({path}: {exc.strerror})'
        return
    try:
        os.write(fd, (0).to_bytes(4, sys.byteorder, signed=True))
        yield f'CPU wake-up latency held at 0 us ({path})'
    finally:
        os.close(fd)


@dataclasses.dataclass
class ChildProcess:
    """One started node: its name, process and log file."""

    name: str
    popen: subprocess.Popen
    log_path: pathlib.Path

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def log_tail(self, lines: int = 20) -> str:
        try:
            text = self.log_path.read_text(errors='replace')
        except OSError:
            return ''
        return '\n'.join(text.splitlines()[-lines:])


class ProcessGroup:
    """Children started with one environment; :meth:`ProcessGroup.stop_all` ends every one of them."""

    def __init__(self, domain_id: int, log_dir: str | os.PathLike, localhost_only: bool = True):
        self.domain_id = domain_id
        self.env = ros_environment(domain_id, localhost_only)
        self.log_dir = pathlib.Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.children: list[ChildProcess] = []

    def start(self, name: str, argv: Sequence[str], extra_env: dict[str, str] | None = None,
              cpus=None) -> ChildProcess:
        """Start ``argv`` (a list; the first item may be ``sys.executable``) as node ``name``,
        on the CPUs ``cpus`` (a set of CPU numbers; None: wherever the scheduler likes)."""
        env = dict(self.env)
        if extra_env:
            env.update(extra_env)
        log_path = self.log_dir / f'{name}.log'
        log = open(log_path, 'wb')

        def before_exec():        # in the child; the affinity survives the exec and covers its threads
            _die_with_parent()
            if cpus:
                os.sched_setaffinity(0, cpus)
        # the child shares this process's lock on the domain (reserve_domain_id): the domain is not
        # handed to another run while the child lives, also if this process dies first
        lock = _reserved.get(self.domain_id)
        try:
            popen = subprocess.Popen(list(argv), stdout=log, stderr=subprocess.STDOUT, env=env,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     pass_fds=(lock.fileno(),) if lock else (),
                                     preexec_fn=before_exec if sys.platform.startswith('linux') else None)
        finally:
            log.close()
        child = ChildProcess(name, popen, log_path)
        self.children.append(child)
        return child

    def start_module(self, name: str, module: str, args: Sequence[str] = ()) -> ChildProcess:
        """Start ``python -m module args`` with this interpreter."""
        return self.start(name, [sys.executable, '-m', module, *args])

    def failed(self) -> list[ChildProcess]:
        """Children that exited with a non-zero status (or by a signal)."""
        return [c for c in self.children if c.popen.poll() not in (None, 0)]

    def exited(self) -> list[ChildProcess]:
        return [c for c in self.children if c.popen.poll() is not None]

    def stop_all(self, timeout: float = 5.0, keep: Sequence[str] = ()) -> dict[str, int | None]:
        """SIGINT every live child (their session) but those named in ``keep``, then SIGKILL what
        is left after ``timeout`` s.

        Returns name -> exit status of the children stopped. Only the sessions of children this
        group started are signalled.
        """
        stopping = [c for c in self.children if c.name not in keep]
        for child in stopping:
            if child.alive():
                _signal_session(child.popen, signal.SIGINT)
        deadline = time.monotonic() + timeout
        for child in stopping:
            remaining = max(0.0, deadline - time.monotonic())
            try:
                child.popen.wait(remaining)
            except subprocess.TimeoutExpired:
                _signal_session(child.popen, signal.SIGKILL)
                child.popen.wait()
        # grandchildren left in a child's session (none expected): end them too
        for child in stopping:
            _signal_session(child.popen, signal.SIGKILL)
        remove_orphaned_shm()           # what a killed child left in /dev/shm
        return {c.name: c.popen.returncode for c in stopping}


def _signal_session(popen: subprocess.Popen, sig: int) -> None:
    # start_new_session=True made the child the leader of a process group with pgid == pid
    try:
        os.killpg(popen.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def pid_alive(pid: int) -> bool:
    """True if a process with this pid exists and is not a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as fh:
            state = fh.read().rsplit(')', 1)[1].split()[0]
        return state != 'Z'
    except (FileNotFoundError, IndexError):
        return False


def child_processes(pid: int) -> list[tuple[int, str]]:
    """(pid, command line) of the direct children of ``pid``, read from /proc."""
    out = []
    for entry in pathlib.Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / 'stat').read_text()
                cmd = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
            except OSError:
                continue
            if int(stat.rsplit(')', 1)[1].split()[1]) == pid:
                out.append((int(entry.name), cmd))
    return out
