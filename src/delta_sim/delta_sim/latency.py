"""Realtime statistics of the plant: deadline misses and the state-to-answer latency (no ROS).

Bounded memory for any run length: a 1-µs histogram of all latencies (up to 0.2 s; later ones
count in the last bin) and the p99 of each 10 s window of sim time.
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

    def tick(self, previous_unanswered: bool) -> None:
        """One plant period; ``previous_unanswered``: the last state still has no answer (a miss)."""
        self.ticks += 1
        if previous_unanswered:
            self.deadline_misses += 1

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


class AnswerMatcher:
    """Which answer belongs to which state, for the realtime statistics (no ROS).

    The plant publishes state k (:meth:`state_sent`), takes commands (:meth:`command_taken`; they
    carry no stamp) and then sees the controller's ControllerState naming the state it answered
    (:meth:`answer_seen`), which delta_controller sends right after that command. The answer to k
    is the last command taken before its ControllerState; one taken before state k went out
    cannot be (a lost command): then the ControllerState's own arrival, later, is what is known.
    Times in s of one monotonic clock; states never answered are forgotten beyond ``keep``."""

    def __init__(self, keep: int = 1000):
        self.keep = keep
        self._sent: dict[int, float] = {}
        self._last_sent = None
        self._command_taken = float('-inf')

    def state_sent(self, stamp_ns: int, now: float) -> None:
        self._sent[stamp_ns] = now
        self._last_sent = stamp_ns
        if len(self._sent) > self.keep:       # never answered: forget the oldest half
            for stamp in sorted(self._sent)[:self.keep // 2]:
                del self._sent[stamp]

    def last_state_unanswered(self) -> bool:
        """At a tick: the state sent last has no answer yet (a deadline miss)."""
        return self._last_sent in self._sent

    def command_taken(self, now: float) -> None:
        self._command_taken = now

    def answer_seen(self, stamp_ns: int, now: float) -> float | None:
        """The latency (s) of the state ``stamp_ns`` answered, or None for a state not waited for."""
        sent = self._sent.pop(stamp_ns, None)
        if sent is None:
            return None
        taken = self._command_taken if self._command_taken >= sent else now
        return taken - sent
