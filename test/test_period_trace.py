"""period_trace: the loop's events recorded by each node, and the segments of a period from them."""
import numpy as np

from delta_node_common.period_trace import (COMMAND_SENT, COMMAND_TAKEN, STATE_SENT, STATE_TAKEN, TICK,
                                            PeriodTrace, period_segments)

US = 1000    # ns


def test_segments_of_synthetic_periods():
    plant, controller = [], []
    for k in range(1, 6):
        t0 = k * 1000 * US                                    # the tick that steps from k - 1 to k
        plant += [(TICK, k - 1, t0), (STATE_SENT, k, t0 + 40 * US)]
        controller += [(STATE_TAKEN, k, t0 + 90 * US), (COMMAND_SENT, k, t0 + 120 * US)]
        late = 900 * US if k == 3 else 0                      # period 3's command is taken late (before 4's)
        plant.append((COMMAND_TAKEN, k if not late else k + 2, t0 + 150 * US + late))
    plant.insert(0, (TICK, 0, 500 * US))                       # a brake tick before the first command
    seg = period_segments(np.array(sorted(plant, key=lambda r: r[2])), np.array(controller))
    assert np.allclose(seg['tick -> state sent'], 40e-6)
    assert np.allclose(seg['state sent -> taken'], 50e-6)
    assert np.allclose(seg['controller: taken -> command sent'], 30e-6)
    assert np.allclose(seg['command sent -> taken'], [30e-6, 30e-6, 930e-6, 30e-6, 30e-6])
    assert np.allclose(seg['state sent -> command taken'], seg['state sent -> taken']
                       + seg['controller: taken -> command sent'] + seg['command sent -> taken'])
    assert np.allclose(seg['tick interval'], [500e-6] + [1000e-6] * 4)


def test_a_trace_keeps_its_capacity_and_saves_what_it_holds(tmp_path):
    trace = PeriodTrace(tmp_path / 'node.npy', capacity=3)
    for k in range(5):
        trace.mark(STATE_SENT, k)
    trace.save()
    rows = np.load(tmp_path / 'node.npy')
    assert rows[:, 1].tolist() == [0, 1, 2] and np.all(np.diff(rows[:, 2]) >= 0)
