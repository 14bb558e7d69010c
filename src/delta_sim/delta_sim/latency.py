"""Realtime statistics of the plant: deadline misses and the state-to-answer latency (no ROS).

A period is missed when the command answering its state was not taken before the plant's next
tick, which steps with whatever command it has (:class:`AnswerMatcher` decides it once the answer
is known). Bounded memory for any run length: a 1-µs histogram of all latencies (up to 0.2 s;
later ones count in the last bin) and the p99 of each 10 s window of sim time.
"""
from __future__ import annotations

import numpy as np

HISTOGRAM_BINS = 200_001      # 1 µs each
WINDOW_S = 10.0               # sim time per p99 window
REPORT_BIN_US = 10            # the histogram in the summary: 10 µs bins (cyclictest prints 1 µs)


class LatencyStats:
    def __init__(self):
        self.hist = np.zeros(HISTOGRAM_BINS, dtype=np.int64)
        self.max = 0.0
        self.ticks = 0
        self.deadline_misses = 0
        self._window: list[float] = []
        self._window_start = 0.0
        self.window_p99: dict[str, float] = {}

    def tick(self) -> None:
        """One plant period."""
        self.ticks += 1

    def missed(self, periods: int = 1) -> None:
        """``periods`` periods whose answer came after their deadline, or never."""
        self.deadline_misses += periods

    def record(self, latency_s: float, sim_time_s: float) -> None:
        """One answer, ``latency_s`` after its state went out, at plant time ``sim_time_s``."""
        # (+1e-6 µs: a whole number of µs stays in its own bin against the product's rounding)
        self.hist[min(int(latency_s * 1e6 + 1e-6), self.hist.size - 1)] += 1
        self.max = max(self.max, latency_s)
        if sim_time_s >= self._window_start + WINDOW_S:
            if self._window:
                self.window_p99[f'{self._window_start:.0f}'] = float(np.percentile(self._window, 99))
            self._window, self._window_start = [], WINDOW_S * (sim_time_s // WINDOW_S)
        self._window.append(latency_s)

    def percentile(self, q: float) -> float:
        """The q-th percentile of all latencies, s (bin centre; NaN with no answer)."""
        total = int(self.hist.sum())
        if total == 0:
            return float('nan')
        idx = int(np.searchsorted(np.cumsum(self.hist), q / 100.0 * total))
        return (idx + 0.5) * 1e-6

    def summary(self) -> dict:
        windows = dict(self.window_p99)
        if self._window:
            windows[f'{self._window_start:.0f}'] = float(np.percentile(self._window, 99))
        return {'p99_by_10s_of_sim_time': windows, 'ticks': self.ticks, 'deadline_misses': self.deadline_misses,
                'latency_p50_s': self.percentile(50), 'latency_p99_s': self.percentile(99),
                'latency_max_s': self.max, 'latency_histogram': self.histogram()}

    def histogram(self, bin_us: int = REPORT_BIN_US) -> dict:
        """The latencies in ``bin_us`` bins, the occupied ones only: {'bin_us': w, 'counts': {lower edge in
        µs (text, a JSON key): count}} (the last 1-µs bin, 0.2 s and over, counts in its own bin)."""
        n = -(-self.hist.size // bin_us) * bin_us
        binned = np.pad(self.hist, (0, n - self.hist.size)).reshape(-1, bin_us).sum(axis=1)
        return {'bin_us': bin_us, 'counts': {str(int(i) * bin_us): int(binned[i]) for i in np.flatnonzero(binned)}}


def missed_share(summary: dict) -> float:
    """The share of the judged periods missed, from a statistics summary (the plant's
    ``stats_file``): the periods after the last answer are not judged."""
    judged = summary['ticks'] - summary.get('unanswered_at_end', 0)
    return summary['deadline_misses'] / max(judged, 1)


class AnswerMatcher:
    """Which answer belongs to which state, and whether it met its deadline (no ROS).

    The plant publishes state k (:meth:`state_sent`), ticks (:meth:`tick`: the state sent last is
    due then, since the tick steps with the command it has), takes commands (:meth:`command_taken`;
    they carry no stamp) and then sees the controller's ControllerState naming the state it answered
    (:meth:`answer_seen`), which delta_controller sends right after that command. The answer to k is
    the last command taken before its ControllerState; one taken before state k went out cannot be
    (a lost command): then the ControllerState's own arrival, later, is what is known.

    Misses go to ``stats``: an answer taken after its state's deadline is one; so is every earlier
    state still unanswered when a later one is answered (the controller answers the newest state
    only, so those never will be). A ControllerState that arrives after the tick is not a miss when
    its command came before it: the monitoring message is not on the control path. The states left
    unanswered after the last answer (the reference ended, the controller was stopped) are not
    decided: :meth:`unanswered` counts them. Times in s of one monotonic clock; at most ``keep``
    states are held (older unanswered ones are counted, not kept)."""

    def __init__(self, stats: LatencyStats, keep: int = 1000):
        self.stats = stats
        self.keep = keep
        self._due: dict[int, list] = {}         # unanswered states in the order sent: [sent, deadline]
        self._last_sent = None
        self._forgotten = 0                     # unanswered states dropped beyond keep
        self._command_taken = float('-inf')

    def state_sent(self, stamp_ns: int, now: float) -> None:
        self._due[stamp_ns] = [now, None]
        self._last_sent = stamp_ns
        if len(self._due) > self.keep:          # long unanswered: count the oldest half, keep the rest
            for stamp in list(self._due)[:self.keep // 2]:
                del self._due[stamp]
                self._forgotten += 1

    def tick(self, now: float) -> None:
        """A plant tick at ``now``: the deadline of the state sent last (if it has none yet)."""
        self.stats.tick()
        entry = self._due.get(self._last_sent)
        if entry is not None and entry[1] is None:
            entry[1] = now

    def command_taken(self, now: float) -> None:
        self._command_taken = now

    def answer_seen(self, stamp_ns: int, now: float) -> float | None:
        """The latency (s) of the state ``stamp_ns`` answered, or None for a state not waited for."""
        entry = self._due.pop(stamp_ns, None)
        if entry is None:
            return None
        sent, deadline = entry
        skipped = [stamp for stamp in self._due if stamp < stamp_ns]
        for stamp in skipped:
            del self._due[stamp]
        taken = self._command_taken if self._command_taken >= sent else now
        late = deadline is not None and taken > deadline
        self.stats.missed(len(skipped) + self._forgotten + int(late))
        self._forgotten = 0
        latency = taken - sent
        self.stats.record(latency, stamp_ns * 1e-9)
        return latency

    def overdue(self) -> int:
        """Unanswered states past their deadline: misses unless an answer is still on its way."""
        return self._forgotten + sum(1 for _sent, deadline in self._due.values() if deadline is not None)

    def unanswered(self) -> int:
        """States sent since the last answer and not answered (not counted as misses)."""
        return self._forgotten + len(self._due)
