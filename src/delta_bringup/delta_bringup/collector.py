"""What bringup follows of a run (the ground truth and the reference, by grid index) and the
paper's Eq. 32-35 metrics computed from it; :func:`metrics_from_series` and :func:`aligned` are the
same rule for a bag (scripts/analyze_bag.py), so its numbers match a run's printed ones."""
from __future__ import annotations

import numpy as np

from delta_control.metrics import tracking_metrics
from delta_description.chunks import REFERENCE_LAYOUT, TRUTH_LAYOUT, ChunkError, Series, decode
from delta_description.names import (DIAGNOSTICS, GROUND_TRUTH, HARDWARE_NODE, PLANT_NODE, REFERENCE, SAFE_STOP_KEY,
                                     SAFE_STOP_LATCHED)
from delta_description.trajectories import PICK_PLACE
from delta_node_common.qos import stack_qos


class Collector:
    """Follows the run: ground truth and reference chunks, by grid index k = stamp / period.

    The torque of sample k is the one the plant reports as applied in the step
    after it (ground truth k + 1): in lockstep exactly the controller's
    (saturated) output for state k, in realtime what the robot really got
    (the previous command when an answer was late, the watchdog's zero). So
    bringup needs no controller state, and the controller's ControllerState
    writer has no reader to wake in every period unless a recorder runs.
    Both topics come in chunks of many samples (delta_description.chunks), so
    following the run costs a few messages per second; the fields the metrics
    use are copied into arrays indexed by k as they arrive (METRIC_FIELDS).
    The plant's publication times of its chunks (the middleware's source
    timestamps, wall clock) give the run's pace, however late this observer
    received them.
    """

    def __init__(self, node, period: float, duration: float):
        from delta_msgs.msg import PlantGroundTruthChunk, TrackingReferenceChunk
        self.period_ns = int(round(period * 1e9))
        self.n = int(round(duration / period))       # samples 0..n-1 (truth to n: the last torque)
        self.needed = {'truth': self.n + 1, 'ref': self.n}
        self.layouts = {'truth': TRUTH_LAYOUT, 'ref': REFERENCE_LAYOUT}
        # what the metrics use, by grid index, filled as chunks arrive (memory: 27 floats a sample)
        self.fields = {name: {f: np.zeros((n, 3)) for f in METRIC_FIELDS[name]} for name, n in self.needed.items()}
        self._seen = {name: np.zeros(n, dtype=bool) for name, n in self.needed.items()}
        self._have = {name: 0 for name in self.needed}     # distinct samples below needed[name]
        self.truth_sent = []        # (k of the chunk's last sample, source timestamp in ns, wall clock)
        self.rejected = 0
        for name, topic, msg_type in (('truth', GROUND_TRUTH, PlantGroundTruthChunk),
                                      ('ref', REFERENCE, TrackingReferenceChunk)):
            # subscribed before the run: bringup activates it only once every endpoint matched
            node.create_subscription(msg_type, topic, lambda m, info, name=name: self._put(name, m, info),
                                     stack_qos(topic=topic))

    def _put(self, name: str, msg, info) -> None:
        try:
            part = decode(msg, self.layouts[name])
            k = part.grid_indices()
        except ChunkError:
            part = None
        if part is None or part.period_ns != self.period_ns:
            self.rejected += 1          # reported by missing()
            return
        seen = self._seen[name]
        inside = (k >= 0) & (k < seen.size)
        ks = k[inside]
        for field, store in self.fields[name].items():
            store[ks] = part[field][inside]
        self._have[name] += int(np.count_nonzero(~seen[ks]))
        seen[ks] = True
        if name == 'truth':
            self.truth_sent.append((int(k[-1]), info['source_timestamp']))

    def steps_per_second(self) -> float:
        """Samples the plant produced per second of wall clock (from its chunks' publication times)."""
        if len(self.truth_sent) < 2:
            return float('nan')
        (k0, t0), (k1, t1) = min(self.truth_sent), max(self.truth_sent)
        span = (t1 - t0) * 1e-9
        return (k1 - k0) / span if span > 0 else float('nan')

    def first_published(self) -> float | None:
        """When the plant published the run's first ground-truth chunk (its source timestamp: wall
        clock, s since the epoch), or None before one arrived."""
        return min(t for _k, t in self.truth_sent) * 1e-9 if self.truth_sent else None

    def count(self) -> int:
        """Ground-truth samples received so far (the run's progress)."""
        return self._have['truth']

    def done(self) -> bool:
        return all(self._have[name] == n for name, n in self.needed.items())     # O(1): polled often

    def missing(self) -> str:
        parts = []
        for name, seen in self._seen.items():
            lost = np.flatnonzero(~seen)
            if lost.size:
                parts.append(f'{name}: {lost.size} sample(s) missing, first at t = {lost[0] * self.period_ns * 1e-9:.3f} s')
        if self.rejected:
            parts.append(f'{self.rejected} malformed chunk(s) or chunk(s) of another period ignored')
        return '; '.join(parts)

    def progress(self) -> float:
        return min(1.0, self.count() / self.n)

    def cycle_metrics(self, args) -> dict | None:
        """pick_place: what the cycles achieved (delta_control.timing.cycle_metrics)."""
        if args.trajectory != PICK_PLACE:
            return None
        from delta_control.timing import cycle_metrics, plan_cycle
        from delta_description import load_robot
        from delta_description.dynamics import DeltaDynamics
        t = np.arange(self.n) * self.period_ns * 1e-9
        truth, ref = self.fields['truth'], self.fields['ref']
        robot = load_robot()
        full = plan_cycle(robot, DeltaDynamics(robot), args.plan.cycle, effort_fraction=1.0,
                          path=args.plan.path).cycle_time()
        return cycle_metrics(args.plan, t, truth['ee_position'][:self.n], ref['ee_position'],
                             truth['applied_effort'][1:self.n + 1], args.speed, args.cycles, full)

    def metrics(self):
        def series(name):
            seen = self._seen[name]
            pick = (lambda a: a) if seen.all() else (lambda a: a[seen])     # no copy in the usual case
            return Series(np.flatnonzero(seen) * self.period_ns, self.period_ns,
                          {f: pick(a) for f, a in self.fields[name].items()})
        if not (self._have['truth'] and self._have['ref']):
            raise RuntimeError('no complete samples were received')
        return metrics_from_series(series('truth'), series('ref'), self.n)


# the fields of each stream that the metrics read (metrics_from_series)
METRIC_FIELDS = {'truth': ('joint_position', 'joint_velocity', 'ee_position', 'ee_velocity', 'applied_effort'),
                 'ref': ('joint_position', 'joint_velocity', 'ee_position', 'ee_velocity')}


def aligned(truth, ref, n: int | None = None):
    """The samples the metrics use: every grid index k < n (all when None) that has ground truth,
    reference and the ground truth k + 1 (whose applied torque is the torque of sample k).
    Returns (ks, rows of truth, rows of ref, rows of truth k + 1)."""
    kt, kr = truth.grid_indices(), ref.grid_indices()
    ks = np.intersect1d(kt, kr)
    ks = ks[np.isin(ks + 1, kt)]
    if n is not None:
        ks = ks[ks < n]
    return ks, np.searchsorted(kt, ks), np.searchsorted(kr, ks), np.searchsorted(kt, ks + 1)


def metrics_from_series(truth, ref, n: int | None = None):
    """Eq. 32-35 from the ground truth and the reference (delta_description.chunks.Series) on
    the samples of :func:`aligned`. Returns (metrics, number of samples)."""
    ks, it, ir, inext = aligned(truth, ref, n)
    if ks.size == 0:
        raise RuntimeError('no complete samples were received')
    T = lambda field, idx=it: truth[field][idx]
    R = lambda field: ref[field][ir]
    return tracking_metrics(T('joint_position'), T('joint_velocity'), R('joint_position'), R('joint_velocity'),
                            T('ee_position'), T('ee_velocity'), R('ee_position'), R('ee_velocity'),
                            T('applied_effort', inext)), int(ks.size)


class SafeStopWatch:
    """The plant's (or delta_hardware's) safe stop as its /diagnostics say it (1 Hz): the first
    status reporting it latched, so that bringup does not call a stopped run a success. A stop in
    the run's last diagnostics period can end the run unseen here; the ``--realtime-stats`` file
    counts every one (``stops``)."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        self.latched: str | None = None      # the status message of the first latched report
        node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, 10)

    def _on_diagnostics(self, msg) -> None:
        if self.latched is not None:
            return
        for status in msg.status:
            if status.name.split(':')[0].strip().lstrip('/') not in (PLANT_NODE, HARDWARE_NODE):
                continue
            if any(kv.key == SAFE_STOP_KEY and kv.value == SAFE_STOP_LATCHED for kv in status.values):
                self.latched = status.message or 'safe stop latched'
                return
