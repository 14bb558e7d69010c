"""Foundation: custom messages across processes and through bags; the harness cleans up."""
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from delta_msgs.msg import ControllerState, PlantGroundTruthChunk, TrackingReferenceChunk

from conftest import REPO, TEST_NODES

pytestmark = pytest.mark.ros


def filled_messages():
    from delta_description.chunks import REFERENCE_LAYOUT, TRUTH_LAYOUT, encode
    rows = lambda *v: np.array(v, dtype=float)          # two samples of each field
    ref = encode(TrackingReferenceChunk(), 5_250_000_000, 1_000_000, {
        'joint_position': rows([0.25, 0.26, 0.27], [0.28, 0.29, 0.30]),
        'joint_velocity': rows([0.1, -0.2, 0.3], [0.1, -0.2, 0.31]),
        'joint_acceleration': rows([1.0, 2.0, -3.0], [1.0, 2.0, -3.1]),
        'ee_position': rows([0.0, 0.001, -0.285], [0.0, 0.002, -0.285]),
        'ee_velocity': rows([0.0, 0.075, 0.0], [0.0, 0.074, 0.0]),
        'ee_acceleration': rows([-0.07, 0.0, 0.0], [-0.07, 0.001, 0.0])}, REFERENCE_LAYOUT)
    ref.header.frame_id = 'delta_base'
    ref.trajectory_name = 'spiral1'
    st = ControllerState()
    st.header.stamp.sec = 7
    st.controller_type = 'fosmc'
    st.error = [1e-3, -2e-3, 3e-3]
    st.sliding_surface = [0.5, 0.6, 0.7]
    st.fractional_term = [0.01, 0.02, 0.03]
    st.effort = [-0.3, 15.0, -15.0]
    st.saturated = [False, True, True]
    st.dropped_state = 4
    gt = encode(PlantGroundTruthChunk(), 1_000_000, 1_000_000, {
        'joint_position': rows([0.25, 0.25, 0.25], [0.26, 0.25, 0.25]), 'joint_velocity': np.zeros((2, 3)),
        'ee_position': rows([0.0, 0.0, -0.285], [0.0, 0.0, -0.284]), 'ee_velocity': np.ones((2, 3)),
        'disturbance_torque': np.full((2, 3), 6.8), 'applied_effort': rows([1, 2, 3], [4, 5, 6]),
        'loop_closure_error': rows(1.3e-7, 1.4e-7)}, TRUTH_LAYOUT)
    gt.payload_mass = 0.5
    return {'reference': ref, 'controller_state': st, 'ground_truth': gt}


def assert_same(a, b):
    for field in a.get_fields_and_field_types():
        va, vb = getattr(a, field), getattr(b, field)
        if hasattr(va, 'get_fields_and_field_types'):
            assert_same(va, vb)
        elif isinstance(va, np.ndarray) or isinstance(va, list):
            assert list(va) == list(vb), field
        else:
            assert va == vb, field


def test_custom_messages_cross_processes(ros_graph):
    ros_graph.start_script('echo', TEST_NODES / 'echo_node.py')
    ros_graph.wait_for_nodes('delta_test_echo')
    node = ros_graph.node
    # transient local, as the echo node (test/nodes/echo_node.py): no sample lost to matching order
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    sent = filled_messages()
    received = {}
    types = {k: type(v) for k, v in sent.items()}
    pubs = {k: node.create_publisher(types[k], f'/echo_in/{k}', qos) for k in sent}
    for k in sent:
        node.create_subscription(types[k], f'/echo_out/{k}', lambda m, k=k: received.setdefault(k, m), qos)
    from delta_bringup.graph import wait_for_topic
    for k in sent:
        wait_for_topic(node, f'/echo_in/{k}', publishers=1, subscribers=1)
        wait_for_topic(node, f'/echo_out/{k}', publishers=1, subscribers=1)
    executor = SingleThreadedExecutor(context=ros_graph.context)
    executor.add_node(node)
    for k, msg in sent.items():
        pubs[k].publish(msg)
    deadline = time.monotonic() + 180.0   # bounds a hang only
    while len(received) < len(sent) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    executor.remove_node(node)
    assert set(received) == set(sent)
    for k in sent:
        assert_same(sent[k], received[k])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_custom_messages_through_a_bag_without_ros(tmp_path, storage):
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    from delta_ident.typestore import typestore
    store = typestore()
    Ref = store.types['delta_msgs/msg/TrackingReferenceChunk']
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    Duration = store.types['builtin_interfaces/msg/Duration']
    msg = Ref(header=Header(stamp=Time(sec=3, nanosec=5), frame_id='delta_base'), trajectory_name='spiral2',
              period=Duration(sec=0, nanosec=1_000_000),
              joint_position=np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), joint_velocity=np.zeros(6),
              joint_acceleration=np.ones(6), ee_position=np.array([0.0, 0.0, -0.29] * 2),
              ee_velocity=np.zeros(6), ee_acceleration=np.zeros(6))
    path = tmp_path / 'bag'
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conn = writer.add_connection('/delta/reference', Ref.__msgtype__, typestore=store)
        writer.write(conn, 42, store.serialize_cdr(msg, Ref.__msgtype__))
    with Reader(path) as reader:
        (conn,) = reader.connections
        assert conn.msgtype == 'delta_msgs/msg/TrackingReferenceChunk'
        # the definition travels with the bag
        assert 'trajectory_name' in conn.msgdef.data
        ((_, stamp, raw),) = list(reader.messages())
        back = store.deserialize_cdr(raw, conn.msgtype)
    assert stamp == 42 and back.trajectory_name == 'spiral2' and back.header.stamp.nanosec == 5
    assert np.array_equal(back.joint_position, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    # and the bytes are what rclpy itself would put on the wire; both decode to the same samples
    from rclpy.serialization import deserialize_message
    from delta_description.chunks import REFERENCE_LAYOUT, decode
    ros_msg = deserialize_message(raw, TrackingReferenceChunk)
    assert list(ros_msg.joint_position) == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6] and ros_msg.header.frame_id == 'delta_base'
    a, b = decode(back, REFERENCE_LAYOUT), decode(ros_msg, REFERENCE_LAYOUT)
    assert list(a.t_ns) == list(b.t_ns) == [3_000_000_005, 3_001_000_005]
    assert np.array_equal(a['joint_position'], b['joint_position'])


INNER_FAILING_TEST = '''
import pathlib, sys
sys.path.insert(0, {test_dir!r})
from conftest import *  # noqa: F401,F403  (the ros_graph fixture)

def test_starts_a_node_then_fails(ros_graph):
    child = ros_graph.start_script('echo', {echo!r})
    ros_graph.wait_for_nodes('delta_test_echo')
    pathlib.Path({pidfile!r}).write_text(str(child.pid))
    raise AssertionError('deliberate failure')
'''


def test_harness_leaves_nothing_behind_when_a_test_fails(tmp_path):
    from delta_bringup.processes import pid_alive
    pidfile = tmp_path / 'pid'
    inner = tmp_path / 'test_inner.py'
    inner.write_text(INNER_FAILING_TEST.format(test_dir=str(TEST_NODES.parent), echo=str(TEST_NODES / 'echo_node.py'),
                                               pidfile=str(pidfile)))
    result = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', str(inner)],
                            cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 1, result.stdout + result.stderr    # the inner test failed ...
    assert 'deliberate failure' in result.stdout
    pid = int(pidfile.read_text())                                   # ... after its node was up
    assert not pid_alive(pid), 'the node of a failed test was left running'


def test_harness_stops_nodes_on_success(ros_graph):
    child = ros_graph.start_script('echo', TEST_NODES / 'echo_node.py')
    ros_graph.wait_for_nodes('delta_test_echo')
    assert child.alive()
    status = ros_graph.group.stop_all()
    assert status['echo'] == 0 or status['echo'] == -2     # clean exit on SIGINT
    from delta_bringup.processes import pid_alive
    assert not pid_alive(child.pid)


def test_domain_ids_are_exclusive():
    from delta_bringup.processes import reserve_domain_id
    with reserve_domain_id() as a, reserve_domain_id() as b:
        assert a != b and 1 <= a <= 101 and 1 <= b <= 101


def test_a_domain_stays_reserved_while_a_child_on_it_lives(tmp_path):
    """The reserver gone (a killed bringup) and its node still up: no other run gets the domain."""
    from delta_bringup.processes import ProcessGroup, reserve_domain_id
    with reserve_domain_id() as domain:
        group = ProcessGroup(domain, tmp_path)
        group.start('holder', ['sleep', '600'])
    try:
        with pytest.raises(RuntimeError, match='no free ROS_DOMAIN_ID'):
            with reserve_domain_id(domain):
                pass
    finally:
        group.stop_all(timeout=5.0)
    with reserve_domain_id(domain) as again:
        assert again == domain


def test_package_manifests_are_valid_for_catkin_pkg():
    from catkin_pkg.package import parse_package
    names = []
    for xml in sorted((REPO / 'src').glob('*/package.xml')):
        pkg = parse_package(xml)
        pkg.validate()
        assert pkg.package_format == 3
        names.append(pkg.name)
    assert {'delta_description', 'delta_sim', 'delta_control', 'delta_ident', 'delta_msgs'} <= set(names)


RUN_NODE_WITH = '''
import sys
import delta_node_common.main as M
from rclpy.node import Node

def spin(node):
    M._signalled = {signalled}        # as _interrupt sets it when SIGINT/SIGTERM arrives
    raise RuntimeError('Unable to convert call argument 0 to Python object')
sys.exit(M.run_node(lambda: Node('delta_probe'), 'delta_probe', spin=spin))
'''


@pytest.mark.parametrize('signalled', [True, False])
def test_a_stop_request_rewrapped_by_pybind11_is_a_clean_stop_and_nothing_else(signalled):
    """A KeyboardInterrupt raised while rclpy's C++ calls into Python comes back as pybind11's
    RuntimeError: after a stop request that is the stop (status 0, silent); without one, an error."""
    import subprocess
    import sys
    res = subprocess.run([sys.executable, '-c', RUN_NODE_WITH.format(signalled=signalled)],
                         capture_output=True, text=True, timeout=120)
    if signalled:
        assert res.returncode == 0 and 'RuntimeError' not in res.stderr, res.stderr
    else:
        assert res.returncode == 1
        assert 'delta_probe: RuntimeError: Unable to convert call argument' in res.stderr.strip().splitlines()[-1]


SLOW_CONFIGURE = '''
import sys, time
import delta_node_common.main as M
from delta_node_common.managed import ManagedNode

class SlowToConfigure(ManagedNode):
    """configure takes as long as a first start's kernel compile, and the stop request that lands
    inside it is swallowed there (as one raised while rclpy's C++ or a compiler runs can be):
    configure then completes as if nothing had come"""
    def configure(self):
        print('configuring', flush=True)
        deadline = time.monotonic() + 90
        try:
            while time.monotonic() < deadline:
                time.sleep(0.01)
        except BaseException:
            pass

    def activate(self):
        print('active', flush=True)

sys.exit(M.run_node(lambda: SlowToConfigure('delta_probe'), 'delta_probe'))
'''


def test_a_stop_request_during_a_slow_configure_stops_the_node():
    """SIGTERM while the node is still bringing itself up (autostart), the interrupt swallowed on its
    way: the node still stops, with status 0, and does not live on ignoring later signals (seen with
    a controller SIGTERMed while its kernel compiled)."""
    import signal
    proc = subprocess.Popen([sys.executable, '-c', SLOW_CONFIGURE], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'configuring', proc.stderr.read()     # the node's own signal
        proc.send_signal(signal.SIGTERM)
        # configure alone would last 90 s: an exit well before that is the stop request obeyed
        status = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail('the node SIGTERMed during configure did not stop')
    assert status == 0, proc.stderr.read()
    assert 'Traceback' not in proc.stderr.read()


def test_a_report_names_the_commit_it_was_measured_on(tmp_path):
    from delta_experiments import provenance
    head = subprocess.run(['git', '-C', str(REPO), 'rev-parse', '--short', 'HEAD'], capture_output=True,
                          text=True).stdout.strip()
    assert provenance.commit(REPO) == head and provenance.stamp(REPO).startswith(f'commit {head}, 20')
    assert provenance.commit(tmp_path) == 'unknown'           # not a checkout: said, not guessed
