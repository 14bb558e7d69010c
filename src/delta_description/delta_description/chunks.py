"""Chunked streams: many consecutive samples of the control grid in one message (no ROS import).

The reference (``/delta/reference``, delta_msgs/TrackingReferenceChunk) and the
plant's ground truth (``/delta/ground_truth``, delta_msgs/PlantGroundTruthChunk)
travel in chunks: ``header.stamp`` is the time of sample 0, ``period`` the
spacing, and every field a flat float64 sequence of n rows (of 3, or of 1 for
scalar fields), sample-major. This module is the one place that knows that
layout. It fills a message object from arrays and reads one back into arrays,
for rclpy and rosbags messages alike (only attribute names are used), with a
clear error for a malformed chunk. Why chunks: delta_msgs/msg/TrackingReferenceChunk.msg.
"""
from __future__ import annotations

import array
import dataclasses

import numpy as np

# field -> values per sample, in message order
REFERENCE_LAYOUT = {'joint_position': 3, 'joint_velocity': 3, 'joint_acceleration': 3,
                    'ee_position': 3, 'ee_velocity': 3, 'ee_acceleration': 3}
TRUTH_LAYOUT = {'joint_position': 3, 'joint_velocity': 3, 'ee_position': 3, 'ee_velocity': 3,
                'disturbance_torque': 3, 'applied_effort': 3, 'loop_closure_error': 1}

NS = 1_000_000_000


class ChunkError(ValueError):
    """A chunk message that does not follow the layout (sizes, period, stamp)."""


def stamp_ns(stamp) -> int:
    """builtin_interfaces Time or Duration (``sec``, ``nanosec``) -> int ns."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


@dataclasses.dataclass(frozen=True)
class Series:
    """Samples at times ``t_ns`` (int64 ns, increasing); ``fields[name]`` is (n, 3) or (n,)."""
    t_ns: np.ndarray
    period_ns: int
    fields: dict

    def __len__(self) -> int:
        return len(self.t_ns)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    @property
    def t(self) -> np.ndarray:
        """Sample times, s."""
        return self.t_ns * 1e-9

    def finite(self) -> np.ndarray:
        """(n,) bool: every value of the sample is finite."""
        ok = np.ones(len(self), dtype=bool)
        for values in self.fields.values():
            ok &= np.isfinite(values).reshape(len(self), -1).all(axis=1)
        return ok

    def gaps(self) -> int:
        """Grid samples missing between the first sample and the last (0: contiguous)."""
        return int((self.t_ns[-1] - self.t_ns[0]) // self.period_ns + 1 - len(self)) if len(self) else 0

    def grid_indices(self) -> np.ndarray:
        """k of each sample, t = k * period (ChunkError when a sample is off the grid)."""
        k, rem = np.divmod(self.t_ns, self.period_ns)
        if np.any(rem):
            raise ChunkError(f'samples off the {self.period_ns} ns grid (first at {int(self.t_ns[0])} ns)')
        return k


def _flat(values) -> array.array:
    return array.array('d', np.ascontiguousarray(values, dtype=float).tobytes())


def encode(msg, start_ns: int, period_ns: int, fields: dict, layout: dict):
    """Fill chunk message ``msg`` (rclpy) with the samples of ``fields`` (name -> (n, width));
    every field of ``layout`` must be given. Returns ``msg``."""
    missing = set(layout) - set(fields)
    if missing:
        raise ChunkError(f'missing chunk field(s) {sorted(missing)}')
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(start_ns), NS)
    msg.period.sec, msg.period.nanosec = divmod(int(period_ns), NS)
    for name in layout:
        setattr(msg, name, _flat(fields[name]))
    return msg


def decode(msg, layout: dict) -> Series:
    """The samples of chunk message ``msg`` (rclpy or rosbags). ChunkError when its fields do not
    hold the same number of samples, it holds none, or its period is not positive."""
    period_ns = stamp_ns(msg.period)
    if period_ns <= 0:
        raise ChunkError(f'chunk period must be > 0, got {period_ns} ns')
    fields, n = {}, None
    for name, width in layout.items():
        flat = np.asarray(getattr(msg, name), dtype=float)    # rclpy: array.array (no copy); rosbags: ndarray
        if flat.size % width:
            raise ChunkError(f'chunk field {name}: {flat.size} values is not a whole number of {width}-value rows')
        rows = flat.size // width
        if n is None:
            n = rows
        elif rows != n:
            raise ChunkError(f'chunk field {name} holds {rows} samples, the others {n}')
        fields[name] = flat.reshape(rows, width) if width > 1 else flat
    if not n:
        raise ChunkError('empty chunk (no samples)')
    start = stamp_ns(msg.header.stamp)
    return Series(start + period_ns * np.arange(n, dtype=np.int64), period_ns, fields)


def join(parts) -> Series:
    """One time-ordered Series from several (chunks in any order; a sample seen twice counts once)."""
    parts = [p for p in parts if len(p)]
    if not parts:
        raise ChunkError('no samples to join')
    periods = {p.period_ns for p in parts}
    if len(periods) > 1:
        raise ChunkError(f'chunks of different periods {sorted(periods)} ns')
    t = np.concatenate([p.t_ns for p in parts])
    t_unique, first = np.unique(t, return_index=True)
    fields = {name: np.concatenate([p.fields[name] for p in parts])[first] for name in parts[0].fields}
    return Series(t_unique, periods.pop(), fields)


class ChunkBuilder:
    """Accumulates consecutive samples (one ``add`` per period) into a chunk of up to ``capacity``."""

    def __init__(self, layout: dict, capacity: int, period_ns: int):
        if capacity < 1:
            raise ValueError(f'chunk capacity must be >= 1, got {capacity}')
        self.layout, self.capacity, self.period_ns = layout, capacity, period_ns
        self._slices, start = [], 0
        for width in layout.values():
            self._slices.append(slice(start, start + width))
            start += width
        self._rows = np.empty((capacity, start))
        self.n = 0
        self.start_ns = 0

    def add(self, t_ns: int, *values) -> None:
        """One sample at ``t_ns``: one value (sequence of the field's width) per field, in layout order."""
        if self.n == 0:
            self.start_ns = t_ns
        elif t_ns != self.start_ns + self.n * self.period_ns:
            raise ValueError(f'sample at {t_ns} ns does not follow the chunk ({self.n} samples from {self.start_ns} ns)')
        row = self._rows[self.n]
        for where, value in zip(self._slices, values):
            row[where] = value
        self.n += 1

    @property
    def full(self) -> bool:
        return self.n >= self.capacity

    def take(self) -> tuple[int, dict]:
        """(start_ns, fields) of the samples so far, and start a new chunk."""
        rows = self._rows[:self.n]
        fields = {name: (rows[:, where] if width > 1 else rows[:, where.start]).copy()
                  for (name, width), where in zip(self.layout.items(), self._slices)}
        self.n = 0
        return self.start_ns, fields
