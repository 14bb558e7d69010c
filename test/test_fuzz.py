"""Bad input at scale, a small budget of each (``make fuzz`` runs the full one): every input of
every node fuzzed, parameters through the real services, the bag readers on damaged bags, the
recorder killed and its disk filled. Plus the checks themselves catching what they must."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from delta_experiments import bag_fuzz, crash, fuzz

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# drawn afresh for every suite by conftest.py (its header prints it); DELTA_FUZZ_SEED=N replays one
SEED = int(os.environ.get('DELTA_FUZZ_SEED', '0'))
REPLAY = f'fuzz seed {SEED}: replay with DELTA_FUZZ_SEED={SEED}'


def test_every_input_of_every_node_takes_generated_messages_and_parameters():
    from delta_description.names import CARTESIAN_TRAJECTORY, JOINT_TRAJECTORY, REFERENCE, TOPIC_TYPES
    results = {r['target']: r for r in fuzz.fuzz(budget=25, seed=SEED, log=lambda *a, **k: None)}
    assert fuzz.failures(list(results.values())) == [], REPLAY
    assert set(results) == {t.name for t in fuzz.targets('')}
    # the inputs are the nodes' own subscriptions (none forgotten), each fed the budget
    assert {'/joint_states', REFERENCE} <= set(results['controller (lockstep)']['inputs'])
    assert {JOINT_TRAJECTORY, CARTESIAN_TRAJECTORY, '/clock'} <= set(results['trajectory (external)']['inputs'])
    assert set(TOPIC_TYPES) <= set(results['recorder']['inputs'])
    assert all(row['messages'] == 25 for r in results.values() for t, row in r['inputs'].items()
               if t != '/delta/stop_button')           # a Bool has fewer than 25 distinct messages
    # the generated messages reached the refusals, and sets were both refused and accepted
    refusals = results['trajectory (external)']['inputs'][JOINT_TRAJECTORY]['log_kinds']
    assert any('refused' in kind for kind in refusals), (REPLAY, refusals)
    params = results['controller (lockstep)']['parameters']
    assert params['accepted'] > 0 and params['refused'] > 0 and params['atomic_sets'] > 0, (REPLAY, params)


def test_the_checks_catch_what_they_must():
    checks = fuzz.Checks(effort_limit=15.0)

    class Pub:
        topic_name = '/effort_controller/commands'
        sent = []

        def publish(self, msg):
            self.sent.append(msg)
    pub = Pub()
    checks.wrap(pub)
    from std_msgs.msg import Float64MultiArray
    pub.publish(Float64MultiArray(data=[0.0, math.nan, 0.0]))
    pub.publish(Float64MultiArray(data=[16.0, 0.0, 0.0]))
    pub.publish(Float64MultiArray(data=[15.0, -15.0, 0.0]))
    assert len(checks.violations) == 2 and len(Pub.sent) == 3
    assert 'non-finite' in checks.violations[0] and 'beyond the limit' in checks.violations[1]
    row = {'messages': 100, 'crashes': [], 'service_checks': 1, 'service_failures': 1, 'wall_s': 1.0,
           'flooding': {'refused (x)': 9}, 'allowed_per_kind': 3, 'log_kinds': {}}
    found = fuzz.failures([{'target': 'n', 'started': True, 'inputs': {'/t': row}, 'violations': []}])
    assert len(found) == 2 and 'did not answer' in found[0] and 'logged 9 times' in found[1]
    assert fuzz.line_kind('motion #12 on /x refused (times): at 3.5 s') == 'motion ## on /x refused (times)'


def test_identify_refuses_too_short_or_non_finite_data_in_one_line():
    """What the bag fuzzing found: a bag with too few samples after the filter's trim (a short or
    damaged recording) ended identify.py in a traceback."""
    from delta_description import load_robot
    from delta_ident.identify import regression_data
    robot = load_robot()
    t = np.arange(300) * 1e-3
    q = np.tile([0.4, 0.4, 0.4], (300, 1))
    with pytest.raises(ValueError, match='0 joint-state samples left after dropping 0.25 s at each end'):
        regression_data(robot, t, q, np.zeros_like(q), np.zeros_like(q), 'short')
    t, q = np.arange(1000) * 1e-3, np.tile([0.4, 0.4, 0.4], (1000, 1))
    q[500, 1] = math.nan
    with pytest.raises(ValueError, match='1 of 1000 joint states hold a non-finite number'):
        regression_data(robot, t, q, np.zeros_like(q), np.zeros_like(q), 'nan')


def test_bag_readers_on_damaged_bags_read_or_refuse_in_one_line(tmp_path):
    good = bag_fuzz.record_good_bag(tmp_path)
    cases = []
    import random
    for kind in ('bit_flips', 'metadata_type_mislabelled', 'truncated'):
        bag = bag_fuzz.damage(good, kind, random.Random(SEED), tmp_path / kind)
        for reader in ('identify.py', 'analyze_bag.py', 'recover_bag.py'):
            scratch = tmp_path / f'{kind}_{reader}'
            scratch.mkdir()
            code, line, tb = bag_fuzz.run_reader(reader, bag, scratch)
            cases.append(bag_fuzz.Case(reader, kind, SEED, code, line, tb))
    assert [c for c in cases if not c.ok] == [], REPLAY
    code, line, tb = bag_fuzz.run_reader('identify.py', good, tmp_path)       # the good bag is read
    assert code == 0 and not tb, line


def test_a_killed_recorder_and_a_full_disk_keep_every_message_up_to_the_last_flush():
    # seed 0: the kill 5.1 s into the recording (beyond the 3 s the tail may lose), a 3.7 MB limit
    cases = crash.recorder_cases(kills=1, disk_fulls=1, seed=0, log=lambda *a, **k: None)
    assert [c.problems for c in cases] == [[], []]
    assert cases[0].at > crash.TAIL_S and cases[0].recovered and cases[0].messages['/joint_states'] > 0


def test_the_crash_check_finds_a_gap_and_a_repeat(tmp_path):
    """check_bag on bags whose clock skips a stamp, or whose controller states repeat one (the
    controller answers each state once; a state or clock sent again by the plant is allowed)."""
    from delta_ident.bags import BagWriter
    from delta_ident.typestore import typestore
    store = typestore()
    Clock, Time = store.types['rosgraph_msgs/msg/Clock'], store.types['builtin_interfaces/msg/Time']
    State = store.types['delta_msgs/msg/ControllerState']
    Header = store.types['std_msgs/msg/Header']

    def clock(k):
        return store.serialize_cdr(Clock(clock=Time(sec=0, nanosec=k * 10_000_000)), 'rosgraph_msgs/msg/Clock')

    def state(k):
        z = np.zeros(3)
        msg = State(header=Header(stamp=Time(sec=0, nanosec=k * 1_000_000), frame_id=''), controller_type='pd',
                    error=z, error_rate=z, sliding_surface=z, fractional_term=z, effort=z,
                    saturated=np.zeros(3, dtype=bool), reference_stamp=Time(sec=0, nanosec=0), dropped_state=0,
                    dropped_reference=0)
        return store.serialize_cdr(msg, 'delta_msgs/msg/ControllerState')
    cases = {'gap': ('/clock', 'rosgraph_msgs/msg/Clock', clock, [0, 1, 2, 4, 5]),
             'repeat': ('/delta/controller_state', 'delta_msgs/msg/ControllerState', state, [0, 1, 2, 2, 3]),
             'clock resent': ('/clock', 'rosgraph_msgs/msg/Clock', clock, [0, 1, 2, 2, 3]),
             'fine': ('/delta/controller_state', 'delta_msgs/msg/ControllerState', state, [0, 1, 2, 3, 4])}
    for name, (topic, msgtype, make, ks) in cases.items():
        writer = BagWriter(tmp_path / name, 'mcap')
        writer.add_topic(topic, msgtype)
        for i, k in enumerate(ks):
            writer.write(topic, i * 1_000_000, bytes(make(k)))
        writer.close()
        recovered, counts, problems = crash.check_bag(tmp_path / name, None)
        assert counts == {topic: 5} and not recovered
        assert bool(problems) == (name in ('gap', 'repeat')), (name, problems)
