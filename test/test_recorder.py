"""delta_recorder: complete bags when signalled mid-run; bringup --record; clear errors."""
import signal

import pytest

from delta_ident.bags import BagError, read_bag, require_topics
from delta_description.chunks import TRUTH_LAYOUT
from delta_ident.bags import chunk_series

from conftest import TEST_NODES
from rosutil import spin_until, truth_inbox, wait_until_matched

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('sig,storage', [(signal.SIGINT, 'mcap'), (signal.SIGTERM, 'sqlite3')])
def test_recording_interrupted_by_a_signal_is_complete(ros_graph, tmp_path, sig, storage):
    bag = tmp_path / 'bag'
    truth = truth_inbox(ros_graph)
    rec = ros_graph.start_module('recorder', 'delta_ident.recorder_node', '--ros-args', '-p', f'output:={bag}',
                                 '-p', f'storage:={storage}')
    ros_graph.wait_for_nodes('delta_recorder')
    ros_graph.start_module('plant', 'delta_sim.plant_node')
    # the plant steps once the commander is there: the recorder has matched the plant's streams first
    ros_graph.wait_for_nodes('delta_plant')
    wait_until_matched(ros_graph, 'delta_recorder', 'delta_plant')
    ros_graph.start_script('commander', TEST_NODES / 'gravity_commander.py')
    # the recorder must be receiving from the plant before we judge its bag (on a loaded
    # machine, discovery can take longer than 500 lockstep steps); it logs each topic's first message
    spin_until(ros_graph, lambda: all(f'first message on {t}' in rec.log_tail(100)
                                      for t in ('/joint_states', '/delta/ground_truth', '/clock',
                                                '/effort_controller/commands')),
               what='the recorder to receive from the plant')
    n0 = len(truth)
    spin_until(ros_graph, lambda: len(truth) >= n0 + 500, what='500 steps')
    rec.popen.send_signal(sig)
    assert rec.popen.wait(timeout=180) == 0, rec.log_tail()
    data = read_bag(bag)
    require_topics(data, ['/joint_states', '/delta/ground_truth', '/effort_controller/commands', '/clock'])
    assert data['/delta/ground_truth'].msgtype == 'delta_msgs/msg/PlantGroundTruthChunk'
    gt = chunk_series(data, '/delta/ground_truth', TRUTH_LAYOUT)
    assert len(gt) >= 400
    assert gt.t_ns[0] == 0 and gt.gaps() == 0                   # from the first sample, nothing lost in between
    assert 'wrote' in rec.log_tail()


def test_recorder_refuses_an_existing_folder(ros_graph, tmp_path):
    rec = ros_graph.start_module('recorder', 'delta_ident.recorder_node', '--ros-args', '-p', f'output:={tmp_path}')
    assert rec.popen.wait(timeout=180) != 0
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
    truth = truth_inbox(ros_graph)
    rec = ros_graph.start_module('recorder', 'delta_ident.recorder_node', '--ros-args', '-p', f'output:={bag}')
    ros_graph.wait_for_nodes('delta_recorder')
    ros_graph.start_module('plant', 'delta_sim.plant_node')
    # the plant steps once the commander is there: the recorder has matched the plant's streams first
    ros_graph.wait_for_nodes('delta_plant')
    wait_until_matched(ros_graph, 'delta_recorder', 'delta_plant')
    ros_graph.start_script('commander', TEST_NODES / 'gravity_commander.py')
    spin_until(ros_graph, lambda: all(f'first message on {t}' in rec.log_tail(100)
                                      for t in ('/joint_states', '/delta/ground_truth', '/effort_controller/commands')),
               what='the recorder to receive')
    n0 = len(truth)
    # well past the first checkpoint (1 s of the recorder's wall clock)
    spin_until(ros_graph, lambda: len(truth) >= n0 + 2500, what='2500 steps')
    rec.popen.send_signal(signal.SIGKILL)
    rec.popen.wait(timeout=180)
    with pytest.raises(BagError, match='recover_bag.py'):
        read_bag(bag)
    out = tmp_path / 'recovered'
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'recover_bag.py'), str(bag), str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    gt = chunk_series(read_bag(out), '/delta/ground_truth', TRUTH_LAYOUT)
    assert len(gt) >= 500
    assert gt.t_ns[0] == 0 and gt.gaps() == 0                   # a gap-free prefix of the run
