"""Throttled log lines, decided before rclpy is asked.

Why: rclpy applies ``throttle_duration_sec`` and ``once`` only after the logger has located its
caller (``inspect`` walks the stack and stats the source files): 0.2-0.8 ms a call on this
machine, suppressed or not (``scripts/bench.py logging``). In a 1 kHz callback a suppressed warning then costs most of a
period, exactly when the loop is already in trouble (a stalled controller makes the plant's
watchdog warn on every tick). Here the decision is a dict lookup and rclpy is called only for
the lines that are printed.
"""
from __future__ import annotations

import math
import time
from typing import Callable


class ThrottledLogger:
    """``logger``'s ``info`` and ``warn``, each line (by ``key``) at most once per ``every_s``
    seconds of ``clock`` (the first one at once); ``every_s=math.inf``: once per node."""

    def __init__(self, logger, clock: Callable[[], float] = time.monotonic):
        self._logger = logger
        self._clock = clock
        self._next: dict[str, float] = {}

    def due(self, key: str, every_s: float) -> bool:
        """True (and the next one ``every_s`` from now) if line ``key`` may be printed now."""
        now = self._clock()
        if now < self._next.get(key, -math.inf):
            return False
        self._next[key] = now + every_s
        return True

    def warn(self, key: str, text: str, every_s: float = 1.0) -> None:
        if self.due(key, every_s):
            self._logger.warn(text)

    def error(self, key: str, text: str, every_s: float = 1.0) -> None:
        if self.due(key, every_s):
            self._logger.error(text)

    def info(self, key: str, text: str, every_s: float = 1.0) -> None:
        if self.due(key, every_s):
            self._logger.info(text)


__all__ = ['ThrottledLogger']
