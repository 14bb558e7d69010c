"""delta_recorder: complete bags when signalled mid-run; bringup --record; clear errors."""
import signal

import numpy as np
import pytest

from delta_ident.bags import BagError, read_bag, require_topics
from delta_msgs.msg import PlantGroundTruth

from conftest import TEST_NODES
from rosutil import Inbox, spin_until

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('sig,storage', [(signal.SIGINT, 'mcap'), (signal.SIGTERM, 'sqlite3')])
def test_recording_interrupted_by_a_signal_is_complete(ros_graph, tmp_path, sig, storage):
    bag = tmp_path / 'bag'
    truth = Inbox(ros_graph, PlantGroundTruth, '/delta/ground_truth')
    rec = ros_graph.start_module('recorder', 'delta_ident.recorder_node', '--ros-args', '-p', f'output:={bag}',
                                 '-p', f'storage:={storage}')
    ros_graph.wait_for_nodes('delta_recorder')
    ros_graph.start_module('plant', 'delta_sim.plant_node')
    ros_graph.start_script('commander', TEST_NODES / 'gravity_commander.py')
    # the recorder must be receiving from the plant before we judge its bag (on a loaded
    # machine, discovery can take longer than 500 lockstep steps); it logs each topic's first message
    spin_until(ros_graph, lambda: all(f'first message on {t}' in rec.log_tail(100)
                                      for t in ('/joint_states', '/delta/ground_truth', '/clock',
                                                '/effort_controller/commands')),
               timeout=60, what='the recorder to receive from the plant')
    n0 = len(truth.messages)
    spin_until(ros_graph, lambda: len(truth.messages) >= n0 + 500, timeout=60, what='500 steps')
    rec.popen.send_signal(sig)
    assert rec.popen.wait(timeout=20) == 0, rec.log_tail()
    data = read_bag(bag)
    require_topics(data, ['/joint_states', '/delta/ground_truth', '/effort_controller/commands', '/clock'])
    gt = data['/delta/ground_truth']
    assert gt.msgtype == 'delta_msgs/msg/PlantGroundTruth'
    assert len(gt.messages) >= 400
    stamps = gt.stamp
    assert np.all(np.diff(stamps) > 0) and stamps[0] == 0.0      # from the first sample, in order
    assert np.allclose(np.diff(stamps), 1e-3)                    # nothing lost in between
    assert 'wrote' in rec.log_tail()


def test_recorder_refuses_an_existing_folder(ros_graph, tmp_path):
    rec = ros_graph.start_module('recorder', 'delta_ident.recorder_node', '--ros-args', '-p', f'output:={tmp_path}')
    assert rec.popen.wait(timeout=30) != 0
    assert 'already exists' in rec.log_tail()


def test_reading_broken_bags_gives_clear_errors(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        read_bag(tmp_path / 'nothing')
    empty = tmp_path / 'empty'
    empty.mkdir()
    with pytest.raises(BagError, match='metadata.yaml'):
        read_bag(empty)
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'metadata.yaml').write_text('rosbag2_bagfile_information: [')
    with pytest.raises(BagError, match='cannot read'):
        read_bag(junk)


def test_a_sigkilled_recording_is_recovered(ros_graph, tmp_path):
    """SIGKILL leaves no metadata.yaml; recover_bag rebuilds a bag with all but the last second."""
    import subprocess
    import sys

    from conftest import REPO
    bag = tmp_path / 'bag'
    truth = Inbox(ros_graph, PlantGroundTruth, '/delta/ground_truth')
    rec = ros_graph.start_module('recorder', 'delta_ident.recorder_node', '--ros-args', '-p', f'output:={bag}')
    ros_graph.wait_for_nodes('delta_recorder')
    ros_graph.start_module('plant', 'delta_sim.plant_node')
    ros_graph.start_script('commander', TEST_NODES / 'gravity_commander.py')
    spin_until(ros_graph, lambda: all(f'first message on {t}' in rec.log_tail(100)
                                      for t in ('/joint_states', '/delta/ground_truth', '/effort_controller/commands')),
               timeout=60, what='the recorder to receive')
    n0 = len(truth.messages)
    # well past the first checkpoint (1 s of the recorder's wall clock)
    spin_until(ros_graph, lambda: len(truth.messages) >= n0 + 2500, timeout=60, what='2500 steps')
    rec.popen.send_signal(signal.SIGKILL)
    rec.popen.wait(timeout=10)
    with pytest.raises(BagError, match='recover_bag.py'):
        read_bag(bag)
    out = tmp_path / 'recovered'
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'recover_bag.py'), str(bag), str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    gt = read_bag(out)['/delta/ground_truth']
    assert len(gt.messages) >= 500
    assert gt.stamp[0] == 0.0 and np.allclose(np.diff(gt.stamp), 1e-3)      # a gap-free prefix of the run
