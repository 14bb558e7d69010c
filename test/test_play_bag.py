"""The bag player: a bag's messages back on the graph, in order and unchanged; bad bags and
unknown topics refused in one line."""
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from delta_description import exit_codes

PLAY = [sys.executable, str(REPO / 'scripts' / 'play_bag.py')]


def make_bag(path, n=50):
    """A bag of n joint states (1 ms apart in sim time, 2 ms apart in recorded time) and /clock."""
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from delta_ident.bags import BagWriter
    writer = BagWriter(path)
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    for k in range(n):
        js = JointState(name=['a', 'b', 'c'], position=[0.001 * k, -0.002 * k, 0.5], velocity=[1.0, 2.0, 3.0])
        js.header.stamp.nanosec = 1_000_000 * k
        writer.write('/joint_states', 1_000_000_000 + 2_000_000 * k, serialize_message(js))
        clock = Clock()
        clock.clock.nanosec = 1_000_000 * k
        writer.write('/clock', 1_000_000_000 + 2_000_000 * k + 1, serialize_message(clock))
    writer.close()


@pytest.mark.ros
def test_a_bag_plays_back_in_order_and_unchanged(ros_graph, tmp_path):
    from sensor_msgs.msg import JointState

    from rosutil import Inbox, spin_until, stamp_s
    bag = tmp_path / 'bag'
    make_bag(bag)
    states = Inbox(ros_graph, JointState, '/joint_states')
    proc = subprocess.Popen(PLAY + [str(bag), '--rate', '5', '--topics', '/joint_states', '--wait-subscribers',
                                    '--domain-id',
                                    str(ros_graph.domain_id)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=ros_graph.group.env)
    try:
        spin_until(ros_graph, lambda: len(states.messages) >= 50 or proc.poll() is not None,
                   what='the 50 joint states of the bag')
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == exit_codes.OK, err
    assert 'sent 50 messages' in err
    spin_until(ros_graph, lambda: len(states.messages) >= 50, what='the 50 joint states (acknowledged)')
    got = states.messages
    assert [round(stamp_s(m) * 1000) for m in got] == list(range(50))          # in order, none twice
    assert np.allclose([m.position[0] for m in got], 0.001 * np.arange(50), atol=0, rtol=0)
    assert list(got[7].name) == ['a', 'b', 'c'] and list(got[7].velocity) == [1.0, 2.0, 3.0]


def test_unknown_topics_and_broken_bags_are_refused_in_one_line(tmp_path):
    bag = tmp_path / 'bag'
    make_bag(bag, n=3)
    res = subprocess.run(PLAY + [str(bag), '--topics', '/nope'], capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.BAD_INPUT and 'no topic /nope' in res.stderr and 'Traceback' not in res.stderr
    res = subprocess.run(PLAY + [str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.BAD_INPUT and 'not a rosbag2 bag' in res.stderr
    res = subprocess.run(PLAY + [str(bag), '--start', '10'], capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.BAD_INPUT and 'nothing after --start' in res.stderr
    # the metadata names a type no installed package has (found by the fuzzer, seed 9173)
    metadata = bag / 'metadata.yaml'
    metadata.write_text(metadata.read_text().replace('rosgraph_msgs/msg/Clock', 'nope/msg/Nothing'))
    res = subprocess.run(PLAY + [str(bag)], capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.BAD_INPUT and 'Traceback' not in res.stderr, res.stderr
    assert "topic /clock: unknown message type 'nope/msg/Nothing'" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
