"""Real-time scheduling of a node's process, where the system permits it (no ROS import).

What ros2_control's control loop does: the control loop goes to ``SCHED_FIFO`` at a priority
(50 by default) and the process's memory is locked (``mlockall``), so that another busy process
cannot take the CPU from it between a state and its answer. Here every thread of the process
gets the priority, the middleware's included: a Fast DDS thread receives each sample and wakes
the loop, so a loop thread under FIFO with its middleware threads under the ordinary policy
preempts its own data path and a busy process still delays it. Measured (docs/performance.md,
``benchmarks/realtime_matrix.py``): the loop thread alone under FIFO missed more periods than no
FIFO at all, quiet and busy; the whole process under FIFO missed fewer than the middleware's
trivial loop. Threads created later inherit FIFO, as Linux does; the other nodes (trajectory,
recorder, viewers) keep the ordinary policy.

Only the loop's periodic work runs under FIFO: a process's start-up work is done before it goes
there (delta_node_common.main), and a lifecycle transition (configure builds a physics engine;
activate collects the garbage) runs at the ordinary policy in :func:`ordinary_policy` and
returns to FIFO after it: tens of milliseconds of such work at priority 50 would hold a CPU
against every other loop of that priority.

Not permitted (no root, no ``CAP_SYS_NICE``, an ``RLIMIT_RTPRIO`` below the priority): one
line says so and the process runs as before. A runaway FIFO loop cannot lock the machine:
the kernel's real-time throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 950,000 of every
1,000,000 µs by default) leaves the other threads at least the rest of each second; with
throttling disabled (-1) FIFO is refused. The stack's loops block in the middleware's wait
between periods, so they use a fraction of a CPU, and the plant's watchdog still runs in its
own loop.
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import threading

RT_RUNTIME = '/proc/sys/kernel/sched_rt_runtime_us'
RT_PERIOD = '/proc/sys/kernel/sched_rt_period_us'
MCL_CURRENT, MCL_FUTURE = 1, 2
M_TRIM_THRESHOLD, M_MMAP_MAX = -1, -4       # glibc's mallopt parameters
DEFAULT_PRIORITY = 50           # ros2_control's control thread
PRIORITY_HELP = ('realtime: SCHED_FIFO priority of the process (its loop and its middleware threads) where '
                 'permitted, memory locked (0: off; delta_node_common.realtime)')


def rt_throttle() -> tuple[int, int] | None:
    """(runtime, period) in µs of the kernel's real-time throttling, or None if unreadable."""
    try:
        with open(RT_RUNTIME) as a, open(RT_PERIOD) as b:
            return int(a.read()), int(b.read())
    except (OSError, ValueError):
        return None


def lock_memory() -> str | None:
    """mlockall(MCL_CURRENT | MCL_FUTURE), and glibc's heap kept once grown (no trimming, no
    per-allocation mmap), as realtime_tools does: what the loop frees stays faulted in for its
    next allocation instead of going back to the kernel and faulting in again. None when done,
    else why not (one phrase)."""
    libc = ctypes.CDLL(ctypes.util.find_library('c') or None, use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        return f'memory not locked ({os.strerror(ctypes.get_errno())})'
    if hasattr(libc, 'mallopt'):        # glibc; another libc keeps its own policy
        libc.mallopt(M_TRIM_THRESHOLD, -1)
        libc.mallopt(M_MMAP_MAX, 0)
    return None


def process_threads() -> list[int]:
    """The ids of this process's threads (Linux: /proc/self/task)."""
    try:
        return sorted(int(t) for t in os.listdir('/proc/self/task'))
    except OSError:
        return [threading.get_native_id()]


def enable_realtime(priority: int, lock: bool = True) -> tuple[bool, str]:
    """Put every thread of this process under SCHED_FIFO at ``priority`` (1-99; 0: leave them as
    they are), the calling thread first, and lock the process's memory. Returns (applied, one line
    saying what was done or why not)."""
    if priority == 0:
        return False, 'real-time scheduling off (rt_priority 0)'
    if not 1 <= priority <= 99:
        raise ValueError(f'rt_priority = {priority} is not allowed: must be 0 (off) or 1-99')
    throttle = rt_throttle()
    if throttle is not None and throttle[0] < 0:
        return False, ('SCHED_FIFO refused: the kernel\'s real-time throttling is off (sched_rt_runtime_us = -1), '
                       'so a runaway loop could take a CPU for good; running as SCHED_OTHER')
    param = os.sched_param(priority)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, param)
    except PermissionError:
        return False, (f'SCHED_FIFO priority {priority} not permitted (needs root, CAP_SYS_NICE or an rtprio limit '
                       f'of at least {priority}): running as SCHED_OTHER')
    except OSError as exc:
        return False, f'SCHED_FIFO priority {priority} failed ({exc}): running as SCHED_OTHER'
    others, left = [t for t in process_threads() if t != threading.get_native_id()], []
    for tid in others:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
        except OSError:         # a thread that ended meanwhile, or refused: named in the line
            left.append(tid)
    memory = lock_memory() if lock else 'memory not locked (not asked)'
    share = f'; the kernel throttles real-time threads to {throttle[0]} of every {throttle[1]} us' if throttle else ''
    threads = f'{len(others) + 1 - len(left)} threads' + (f' ({len(left)} left as they were)' if left else '')
    return True, f'process under SCHED_FIFO priority {priority}: {threads}' \
        + (f', {memory}' if memory else ', memory locked') + share


def leave_realtime() -> None:
    """Every thread of this process back under SCHED_OTHER (lowering needs no permission): a node's
    way out (its lifecycle shutdown, the interpreter's finalization) then cannot hold a CPU from the
    real-time processes that are still running, such as the simulated drives and their bus."""
    for tid in process_threads():
        try:
            if os.sched_getscheduler(tid) == os.SCHED_FIFO:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except OSError:         # a thread that ended meanwhile
            pass


@contextlib.contextmanager
def ordinary_policy():
    """The calling thread under SCHED_OTHER for the block when it runs under SCHED_FIFO, and back
    to its FIFO priority after it (lowering needs no permission; going back needs the one that
    raised it), also when the block raises. Threads the block started (the middleware's, for a new
    endpoint) inherited the ordinary policy: they get the priority too. Elsewhere a no-op."""
    if os.sched_getscheduler(0) != os.SCHED_FIFO:
        yield
        return
    param = os.sched_getparam(0)
    before = set(process_threads())
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    try:
        yield
    finally:
        os.sched_setscheduler(0, os.SCHED_FIFO, param)
        for tid in set(process_threads()) - before:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            except OSError:         # a thread that ended meanwhile
                pass
