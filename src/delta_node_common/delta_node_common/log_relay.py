"""Log lines of a realtime loop, written by a thread of their own.

Why: a log call through rclpy's logger locates its caller with ``inspect`` (which reads and stats
the caller's source file through ``linecache``) and rcutils then writes the line to stderr and to a
file in ``~/.ros/log``, all in the calling thread. In a 1 kHz loop that is file I/O on the
critical path: docs/performance.md traces a loop thread that waited 290 ms on a page of a file
while it logged. Here the loop's thread only appends (severity, text, where) to a bounded queue;
the relay's thread hands each line to rcutils' ``rcutils_log`` (what rclpy's logger ends in, with
the call site the loop thread named: no ``inspect``), through ctypes, which lets go of Python's
interpreter lock for the call: a write that waits on the disk holds the relay's thread only,
never the loop's (rclpy's own binding keeps the lock while rcutils writes). The relay's thread runs
under the ordinary policy also in a process under ``SCHED_FIFO`` (:meth:`LogRelay.ordinary_policy`).
Nothing is lost silently: a full queue counts the lines it dropped and the relay says how many;
``close()`` drains what is left.
"""
from __future__ import annotations

import ctypes
import os
import queue
import sys
import threading

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.logging import LoggingSeverity

# Lines the loop may have queued and not yet written: a loop that logs this much faster than
# the relay writes is flooding, and the rest are counted instead of kept
QUEUE_CAPACITY = 1000
_CLOSE = object()
THREAD_NAME = b'delta_log'      # the relay's thread as the kernel names it (top -H, /proc/<pid>/task/*/comm)


class _Location(ctypes.Structure):
    """rcutils_log_location_t"""
    _fields_ = [('function_name', ctypes.c_char_p), ('file_name', ctypes.c_char_p), ('line_number', ctypes.c_size_t)]


def _rcutils():
    """rcutils as loaded by rclpy (the same library, so the same output handlers: console, the log
    file, /rosout), or None where it cannot be found by name (then rclpy's binding is used)."""
    try:
        lib = ctypes.CDLL('librcutils.so')
        lib.rcutils_log.restype = None
        return lib
    except (OSError, AttributeError):
        return None


_RCUTILS = _rcutils()


def rcutils_emit(severity, name, text, function, path, line) -> None:
    """One line through rcutils_log, the interpreter lock released for the call."""
    if _RCUTILS is None:
        _rclpy.rclpy_logging_rcutils_log(severity, name, text, function, path, line)
        return
    loc = _Location(function.encode(), path.encode(), line)
    _RCUTILS.rcutils_log(ctypes.byref(loc), ctypes.c_int(int(severity)), name.encode(), b'%s',
                         text.encode('utf-8', 'replace'))
_METHODS = {LoggingSeverity.INFO: 'info', LoggingSeverity.WARN: 'warn', LoggingSeverity.ERROR: 'error'}


class LogRelay:
    """``info`` / ``warn`` / ``error`` of ``logger`` (an rclpy logger), written by the relay's
    thread (see the module docstring). Thread-safe; a call never blocks and never does I/O.
    A logger that is not rclpy's own (a test's or the fuzzer's recording logger) is called
    directly, in the caller's thread, as before the relay."""

    def __init__(self, logger, capacity: int = QUEUE_CAPACITY, emit=None):
        self._logger = logger
        # emit(severity, name, text, function, path, line): rcutils' log call (a test passes its own)
        self._emit = emit or rcutils_emit
        self.name = logger.name
        self.capacity = capacity
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self.queued = 0             # lines put (the loop's thread writes it)
        self.written = 0            # lines handed to rcutils (the relay's thread writes it)
        self.dropped = 0            # lines refused because the queue was full
        self._dropped_said = 0
        self._closed = False
        self._direct = emit is None and not isinstance(logger, RcutilsLogger)
        self._thread = threading.Thread(target=self._run, name=f'{self.name}.log', daemon=True)
        self._thread.start()

    # -- the loop's side ------------------------------------------------------------------
    def info(self, text: str) -> None:
        self._put(LoggingSeverity.INFO, text)

    def warn(self, text: str) -> None:
        self._put(LoggingSeverity.WARN, text)

    warning = warn

    def error(self, text: str) -> None:
        self._put(LoggingSeverity.ERROR, text)

    def _put(self, severity: LoggingSeverity, text: str) -> None:
        if self._direct:
            getattr(self._logger, _METHODS[severity])(text)
            return
        if self._closed:                # the node is going away: no loop to keep free of I/O
            caller = sys._getframe(2)
            self._write(severity, text, caller.f_code.co_name, caller.f_code.co_filename, caller.f_lineno)
            return
        if self.queued - self.written >= self.capacity:
            self.dropped += 1
            return
        caller = sys._getframe(2)       # the line that logged: a frame's own fields, no file read
        self.queued += 1
        self._queue.put((severity, text, caller.f_code.co_name, caller.f_code.co_filename, caller.f_lineno))

    # -- the relay's side -----------------------------------------------------------------
    def ordinary_policy(self) -> None:
        """The relay's thread back to SCHED_OTHER (main() calls this once the process went to
        SCHED_FIFO: a log line must never take the CPU from the loop)."""
        tid = self._thread.native_id
        try:
            if tid is not None and os.sched_getscheduler(tid) != os.SCHED_OTHER:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except OSError:         # ended, or not permitted: it keeps what it had
            pass

    def _run(self) -> None:
        try:
            ctypes.CDLL(None).prctl(15, THREAD_NAME, 0, 0, 0)       # PR_SET_NAME, for this thread
        except (OSError, AttributeError):
            pass
        while True:
            item = self._queue.get()
            if item is _CLOSE:
                return
            try:
                self._write(*item)
            except Exception as exc:  # noqa: BLE001 - a line that cannot be written must not end the relay
                print(f'{self.name}: a log line could not be written ({type(exc).__name__}: {exc}): {item[1]}',
                      file=sys.stderr)

    def _write(self, severity, text, function, path, line) -> None:
        if self._logger.is_enabled_for(severity):
            self._emit(severity, self.name, text, function, path, line)
        self.written += 1
        if self.dropped > self._dropped_said:
            n, self._dropped_said = self.dropped - self._dropped_said, self.dropped
            self._emit(LoggingSeverity.WARN, self.name, f'{n} log line(s) dropped: more than {self.capacity} waiting',
                       '_write', __file__, 0)

    def close(self, timeout_s: float = 5.0) -> None:
        """Write what is queued, then stop the relay's thread (idempotent); later lines are
        written by the caller."""
        self._closed = True
        if self._thread.is_alive():
            self._queue.put(_CLOSE)
            self._thread.join(timeout_s)
        while True:                     # whatever the thread left (it did not end in time)
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item is not _CLOSE:
                self._write(*item)


__all__ = ['LogRelay', 'QUEUE_CAPACITY']
