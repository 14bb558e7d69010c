"""The controller's reference samples, by control-grid index, filled from reference chunks (no ROS).

The trajectory streams the reference ahead of time in chunks
(delta_description.chunks), each superseding whatever earlier chunks said from its first
sample on; the controller's tick asks for the sample of its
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
        last = self._chunks[-1] if self._chunks else None
        if last is None or k0 >= last[0] + len(last[4]):
            self._chunks.append(entry)                   # the usual case: the next chunk in time
        else:
            # a chunk supersedes every sample from its first on (a new motion replaces what
            # remains of the one under way from its start time: delta_control.motion)
            kept = []
            for c0, cq, cqd, cqdd, cok in self._chunks:
                if c0 < k0:
                    n = k0 - c0
                    kept.append((c0, cq[:n], cqd[:n], cqdd[:n], cok[:n]))
            self._chunks = kept + [entry]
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


class Answer:
    """What the controller does for one state: compute with ``reference`` (k_ref, q, qd, qdd), or
    command zero effort (``reference`` None: no current reference, the stale case)."""

    __slots__ = ('t_ns', 'q', 'qd', 'reference')

    def __init__(self, t_ns: int, q, qd, reference):
        self.t_ns, self.q, self.qd, self.reference = t_ns, q, qd, reference

    @property
    def stale(self) -> bool:
        return self.reference is None


class AnswerPolicy:
    """Which joint state the controller answers, with which reference sample, and when (no ROS).

    Lockstep: every state stamp on the control grid is answered exactly once, with the reference
    sample of its own grid index k = stamp / period, waiting for that sample if it has not
    arrived; duplicates and out-of-order states are refused; a state whose sample was lost (a
    later one exists) gets zero effort. Realtime: the newest state is answered with the newest
    valid sample not after k, zero effort when that is more than ``stale_periods`` old; before
    the first reference ever arrived no state is answered at all (the plant keeps its brakes on).

    The node offers states (:meth:`offer_state`) and reference chunks (:meth:`add_reference`),
    then asks :meth:`next_answer` and acts on it; it owns no decision of its own.
    """

    def __init__(self, period_ns: int, mode: str, stale_periods: int):
        if mode not in ('lockstep', 'realtime'):
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got {mode!r}")
        self.period_ns, self.mode, self.stale_periods = period_ns, mode, stale_periods
        self.references = ReferenceStore(period_ns)
        self.had_reference = False           # realtime: no answer before the first reference
        self.waiting_for_first_reference = False
        self.pending = None                  # (t_ns, q, qd): the state waiting for an answer
        self.last_answered = -1              # stamp (ns) of the last state answered

    def offer_state(self, t_ns: int, q, qd) -> str | None:
        """Take a state as the one to answer next; the reason it is refused (dropped), or None."""
        if self.mode == 'lockstep' and t_ns % self.period_ns:
            return f'state stamp {t_ns} ns is not on the {self.period_ns} ns control grid'
        if t_ns <= self.last_answered:
            return f'state stamp {t_ns} ns not newer than the last answered {self.last_answered} ns'
        if self.pending is not None and t_ns <= self.pending[0]:
            return f'state stamp {t_ns} ns not newer than the waiting state\'s {self.pending[0]} ns'
        self.pending = (t_ns, q, qd)
        return None

    def add_reference(self, series: Series) -> int:
        """Keep a decoded reference chunk; returns the non-finite samples dropped (ChunkError: the
        whole chunk is refused)."""
        after = self.last_answered // self.period_ns if self.last_answered >= 0 else -1
        bad = self.references.add(series, after=after)
        self.had_reference = True
        return bad

    def _pick(self, k: int):
        """(reference or None, stale?) for the state of grid index k."""
        if self.mode == 'lockstep':
            ref = self.references.exact(k)
            if ref is not None:
                return (k, *ref), False
            return None, self.references.has_after(k)    # a later one exists: this one is lost
        ref = self.references.newest_at_or_before(k)
        if ref is None:
            return None, bool(self.references)
        return ref, (k - ref[0]) > self.stale_periods

    def next_answer(self) -> Answer | None:
        """The answer due now, or None (nothing to answer, or lockstep waiting for its sample)."""
        self.waiting_for_first_reference = False
        if self.pending is None:
            return None
        t, q, qd = self.pending
        k = t // self.period_ns
        ref, stale = self._pick(k)
        if ref is None and not stale:
            if self.mode == 'lockstep':
                return None                  # wait for the reference of this stamp
            if not self.had_reference:
                self.pending = None
                self.waiting_for_first_reference = True
                return None
            stale = True
        self.pending = None
        self.last_answered = t
        # forget what no later state can use: everything older than this state, except (realtime)
        # the reference just used, which stays current for the next states until stale_periods
        self.references.forget_before(k if self.mode == 'lockstep' or ref is None else ref[0])
        return Answer(t, q, qd, None if stale else ref)
