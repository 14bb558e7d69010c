"""Log lines of a realtime loop, written by a thread of their own.

Why: a log call through rclpy's logger locates its caller with ``inspect`` (which reads and stats
the caller's source file through ``linecache``) and rcutils then writes the line to stderr and to a
file in ``~/.ros/log``, all in the calling thread. In a 1 kHz loop that is file I/O on the
critical path: docs/performance.md traces a loop thread that waited 290 ms on a page of a file
while it logged. Here the loop's thread only appends (severity, text, where) to a bounded queue;
the relay's thread hands each line to rcutils (``rclpy_logging_rcutils_log``, the call rclpy's
logger ends in, with the call site the loop thread named: no ``inspect``). Nothing is lost
silently: a full queue counts the lines it dropped and the relay says how many; ``close()``
drains what is left.
"""
from __future__ import annotations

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
_METHODS = {LoggingSeverity.INFO: 'info', LoggingSeverity.WARN: 'warn', LoggingSeverity.ERROR: 'error'}


class LogRelay:
    """``info`` / ``warn`` / ``error`` of ``logger`` (an rclpy logger), written by the relay's
    thread (see the module docstring). Thread-safe; a call never blocks and never does I/O.
    A logger that is not rclpy's own (a test's or the fuzzer's recording logger) is called
    directly, in the caller's thread, as before the relay."""

    def __init__(self, logger, capacity: int = QUEUE_CAPACITY, emit=None):
        self._logger = logger
        # emit(severity, name, text, function, path, line): rcutils' log call (a test passes its own)
        self._emit = emit or _rclpy.rclpy_logging_rcutils_log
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
    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is _CLOSE:
                return
            self._write(*item)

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
