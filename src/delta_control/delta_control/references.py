"""The controller's reference samples, by control-grid index, filled from reference chunks (no ROS).

The trajectory streams the reference ahead of time in chunks
(delta_description.chunks); the controller's tick asks for the sample of its
state's grid index k (lockstep) or the newest one not after k (realtime), and
forgets what no later state can use. A non-finite sample is dropped (counted);
its k then has no reference, as if it had been lost.
"""
from __future__ import annotations

import numpy as np

from delta_description.chunks import ChunkError, Series


class ReferenceStore:
    def __init__(self, period_ns: int):
        self.period_ns = period_ns
        # (k of the first sample, q, qd, qdd, finite mask), in order of k0
        self._chunks: list[tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def __bool__(self) -> bool:
        return bool(self._chunks)

    def add(self, series: Series, after: int = -1) -> int:
        """Keep the samples of ``series`` with k > ``after``; returns how many non-finite ones were dropped.
        ChunkError when its period is not the controller's or its samples are off the grid."""
        if series.period_ns != self.period_ns:
            raise ChunkError(f'reference period {series.period_ns} ns is not the control period {self.period_ns} ns')
        k0 = int(series.grid_indices()[0])
        ok = series.finite()
        q, qd, qdd = series['joint_position'], series['joint_velocity'], series['joint_acceleration']
        bad = int(np.count_nonzero(~ok))
        if k0 + len(series) - 1 <= after:
            return bad                                   # entirely too late to be used: harmless
        entry = (k0, q, qd, qdd, ok)
        if not self._chunks or k0 > self._chunks[-1][0]:
            self._chunks.append(entry)                   # the usual case: the next chunk in time
        else:
            self._chunks = sorted([c for c in self._chunks if c[0] != k0] + [entry], key=lambda c: c[0])
        return bad

    def exact(self, k: int):
        """(q, qd, qdd) of sample k, or None."""
        for k0, q, qd, qdd, ok in reversed(self._chunks):
            if k0 <= k < k0 + len(ok):
                i = k - k0
                return (q[i], qd[i], qdd[i]) if ok[i] else None
        return None

    def newest_at_or_before(self, k: int):
        """(k_ref, q, qd, qdd) of the newest valid sample with k_ref <= k, or None."""
        best = None
        for k0, q, qd, qdd, ok in self._chunks:
            if k0 > k:
                break
            idx = np.flatnonzero(ok[:k - k0 + 1])
            if idx.size and (best is None or k0 + int(idx[-1]) > best[0]):
                i = int(idx[-1])
                best = (k0 + i, q[i], qd[i], qdd[i])
        return best

    def has_after(self, k: int) -> bool:
        """Whether some sample (valid or not) lies after k."""
        return bool(self._chunks) and self._chunks[-1][0] + len(self._chunks[-1][4]) - 1 > k

    def forget_before(self, k: int) -> None:
        """Drop the chunks whose samples all lie before k."""
        while self._chunks and self._chunks[0][0] + len(self._chunks[0][4]) <= k:
            self._chunks.pop(0)
