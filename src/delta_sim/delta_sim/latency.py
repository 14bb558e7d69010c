"""Realtime statistics of the plant: deadline misses and the state-to-answer latency (no ROS).

Bounded memory for any run length: a 1-µs histogram of all latencies (up to 0.2 s; later ones
count in the last bin) and the p99 of each 10 s window of sim time.
"""
from __future__ import annotations

import numpy as np

HISTOGRAM_BINS = 200_001      # 1 µs each
WINDOW_S = 10.0               # sim time per p99 window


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
        self.hist[min(int(latency_s * 1e6), self.hist.size - 1)] += 1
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
                'latency_max_s': self.max}
