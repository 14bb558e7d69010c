"""delta_controller through the real topics: lockstep answers, refusals, bumpless switching, bad input."""
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from delta_control.core import ControllerCore
from delta_description import load_robot
from delta_node_common.qos import stack_qos
from delta_description.trajectories import sample_grid
from delta_description.chunks import REFERENCE_LAYOUT, encode
from delta_msgs.msg import ControllerState, TrackingReferenceChunk

from rosutil import Inbox, spin_until

pytestmark = pytest.mark.ros
ROBOT = load_robot()
REF = sample_grid(ROBOT, 'spiral1', duration=0.2)


def value(v):
    if isinstance(v, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)


class ControllerRig:
    def __init__(self, ros_graph, *args):
        self.g = ros_graph
        ros_graph.start_module('controller', 'delta_control.controller_node', *args)
        ros_graph.wait_for_nodes('delta_controller')
        node = ros_graph.node
        self.commands = Inbox(ros_graph, Float64MultiArray, '/effort_controller/commands')
        self.states = Inbox(ros_graph, ControllerState, '/delta/controller_state')
        self.pub_js = node.create_publisher(JointState, '/joint_states', stack_qos())
        self.pub_ref = node.create_publisher(TrackingReferenceChunk, '/delta/reference', stack_qos('/delta/reference'))
        self.set_cli = node.create_client(SetParameters, '/delta_controller/set_parameters')
        self.get_cli = node.create_client(GetParameters, '/delta_controller/get_parameters')
        from delta_bringup.graph import wait_for_topic
        wait_for_topic(node, '/joint_states', publishers=1, subscribers=1)
        wait_for_topic(node, '/delta/reference', publishers=1, subscribers=1)
        wait_for_topic(node, '/effort_controller/commands', publishers=1, subscribers=1)

    def send_reference(self, k, n=1, **override):
        """A chunk of the n samples from k (fields replaced by ``override``)."""
        fields = dict(REF.chunk_fields(k, k + n), **override)
        self.pub_ref.publish(encode(TrackingReferenceChunk(), k * 1_000_000, 1_000_000, fields, REFERENCE_LAYOUT))

    def send_state(self, k, q, qd, names=None):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        m.name = list(names or ROBOT.joint_names)
        m.position, m.velocity = [float(v) for v in q], [float(v) for v in qd]
        self.pub_js.publish(m)

    def call(self, client, request):
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(request)
        spin_until(self.g, future.done, what='a service answer')
        return future.result()

    def set(self, **params):
        req = SetParameters.Request(parameters=[Parameter(name=k.replace('__', '.'), value=value(v))
                                                for k, v in params.items()])
        return self.call(self.set_cli, req).results

    def get(self, name):
        res = self.call(self.get_cli, GetParameters.Request(names=[name])).values[0]
        return {ParameterType.PARAMETER_STRING: res.string_value,
                ParameterType.PARAMETER_DOUBLE: res.double_value}.get(res.type, res)


def states_for(k):
    """A deterministic 'measured' state near the reference."""
    return REF.q[k] + 1e-3 * np.sin([k, k + 1, k + 2]), REF.qd[k] + 1e-2 * np.cos([k, 2 * k, 3 * k])


def test_lockstep_one_answer_per_state_bumpless_switch_and_bad_input(ros_graph):
    rig = ControllerRig(ros_graph)
    assert all(r.successful for r in rig.set(controller_type='pd'))
    offline = ControllerCore(ROBOT, controller_type='pd')
    shadow = ControllerCore(ROBOT, controller_type='fosmc')     # a FOSMC that watched from t = 0
    expected, shadow_tau = [], []
    switch_at = 60
    for k in range(120):
        rig.send_reference(k)
        if k == 10:                                   # bad samples: dropped, never answered
            bad = JointState(name=list(ROBOT.joint_names), position=[np.nan, 0.2, 0.2], velocity=[0.0] * 3)
            bad.header.stamp.nanosec = 10_000_000 - 1
            rig.pub_js.publish(bad)
            rig.send_state(k, [0.1, 0.2], [0.0, 0.0])   # wrong length
        if k == switch_at:
            assert all(r.successful for r in rig.set(controller_type='fosmc'))
            offline.set_controller_type('fosmc')
        q, qd = states_for(k)
        rig.send_state(k, q, qd)
        if k == 30:
            rig.send_state(k, q, qd)                    # a duplicate stamp: dropped
        expected.append(offline.compute(q, qd, REF.q[k], REF.qd[k], REF.qdd[k]).tau)
        shadow_tau.append(shadow.compute(q, qd, REF.q[k], REF.qd[k], REF.qdd[k]).tau)
        spin_until(ros_graph, lambda k=k: len(rig.commands.messages) == k + 1 and len(rig.states.messages) == k + 1,
                   what=f'the answer to state {k}')
    got = np.array([m.data for m in rig.commands.messages])
    assert got.shape == (120, 3)                        # exactly one command per (valid, new) state
    assert np.max(np.abs(got - np.array(expected))) < 1e-12   # the node computes what the core computes
    # bumpless: from the switch on, the torque is what the new law itself demands, fractional
    # memory included (a FOSMC that had run from t = 0 on the same signals)
    assert np.max(np.abs(got[switch_at:] - np.array(shadow_tau)[switch_at:])) < 1e-12
    assert np.max(np.abs(got[:switch_at] - np.array(shadow_tau)[:switch_at])) > 1e-3   # PD before: different
    st = rig.states.messages
    assert st[switch_at - 1].controller_type == 'pd' and st[switch_at].controller_type == 'fosmc'
    assert st[-1].dropped_state >= 3
    assert all(np.all(np.isfinite(m.data)) for m in rig.commands.messages)


def test_parameter_refusals_keep_the_old_value(ros_graph):
    rig = ControllerRig(ros_graph)
    res = rig.set(controller_type='lqr')[0]
    assert not res.successful and 'pd, smc, fosmc' in res.reason
    assert rig.get('controller_type') == 'fosmc'
    res = rig.set(fosmc__alpha=1.5)[0]
    assert not res.successful and 'alpha' in res.reason
    assert rig.get('fosmc.alpha') == pytest.approx(0.2327)
    res = rig.set(pd__kp=-3.0)[0]
    assert not res.successful and 'kp' in res.reason
    res = rig.set(pd__kd='fast')[0]                  # wrong type
    assert not res.successful
    assert rig.get('pd.kd') == pytest.approx(27.2603)
    assert rig.set(fosmc__alpha=0.5)[0].successful
    assert rig.get('fosmc.alpha') == pytest.approx(0.5)


def test_stale_reference_gives_zero_effort(ros_graph):
    rig = ControllerRig(ros_graph)
    rig.send_reference(0)
    rig.send_reference(50)            # the reference for t = 1 ms will never come
    q, qd = states_for(0)
    rig.send_state(0, q, qd)
    spin_until(ros_graph, lambda: len(rig.commands.messages) == 1, what='answer 0')
    rig.send_state(1, q, qd)
    spin_until(ros_graph, lambda: len(rig.commands.messages) == 2, what='answer 1')
    assert np.any(np.array(rig.commands.messages[0].data) != 0)
    assert list(rig.commands.messages[1].data) == [0.0, 0.0, 0.0]


def test_bad_reference_chunks_are_dropped_and_counted(ros_graph):
    rig = ControllerRig(ros_graph)
    q_bad = REF.q[0:10].copy()
    q_bad[4, 1] = np.nan                                   # one non-finite sample in a chunk of ten
    rig.send_reference(0, 10, joint_position=q_bad)
    rig.send_reference(10, 10, joint_velocity=REF.qd[10:19])   # 9 rows against 10: malformed, dropped
    wrong_period = encode(TrackingReferenceChunk(), 20_000_000, 2_000_000, REF.chunk_fields(20, 30), REFERENCE_LAYOUT)
    rig.pub_ref.publish(wrong_period)                      # not the controller's period: dropped
    rig.send_reference(30, 5)
    for k in range(0, 35):
        q, qd = states_for(k)
        rig.send_state(k, q, qd)
        spin_until(ros_graph, lambda k=k: len(rig.commands.messages) == k + 1, what=f'the answer to state {k}')
    got = np.array([m.data for m in rig.commands.messages])
    zero = np.all(got == 0.0, axis=1)
    # the non-finite sample and the two dropped chunks have no reference: zero effort, never NaN
    assert list(np.flatnonzero(zero)) == [4] + list(range(10, 30))
    assert np.all(np.isfinite(got))
    core = ControllerCore(ROBOT)
    expected = [core.compute(*states_for(k), REF.q[k], REF.qd[k], REF.qdd[k]).tau if k not in (4,) else None
                for k in range(4)]
    assert np.max(np.abs(got[:4] - np.array(expected))) < 1e-12
    st = rig.states.messages
    spin_until(ros_graph, lambda: len(rig.states.messages) == 35, what='35 controller states')
    assert st[-1].dropped_reference == 1 + 1 + 1          # the bad sample, the malformed chunk, the wrong period
    assert st[3].reference_stamp.nanosec == 3_000_000 and st[4].reference_stamp.nanosec == 0


def test_realtime_controller_sends_nothing_before_its_first_reference(ros_graph):
    """So that the realtime plant keeps its brakes on (it starts with the first command); not even
    the state watchdog's zero while the states pause (its timeout here 1 period: it would fire)."""
    rig = ControllerRig(ros_graph, '--ros-args', '-p', 'mode:=realtime', '-p', 'state_timeout_periods:=1')
    for k in range(5):
        rig.send_state(k, *states_for(k))
    spin_until(ros_graph, lambda: 'waiting for the first reference' in ros_graph.group.children[0].log_tail(50),
               what='the controller to note the missing reference')
    rig.send_reference(0, 50)
    sent = {'k': 5}

    def next_state_until_answered():      # the reference and a state travel on different topics:
        if rig.commands.messages and rig.states.messages:    # keep sending until one is answered
            return True
        if sent['k'] < 50:
            rig.send_state(sent['k'], *states_for(sent['k']))
            sent['k'] += 1
        return False
    spin_until(ros_graph, next_state_until_answered, what='the first command')
    # none of the five states before the reference was answered; the first answer is a real torque
    first = rig.states.messages[0]
    assert first.header.stamp.nanosec >= 5_000_000
    assert first.reference_stamp.nanosec == first.header.stamp.nanosec
    assert np.any(np.array(rig.commands.messages[0].data) != 0.0)
