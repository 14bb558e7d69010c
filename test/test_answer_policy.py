"""The controller's answering policy without ROS: which state, which reference sample, when."""
import numpy as np
import pytest

from delta_description.chunks import ChunkError, Series
from delta_control.references import AnswerPolicy

P = 1_000_000    # period, ns
Q, QD = np.zeros(3), np.zeros(3)


def chunk(k0, n, period=P, bad=()):
    q = np.arange(k0, k0 + n, dtype=float)[:, None] * np.ones(3)      # sample k holds q = k
    q[list(bad)] = np.nan
    fields = {'joint_position': q, 'joint_velocity': q * 0.0, 'joint_acceleration': q * 0.0}
    return Series(np.arange(k0, k0 + n, dtype=np.int64) * period, period, fields)


def test_lockstep_answers_each_state_once_with_its_own_sample_waiting_for_it():
    pol = AnswerPolicy(P, 'lockstep', stale_periods=3)
    assert pol.offer_state(0, Q, QD) is None and pol.next_answer() is None        # no sample 0 yet: wait
    pol.add_reference(chunk(0, 5))
    a = pol.next_answer()
    assert a.t_ns == 0 and a.reference[0] == 0 and a.reference[1][0] == 0.0 and not a.stale
    assert pol.next_answer() is None                                             # answered once
    assert 'not newer than the last answered' in pol.offer_state(0, Q, QD)       # duplicate
    assert 'not on the' in pol.offer_state(2 * P + 5, Q, QD)                     # off the grid
    assert pol.offer_state(3 * P, Q, QD) is None
    assert 'not newer than the waiting' in pol.offer_state(2 * P, Q, QD)         # out of order
    a = pol.next_answer()
    assert a.t_ns == 3 * P and a.reference[0] == 3 and a.reference[1][0] == 3.0


def test_lockstep_a_lost_sample_gives_zero_effort_once_a_later_one_exists():
    pol = AnswerPolicy(P, 'lockstep', stale_periods=3)
    pol.add_reference(chunk(0, 5, bad=[2]))                    # sample 2 is NaN: dropped
    pol.offer_state(2 * P, Q, QD)
    a = pol.next_answer()
    assert a.stale and a.t_ns == 2 * P


def test_realtime_no_answer_before_the_first_reference_then_newest_not_after_k_until_stale():
    pol = AnswerPolicy(P, 'realtime', stale_periods=3)
    pol.offer_state(5 * P, Q, QD)
    assert pol.next_answer() is None and pol.waiting_for_first_reference
    pol.add_reference(chunk(0, 10))
    pol.offer_state(7 * P, Q, QD)
    a = pol.next_answer()
    assert a.reference[0] == 7 and not pol.waiting_for_first_reference
    pol.add_reference(chunk(20, 5))
    pol.offer_state(12 * P, Q, QD)                             # newest sample 9: 3 periods old, still current
    assert pol.next_answer().reference[0] == 9
    pol.offer_state(13 * P, Q, QD)                             # 4 periods old: stale
    assert pol.next_answer().stale
    pol.offer_state(22 * P, Q, QD)
    assert pol.next_answer().reference[0] == 22


def test_a_chunk_of_another_period_is_refused_and_a_bad_mode_too():
    pol = AnswerPolicy(P, 'lockstep', stale_periods=3)
    with pytest.raises(ChunkError):
        pol.add_reference(chunk(0, 5, period=2 * P))
    with pytest.raises(ValueError):
        AnswerPolicy(P, 'fast', 3)
