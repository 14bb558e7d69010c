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


def test_the_traces_judge_misses_as_the_plant_does():
    """trace_misses (from the two nodes' time stamps) and delta_sim.latency.AnswerMatcher (the plant's
    own count, fed the same events in time order) agree on random answer times, skipped states and
    a run whose last periods go unanswered."""
    from delta_sim.latency import AnswerMatcher, LatencyStats
    from delta_node_common.period_trace import trace_misses
    rng = np.random.default_rng(3)
    events = []                           # (t_ns, node, event, k)
    busy_until = 0                        # the controller answers in order, one state at a time
    for k in range(1, 400):
        t0 = k * 1000 * US
        events += [(t0, 'plant', TICK, k - 1), (t0 + 60 * US, 'plant', STATE_SENT, k)]
        if k > 380 or rng.random() < 0.05:
            continue                      # never answered (skipped; the run's unanswered end)
        t_cmd = max(t0 + int(rng.uniform(100, 1400)) * US, busy_until + 30 * US)
        t_answer = t_cmd + int(rng.uniform(1, 300)) * US      # its ControllerState, maybe after the next tick
        busy_until = t_answer
        events += [(t_cmd - 20 * US, 'controller', COMMAND_SENT, k), (t_cmd, 'plant', COMMAND_TAKEN, k),
                   (t_answer, 'answer', -1, k)]
    events.sort()
    plant = np.array([(e, k, t) for t, node, e, k in events if node == 'plant'])
    controller = np.array([(e, k, t) for t, node, e, k in events if node == 'controller'])
    m = AnswerMatcher(LatencyStats())
    for t, node, e, k in events:
        now = t * 1e-9
        if e == TICK:
            m.tick(now)
        elif e == STATE_SENT:
            m.state_sent(k * 1_000_000, now)
        elif e == COMMAND_TAKEN:
            m.command_taken(now)
        elif node == 'answer':
            m.answer_seen(k * 1_000_000, now)
    ks, missed = trace_misses(plant, controller)
    assert 20 < missed.sum() < 300                              # the case is not trivial
    assert int(missed.sum()) == m.stats.deadline_misses
    assert ks.size + m.unanswered() == 399                      # what is not judged is the unanswered end
