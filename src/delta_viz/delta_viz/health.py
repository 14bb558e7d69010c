"""The stack's health as the live view shows it, from ``/diagnostics`` (no ROS import).

Every node publishes a ``diagnostic_msgs/DiagnosticArray`` once a second; :class:`Health` keeps
the latest status per name and reduces them to one line for a person: the worst level and who
is at it. A name not heard from for ``stale_after_s`` of wall time counts as STALE (its node
stopped or hangs), whatever its last level said. The plant's safe stop
(``names.SAFE_STOP_KEY``) is pulled out on its own line, because a latched stop is why the
robot does not move. The ROS adapter is :mod:`delta_viz.view_node`; statuses here are any
objects with ``name``, ``level`` (bytes of length 1, as rclpy gives it, or int), ``message``
and ``values`` (objects with ``key`` and ``value``), so the logic is tested without a graph.
"""
from __future__ import annotations

import time
from typing import Callable

from delta_description.names import SAFE_STOP_KEY, SAFE_STOP_LATCHED

OK, WARN, ERROR, STALE = range(4)            # diagnostic_msgs/DiagnosticStatus levels, worst last
LEVEL_NAMES = ('OK', 'WARN', 'ERROR', 'STALE')
STALE_AFTER_S = 3.0         # three missed 1 Hz statuses
MESSAGE_CHARS = 60          # a message is cut to this many characters on the page
NAMES_SHOWN = 3             # the statuses listed at the worst level; the rest are counted


def level_of(level) -> int:
    """The level as an int: rclpy gives the ``byte`` field as ``bytes`` of length 1; a level the
    message does not define reads as ERROR (the sender is broken)."""
    n = level[0] if isinstance(level, (bytes, bytearray)) and len(level) else level
    try:
        n = int(n)
    except (TypeError, ValueError):
        return ERROR
    return n if OK <= n <= STALE else ERROR


def _short(text: str, chars: int = MESSAGE_CHARS) -> str:
    text = ' '.join(str(text).split())
    return text if len(text) <= chars else text[:chars - 1] + '…'


def _markdown(text: str) -> str:
    """Escape what Markdown would read as markup: names and messages come from any node."""
    return ''.join('\\' + c if c in '\\`*_[]<>|#' else c for c in text)


class Health:
    """Latest status per name: :meth:`Health.update` with a batch of statuses, :meth:`Health.worst` and
    :meth:`Health.text` for the page. ``clock`` (s, monotonic) is injectable for tests."""

    def __init__(self, clock: Callable[[], float] = time.monotonic, stale_after_s: float = STALE_AFTER_S):
        self.clock = clock
        self.stale_after_s = stale_after_s
        self.latest: dict[str, tuple[float, int, str, dict[str, str]]] = {}   # name -> (received, level, message, values)

    def update(self, statuses) -> None:
        """Keep each status as its name's latest, stamped with the wall time it arrived."""
        now = self.clock()
        for s in statuses:
            values = {str(kv.key): str(kv.value) for kv in getattr(s, 'values', ())}
            self.latest[str(s.name)] = (now, level_of(s.level), str(s.message), values)

    def current(self) -> dict[str, tuple[int, str]]:
        """name -> (level, message) now: a status older than ``stale_after_s`` is STALE."""
        now = self.clock()
        out = {}
        for name, (received, level, message, _) in self.latest.items():
            age = now - received
            if age > self.stale_after_s:
                out[name] = (STALE, f'no status for {age:.1f} s')
            else:
                out[name] = (level, message)
        return out

    def worst(self) -> tuple[int | None, list[tuple[str, str]]]:
        """The worst level now and the (name, message) of the statuses at it, by name (None: no status yet)."""
        current = self.current()
        if not current:
            return None, []
        level = max(lv for lv, _ in current.values())
        return level, sorted((name, msg) for name, (lv, msg) in current.items() if lv == level)

    def safe_stop_latched(self) -> bool:
        """Whether the latest status carrying ``SAFE_STOP_KEY`` says latched (kept when that node goes
        stale: the page shows the last state)."""
        return any(values.get(SAFE_STOP_KEY) == SAFE_STOP_LATCHED for _, _, _, values in self.latest.values())

    def text(self) -> str:
        """Markdown for the header: the safe stop when latched, then the worst level and who is at it."""
        level, at = self.worst()
        lines = ['### SAFE STOP latched'] if self.safe_stop_latched() else []
        if level is None:
            lines.append('**health:** no diagnostics yet')
        else:
            listed = '; '.join(f'{_markdown(name)}: {_markdown(_short(msg))}' if msg else _markdown(name)
                               for name, msg in at[:NAMES_SHOWN])
            more = f' (+{len(at) - NAMES_SHOWN} more)' if len(at) > NAMES_SHOWN else ''
            lines.append(f'**health:** {LEVEL_NAMES[level]} &nbsp; {listed}{more}')
        return '\n\n'.join(lines)
