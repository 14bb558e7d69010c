"""Chunked streams (delta_description.chunks) and the controller's reference store, without a graph."""
import numpy as np
import pytest

from delta_control.references import ReferenceStore
from delta_description import load_robot
from delta_description.chunks import (REFERENCE_LAYOUT, TRUTH_LAYOUT, ChunkBuilder, ChunkError, Series, decode,
                                      encode, join)
from delta_description.trajectories import sample_grid

MS = 1_000_000
REF = sample_grid(load_robot(), 'spiral1', duration=0.1)


def ref_msg(k0, n, period_ns=MS, **override):
    from delta_msgs.msg import TrackingReferenceChunk
    fields = dict(REF.chunk_fields(k0, k0 + n), **override)
    return encode(TrackingReferenceChunk(), k0 * period_ns, period_ns, fields, REFERENCE_LAYOUT)


def test_a_reference_chunk_round_trips_through_the_wire_format():
    from rclpy.serialization import deserialize_message, serialize_message
    from delta_msgs.msg import TrackingReferenceChunk
    msg = ref_msg(20, 7)
    back = deserialize_message(serialize_message(msg), TrackingReferenceChunk)
    s = decode(back, REFERENCE_LAYOUT)
    assert len(s) == 7 and s.period_ns == MS
    assert list(s.grid_indices()) == list(range(20, 27))
    for name, values in REF.chunk_fields(20, 27).items():
        assert np.array_equal(s[name], values), name          # bit for bit
    assert s.finite().all() and s.gaps() == 0


def test_malformed_chunks_are_refused_with_the_reason():
    with pytest.raises(ChunkError, match='joint_velocity holds 9 samples, the others 10'):
        decode(ref_msg(0, 10, joint_velocity=REF.qd[0:9]), REFERENCE_LAYOUT)
    with pytest.raises(ChunkError, match='whole number'):
        decode(ref_msg(0, 2, joint_position=np.zeros(5)), REFERENCE_LAYOUT)
    with pytest.raises(ChunkError, match='empty chunk'):
        decode(ref_msg(0, 0), REFERENCE_LAYOUT)
    with pytest.raises(ChunkError, match='period must be > 0'):
        decode(ref_msg(0, 3, period_ns=0), REFERENCE_LAYOUT)
    from delta_msgs.msg import TrackingReferenceChunk
    with pytest.raises(ChunkError, match='missing chunk field'):
        encode(TrackingReferenceChunk(), 0, MS, {'joint_position': np.zeros((1, 3))}, REFERENCE_LAYOUT)
    off_grid = decode(encode(TrackingReferenceChunk(), 500_000, MS, REF.chunk_fields(0, 2), REFERENCE_LAYOUT),
                      REFERENCE_LAYOUT)
    with pytest.raises(ChunkError, match='off the'):
        off_grid.grid_indices()


def test_non_finite_samples_are_flagged_per_sample():
    q = REF.q[0:5].copy()
    q[3, 2] = np.inf
    s = decode(ref_msg(0, 5, joint_position=q), REFERENCE_LAYOUT)
    assert list(s.finite()) == [True, True, True, False, True]


def test_join_orders_and_deduplicates_and_counts_gaps():
    parts = [decode(ref_msg(k0, 10), REFERENCE_LAYOUT) for k0 in (20, 0, 10, 10, 40)]
    s = join(parts)
    assert list(s.grid_indices()) == list(range(0, 30)) + list(range(40, 50))
    assert np.array_equal(s['joint_position'], np.concatenate([REF.q[0:30], REF.q[40:50]]))
    assert s.gaps() == 10
    with pytest.raises(ChunkError, match='different periods'):
        join([parts[0], decode(ref_msg(0, 2, period_ns=2 * MS), REFERENCE_LAYOUT)])


def test_the_builder_makes_consecutive_chunks_of_its_capacity():
    from delta_msgs.msg import PlantGroundTruthChunk
    b = ChunkBuilder(TRUTH_LAYOUT, 4, MS)
    rows = []
    for k in range(6):
        row = [np.full(3, k + 0.1 * j) for j in range(6)] + [1e-9 * k]
        rows.append(row)
        b.add(k * MS, *row)
        if b.full:
            start, fields = b.take()
            assert start == 0 and fields['applied_effort'].shape == (4, 3)
    assert b.n == 2 and not b.full
    start, fields = b.take()
    s = decode(encode(PlantGroundTruthChunk(), start, MS, fields, TRUTH_LAYOUT), TRUTH_LAYOUT)
    assert list(s.grid_indices()) == [4, 5]
    assert np.array_equal(s['ee_position'], [rows[4][2], rows[5][2]])
    assert np.array_equal(s['loop_closure_error'], [4e-9, 5e-9])
    with pytest.raises(ValueError, match='does not follow'):
        b.add(0, *rows[0])
        b.add(2 * MS, *rows[0])


def series(k0, n, q=None):
    fields = REF.chunk_fields(k0, k0 + n)
    if q is not None:
        fields['joint_position'] = q
    return Series((k0 + np.arange(n)) * MS, MS, fields)


def test_reference_store_lookups_exact_newest_and_forgetting():
    store = ReferenceStore(MS)
    q = REF.q[10:20].copy()
    q[5] = np.nan
    assert store.add(series(0, 10)) == 0
    assert store.add(series(10, 10, q)) == 1                   # one non-finite sample dropped
    assert np.array_equal(store.exact(7)[0], REF.q[7])
    assert store.exact(15) is None and store.exact(25) is None
    k_ref, q_ref, _, _ = store.newest_at_or_before(15)
    assert k_ref == 14 and np.array_equal(q_ref, REF.q[14])    # skips the bad sample
    assert store.newest_at_or_before(1_000)[0] == 19
    assert store.has_after(18) and not store.has_after(19)
    store.forget_before(10)
    assert store.exact(9) is None and store.exact(12) is not None
    assert store.add(series(0, 5), after=12) == 0 and store.exact(3) is None    # too late: not kept
    assert store.add(series(30, 5)) == 0 and store.add(series(20, 5)) == 0
    assert store.newest_at_or_before(27)[0] == 24
    assert store.exact(32) is None              # a chunk supersedes every sample from its first on
    with pytest.raises(ChunkError, match='control period'):
        store.add(Series(np.arange(3) * 2 * MS, 2 * MS, REF.chunk_fields(0, 3)))


def test_a_chunk_replaces_what_remains_from_its_first_sample():
    """A new motion from sample 5 on: samples before it stay, the old ones after it are gone."""
    store = ReferenceStore(MS)
    store.add(series(0, 10))
    store.add(series(10, 10))
    replaced = REF.q[5:12] + 0.1
    store.add(series(5, 7, replaced))
    assert np.array_equal(store.exact(4)[0], REF.q[4])
    assert np.array_equal(store.exact(5)[0], replaced[0]) and np.array_equal(store.exact(11)[0], replaced[6])
    assert store.exact(12) is None and not store.has_after(11)
    assert store.newest_at_or_before(100)[0] == 11
    store.add(series(12, 3))                    # streaming goes on after the replacement
    assert np.array_equal(store.exact(13)[0], REF.q[13])
